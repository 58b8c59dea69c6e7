env:
  num_envs: 4096
  seed: 0
  clip_actions: 10.0
  action_scale: 0.25
  cuda_graph: true
  sim:
    physics_dt: 0.005
    decimation: 4
    solver: newton
    iterations: 10
    ls_iterations: 10
    cone: pyramidal
    impratio: 10.0
    nconmax_per_world: 64
    njmax_per_world: 256
    use_mujoco_contacts: true
    cuda_graph: true
    device: cuda:0
    boxes_per_world: 16
    box_radius_m: 0.0
    joint_damping: null
    penetrable_bodies: []
  commands:
    resampling_time_s: 10.0
    lin_vel_x:
    - -1.0
    - 1.0
    lin_vel_y:
    - -0.3
    - 0.3
    ang_vel_z:
    - -1.0
    - 1.0
    heading:
    - -3.141592653589793
    - 3.141592653589793
    direction_aware: true
    heading_stiffness: 0.5
    min_lin_vel: 0.2
    backward_fraction: 0.25
  rewards:
    track_lin_vel_xy:
      weight: 1.0
      params:
        sigma: 0.25
    track_ang_vel_z:
      weight: 0.5
      params:
        sigma: 0.25
    lin_vel_z:
      weight: -0.5
      params: {}
    ang_vel_xy:
      weight: -0.05
      params: {}
    flat_orientation:
      weight: -0.05
      params: {}
    base_height:
      weight: 0.0
      params:
        target: 0.3
    torques:
      weight: -0.0002
      params: {}
    joint_acc:
      weight: -2.5e-07
      params: {}
    action_rate:
      weight: -0.01
      params: {}
    joint_pos_limits:
      weight: -10.0
      params: {}
    collision:
      weight: -1.0
      params:
        groups:
        - trunk
        - thigh
        - calf
        threshold: 1.0
    feet_air_time:
      weight: 1.0
      params:
        threshold: 0.5
    feet_in_pit:
      weight: 0.0
      params:
        below_m: 0.03
        threshold: 1.0
    stall:
      weight: -0.6
      params:
        min_command: 0.2
        ratio: 0.25
    penetration_depth:
      weight: 0.0
      params:
        speed_floor: 0.001
    penetration_volume:
      weight: 0.0
      params:
        speed_floor: 0.001
    trunk_clearance:
      weight: -10.0
      params:
        margin: 0.1
    termination:
      weight: 0.0
      params: {}
  domain_rand:
    enabled: true
    added_base_mass_kg:
    - -2.0
    - 2.0
    friction:
    - 0.25
    - 1.75
    friction_log_uniform: false
    motor_latency_s:
    - 0.0
    - 0.03
    map_latency_s:
    - 0.06
    - 0.12
    motor_offset_rad:
    - -0.02
    - 0.02
    motor_strength:
    - 0.9
    - 1.1
  terminations:
    episode_length_s: 20.0
    contact_groups:
    - trunk
    contact_threshold_n: 1.0
    max_gravity_z: -0.5
    min_base_height_m: 0.12
    low_base_footprint_m:
    - 0.2
    - 0.1
    min_base_z_m: null
    terrain_margin_m: 0.5
    diverged_speed: 50.0
  terrain:
    kinds:
    - enclosure
    - boxes_climb
    rows: 10
    cols_per_kind: 10
    tile_size_m: 8.0
    resolution: 0.05
    border_m: 2.0
    seed: 0
    tile_params:
      enclosure:
        top_max_m: 0.55
        top_min_frac: 0.85
      boxes_climb:
        top_max_m: 0.55
        top_min_frac: 0.85
  curriculum:
    enabled: true
    max_init_level: 4
    spawn_jitter_m: 1.0
    demote_by: net
    hard_fraction: 0.25
    hard_rows: 2
  map:
    size:
    - 2.0
    - 1.0
    resolution: 0.1
    layers: 3
    box_cell_m: 1.0
    floor_m: null
    source: ground_truth
    compressor_checkpoint: null
    compressor_precision: auto
    compressor_cuda_graph: true
    compressor_pad_channels: 0
    compressor_compile: false
    lidar_rate_hz: 10.0
    lidar_points_per_frame: 4000
ppo:
  experiment_name: climb
  run_root: /root/runs
  seed: 0
  device: cuda:0
  num_steps_per_env: 24
  max_iterations: 20000
  save_interval: 50
  learning_rate: 0.001
  schedule: adaptive
  desired_kl: 0.01
  min_lr: 1.0e-05
  max_lr: 0.01
  clip_param: 0.2
  num_learning_epochs: 5
  num_mini_batches: 4
  shuffle_each_epoch: true
  gamma: 0.99
  lam: 0.95
  entropy_coef: 0.001
  value_loss_coef: 1.0
  use_clipped_value_loss: true
  max_grad_norm: 1.0
  clip_grad_per_network: false
  normalize_advantage: true
  auto_reset_env: false
  timeout_bootstrap: next
  log_interval: 10
  tensorboard: true
  init_from: /work/main/checkpoints/climb/policy.pt
  init_std: null
  init_curriculum: true
  cuda_graph: true
  fused_adam: true
  tf32: true
  model:
    actor_hidden_dims:
    - 512
    - 256
    - 128
    critic_hidden_dims:
    - 512
    - 256
    - 128
    activation: elu
    init_noise_std: 1.0
    policy_key: policy
    critic_key: critic
    map_key: map
    use_map: true
    map_channels:
    - 16
    - 32
    - 32
    map_features: 64
    map_clip_m: 1.5
    map_bf16: false
    normalize_obs: true
    obs_clip: 5.0
    obs_norm_eps_on: variance
