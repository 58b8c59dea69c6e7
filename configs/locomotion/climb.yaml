# Climb onto and across high blocks (paper III-C climbing specialist): enclosure and boxes_climb tiles whose
# curriculum rows raise the upper surface, top height 0.1 + 0.45 * difficulty (0.85-1 times that; last row 0.55 m;
# Table III 0.45 m), a quarter of the worlds always on the last three rows; both tiles close the start in (a wall, a
# ring of boxes). No base-height target and softer vertical-velocity / tilt penalties (climbing needs both);
# commands forward and backward to 1 m/s, as walk.yaml's (Climb-Back).
# Train: quadwarp train configs/locomotion/climb.yaml [KEY=VALUE ...]; evaluate: quadwarp eval skills RUN_DIR --skill climb
env:
  num_envs: 4096
  seed: 0
  clip_actions: 10.0         # 5.0 (1.25 rad from the default pose) to 2026-12-22e: at a 0.45 m block, front feet on
                             # the top, the kept policy's front thighs sat at +5.0 in 76-79 % of the steps near the
                             # face, torques far from their limits (eval skills --contacts-allowed, at_obstacle);
                             # 10.0 (2.5 rad) reaches past the thighs' soft joint limits
  action_scale: 0.25

  sim:
    physics_dt: 0.005        # 200 Hz physics
    decimation: 4            # 50 Hz policy
    solver: newton
    iterations: 10
    ls_iterations: 10
    cone: pyramidal
    impratio: 10.0           # assets/go2/README.md: stops the feet creeping outwards
    nconmax_per_world: 64
    njmax_per_world: 256
    use_mujoco_contacts: true
    cuda_graph: true
    device: null             # cuda:0 when available

  commands:
    resampling_time_s: 10.0
    lin_vel_x: [-1.0, 1.0]    # walk.yaml's range; Climb-Back commands -0.675 m/s (-0.75 x 0.9). [-0.75, 1.0] to
                             # 11700, [-0.6, 1.0] to 8243; on a 0.05 m block 11700 walked back at 0.33-0.41 m/s,
                             # the walking policy 0.61-0.71 (experiments/backward_speed.py); from 11700 with sigma
                             # 0.25 below (2026-12-25b) Climb-Back at 0.25 m went 6 -> 65/100 by 12500; the
                             # kept 13200 (2026-12-25c, the climb mark up) 36, 14000 (backward_fraction below) 48,
                             # 14300 (curriculum.hard_rows below) 66
    lin_vel_y: [-0.3, 0.3]
    ang_vel_z: [-1.0, 1.0]
    heading: [-3.141592653589793, 3.141592653589793]
    direction_aware: true    # paper eq. 3; false = "w/o WVR" baseline (sampled yaw rate, plain tracking)
    heading_stiffness: 0.5   # lambda
    min_lin_vel: 0.2
    backward_fraction: 0.25  # worlds always commanded backwards: from 13200 (2026-12-25d) made 14000, Climb-Back
                             # at 0.25 m 36 -> 48/100 (seed 1 30 -> 47), at 0.45 m level (626 of 700 trials over
                             # seven lane lists, 13200 638); 0.0 before, when 13200 walking straight back on its
                             # tiles (eval rows --commands backward) passed 0/8 enclosure walls on row 3 (14000 3)

  rewards:                   # weights per second (multiplied by the 0.02 s policy step); weight 0 = off
    track_lin_vel_xy: {weight: 1.0, params: {sigma: 0.25}}  # walk.yaml's; 0.5 from 4392 to 11700 (a pull-up at
                             # a face is slow, and slowing cost less), which walked back at half the command: 0.25
                             # from 11700 made 12500, 150 and 186 of 200 at 0.45 m (plain, --block-boxes; 11700 149
                             # and 181) and Climb-Back 65/100 at 0.25 m (11700 6)
    track_ang_vel_z: {weight: 0.5, params: {sigma: 0.25}}
    lin_vel_z: {weight: -0.5}       # climbing moves the base up
    ang_vel_xy: {weight: -0.05}
    flat_orientation: {weight: -0.05}  # pitching up a block is fine
    base_height: {weight: 0.0, params: {target: 0.3}}   # off: height above the height field is wrong on boxes
    torques: {weight: -2.0e-4}
    joint_acc: {weight: -2.5e-7}
    action_rate: {weight: -0.01}
    joint_pos_limits: {weight: -10.0}
    collision: {weight: -1.0, params: {groups: [trunk, thigh, calf], threshold: 1.0}}
    feet_air_time: {weight: 1.0, params: {threshold: 0.5}}
    stall: {weight: -0.6, params: {min_command: 0.2, ratio: 0.25}}   # standing when told to go nets ~-0.1/s with
                             # the yaw term: a little worse than a failed try (the episode ends at 0; 2026-12-14: the
                             # runs stopped at what they could not cross yet), not so much that ending it pays
    trunk_clearance: {weight: -10.0, params: {margin: 0.1}}   # the trunk's points nearer the terrain than 0.1 m,
                             # summed shortfall: 9496's 0.45 m misses were the trunk box on the block's edge (78 of
                             # 79; 96 of 98 with --block-boxes), rear feet mostly off the ground; 0 (off) to 9496.
                             # On from 9496 (2026-12-24f): 10400 passes 59-67/100 at 0.45 m (9496 10-18), with
                             # --block-boxes 40-49 (9496 2-5); -20 for 461 iterations from 10700 (2026-12-24h):
                             # no gain (0.45 m 54, 22, 47, 21, 14/100 along the run), nothing kept. From
                             # 2026-12-25g the head's sphere and cylinder count from their surface (their centres
                             # before, 0.045-0.047 m inside: a ~0.05 m margin): at 0.45 m on the box all 9 of
                             # 14300's trunk-contact misses (seeds 0, 1) were the head on the block, 8 its sphere
    termination: {weight: 0.0}

  domain_rand:               # paper Table I
    enabled: true
    added_base_mass_kg: [-2.0, 2.0]
    friction: [0.25, 1.75]
    motor_latency_s: [0.0, 0.03]
    map_latency_s: [0.06, 0.12]
    motor_offset_rad: [-0.02, 0.02]
    motor_strength: [0.9, 1.1]

  terminations:
    episode_length_s: 20.0
    contact_groups: [trunk]  # as leap.yaml. To iteration 1462 too, when, with no stall term yet, the run stopped in
                             # front of every block from 0.2 m (eval rows, 2026-12-13); then none (contacts only
                             # penalized) to 1693, and the policy climbed on its belly: eval rows (no trial ends on a
                             # contact) 6-8/8 to row 4, while eval skills (a trunk contact fails a trial) failed 8-10
                             # of 10 from 0.30 m by the trunk against the block's face (2026-12-14)
    contact_threshold_n: 1.0
    max_gravity_z: -0.5
    min_base_height_m: 0.12
    low_base_footprint_m: [0.2, 0.1]  # "base low" from the lowest ground under the trunk (the default): a base just
                             # past a block's edge, rear feet down, is not low (2026-12-21, ninth)
    terrain_margin_m: 0.5

  terrain:
    kinds: [enclosure, boxes_climb]   # the enclosure walls are height field, whose steep faces MuJoCo Warp (3.17
                             # and 4.2) collides the legs with up to the wall's height too deep, where a box face
                             # is exact (experiments/hfield_step_contacts.py, 2026-12-24k); boxes_climb alone
                             # (1403 iterations from 11700, 2026-12-25): at 0.45 m its snapshots pass 179-185/200
                             # on the box (11700 181) and 96-126 on the height-field block (149; seeds 0+1): not kept
    tile_params:             # wall / box tops 0.85-1 times 0.1 + 0.45 * difficulty: rows 7-9 span 0.38-0.55 m,
                             # rows 8-9 (the hard_fraction worlds') 0.43-0.55 m, around Table III's 0.45 m. To
                             # 2026-12-24 (the kept 8243) 0.6-1 times 0.1 + 0.5 * difficulty (top_max_m 0.6,
                             # top_min_frac 0.6; last row 0.36-0.6 m): a ring's lowest box let a robot pass rows
                             # 7-9 at ~0.3 m, so only ~190 of 4096 worlds met 0.45 m; the default top_max_m 0.5 to
                             # 2026-12-22e
      enclosure: {top_max_m: 0.55, top_min_frac: 0.85}
      boxes_climb: {top_max_m: 0.55, top_min_frac: 0.85}
    rows: 10
    cols_per_kind: 10
    tile_size_m: 8.0
    resolution: 0.05         # the test lanes' sample (eval skills): the enclosure walls rise across 5 cm, not 10;
                             # 0.1 to 10400. From 10400 (2026-12-24g) the run kept 10700: 62-68/100 at 0.45 m and,
                             # with --block-boxes, 64-68 (10400 59-67 and 40-49); 0.40 m 95-100. MuJoCo warns of
                             # height-field contact overflow (over 50 prisms a pair) and ~2 NaN resets an
                             # iteration against ~0.4 at 0.1 m
    border_m: 2.0
    seed: 0

  curriculum:
    enabled: true
    max_init_level: 4
    hard_fraction: 0.25      # 1024 worlds start every episode on the last hard_rows rows, whatever they did: 8243
                             # levelled near rows 5-6 and passed 1, 2 and 0 of 16 there (eval rows --commands train
                             # on these tiles, 2026-12-24d); 0 (off) to 8243. 0.5 from 14300 (2026-12-25f, 1010
                             # iterations): at 0.45 m (seeds 0+1, plain + box) 14500 342 of 400 (14300 373): not kept
    hard_rows: 2             # rows 8-9 (0.43-0.55 m): from 14000 (2026-12-25e) made 14300, at 0.45 m 649 of 700
                             # (14000 626) and Climb-Back at 0.25 m 66 and 71/100 (48, 47); 3 (rows 7-9) to 14000
    spawn_jitter_m: 1.0
    demote_by: net           # "path" to 2026-12-22f (untried for training): with path, one training episode of
                             # the kept policy (eval rows --commands train, 16 robots a row) sent 5, 2, 5, 5 and 3
                             # robots down from rows 0-4, where a straight walk passes 16, 16, 16, 16 and 13, and
                             # the runs sat at mean row ~3.6 (tops to 0.30 m); with net 2, 0, 0, 1 and 1, the
                             # rows' net moves then up to row 5 and level at row 6 (tops to 0.43 m)

  map:
    size: [2.0, 1.0]         # 20 x 10 cells
    resolution: 0.1
    layers: 3
    box_cell_m: 1.0

ppo:
  experiment_name: climb
  num_steps_per_env: 24
  max_iterations: 20000    # a specialist continues the walking policy's count (904); climb passed 13600 on 2026-12-25c
  save_interval: 50
  learning_rate: 1.0e-3
  schedule: adaptive
  desired_kl: 0.01
  entropy_coef: 0.001        # 0.005 to 10700 held the action std at 0.58-0.62, under which noise 10700 passes 26/100
                             # at 0.45 m (std 0.3: 51; its mean: 62; eval skills --sample-actions [--action-std S],
                             # 2026-12-24h). The run from 10700 with ppo.init_std=0.3 and 0.001 (std 0.30 -> 0.25)
                             # gave 11700: 67-79/100 at 0.45 m, 89-92 with --block-boxes (seeds 0-2; 2026-12-24k)
  num_learning_epochs: 5
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  clip_param: 0.2
