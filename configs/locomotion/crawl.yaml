# Crawl under overhangs (paper III-C crawling specialist): boxes_crawl tiles whose curriculum rows lower the
# overhang's lower surface, clearance_m = 0.40 - 0.22 * difficulty (row 0: 0.40 m .. last row: 0.18 m; Table III 0.20 m);
# a ring of slabs closes the start in, so that no way out of it avoids crawling.
# No base-height target (the robot must duck), a lower fall height, forward-biased commands.
# Train: quadwarp train configs/locomotion/crawl.yaml [KEY=VALUE ...]; evaluate: quadwarp eval skills RUN_DIR --skill crawl
env:
  num_envs: 4096
  seed: 0
  clip_actions: 5.0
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
    lin_vel_x: [-0.3, 1.0]    # forward-biased
    lin_vel_y: [-0.3, 0.3]
    ang_vel_z: [-1.0, 1.0]
    heading: [-3.141592653589793, 3.141592653589793]
    direction_aware: true    # paper eq. 3; false = "w/o WVR" baseline (sampled yaw rate, plain tracking)
    heading_stiffness: 0.5   # lambda
    min_lin_vel: 0.2

  rewards:                   # weights per second (multiplied by the 0.02 s policy step); weight 0 = off
    track_lin_vel_xy: {weight: 1.0, params: {sigma: 0.5}}   # 0.25 to the kept iteration 3931, which at 0.20 m
                             # passes 98/100 at 0.6 m/s but 91-92/100 at 0.9 m/s (the misses: motor latencies over
                             # 15 ms), so slowing down under a low slab should cost less (2026-12-22c; untried)
    track_ang_vel_z: {weight: 0.5, params: {sigma: 0.25}}
    lin_vel_z: {weight: -1.0}
    ang_vel_xy: {weight: -0.05}
    flat_orientation: {weight: -0.2}
    base_height: {weight: 0.0, params: {target: 0.3}}   # off: crawling lowers the base
    torques: {weight: -2.0e-4}
    joint_acc: {weight: -2.5e-7}
    action_rate: {weight: -0.01}
    joint_pos_limits: {weight: -10.0}
    collision: {weight: -2.0, params: {groups: [trunk, thigh, calf], threshold: 1.0}}  # touching the slab
    feet_air_time: {weight: 1.0, params: {threshold: 0.5}}
    stall: {weight: -0.6, params: {min_command: 0.2, ratio: 0.25}}   # standing when told to go nets ~-0.1/s with
                             # the yaw term: a little worse than a failed try (the episode ends at 0; 2026-12-14: the
                             # runs stopped at what they could not cross yet), not so much that ending it pays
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
    contact_groups: [trunk, thigh]
    contact_threshold_n: 1.0
    max_gravity_z: -0.5
    min_base_height_m: 0.08  # the base goes low under a 0.18 m slab
    terrain_margin_m: 0.5

  terrain:
    kinds: [boxes_crawl]     # rows: clearance 0.40 m (row 0) down to 0.18 m (last row)
    rows: 10
    cols_per_kind: 20
    tile_size_m: 8.0
    resolution: 0.1
    border_m: 2.0
    seed: 0

  curriculum:
    enabled: true
    max_init_level: 4
    spawn_jitter_m: 1.0

  map:
    size: [2.0, 1.0]         # 20 x 10 cells
    resolution: 0.1
    layers: 3
    box_cell_m: 1.0

ppo:
  experiment_name: crawl
  num_steps_per_env: 24
  max_iterations: 10000    # a specialist continues the walking policy's count (904); the marks took more than 3000 before
  save_interval: 50
  learning_rate: 1.0e-3
  schedule: adaptive
  desired_kl: 0.01
  entropy_coef: 0.005
  num_learning_epochs: 5
  num_mini_batches: 4
  gamma: 0.99
  lam: 0.95
  clip_param: 0.2
