algo:
  map_branch: conv
  image_branch: true
  image_activation: none
  visit_plane: true
  distance_plane: true
  uav_readout: true
  move_readout: false
  plan_prior: true
  plan_tie_break: true
  plan_residual: 0.0
  value_iterations: 0
  camera_map: true
  camera_head: dense
  camera_detour: 4
  camera_reach: 3
  sensed_free: true
  map_convs:
  - 32
  - 64
  name: ddqn
  recurrent: null
env:
  domain: forest
  seed: 0
  mission_distance: 100.0
  world_size: null
  mode: computer_vision
  random_start: true
  maps_per_mission: 1
  near_goal_starts: 0.0
  detour_starts: 0.0
  start: null
  goal: null
  max_steps: 100
  reachable_target: true
  sense_neighbours: true
  sense_ahead: 0
  sense_ahead_in_sight: false
  sense_ahead_noise:
  - 1.0
  - 0.0
  loop_limit: null
  retarget_failed: false
  retarget_stalled: false
  route_memory: decision_map
  render: true
  occupancy_labels: false
  width: 84
  height: 84
  fov: 90.0
  view_distance: 20.0
  altitude: 1.2
  proximity: 1.0
  rewards:
    reached: 1.0
    blocked: -1.5
    invalid: -0.75
    visited: -0.25
    valid: -0.04
  multirotor:
    physics_hz: 240
    speed: 1.0
    acceleration: 2.0
    climb_speed: 1.0
    descent_speed: 0.5
    yaw_rate: 90.0
    arrive_tolerance: 0.1
    settle_speed: 0.2
    flight_timeout: 10.0
    decision_time: 0.1
    flight_time_budget: null
    gimbal: true
    quadrotor:
      mass: 1.0
      inertia:
      - 0.0066
      - 0.0079
      - 0.0143
      arm: 0.2275
      max_thrust: 4.179
      yaw_moment: 0.0133
      motor_time_constant: 0.005
      linear_drag: 0.1
      quadratic_drag: 0.03
      angular_drag: 0.002
      rotor_radius: 0.1143
      figure_of_merit: 0.65
      avionics_power: 5.0
      half_extents:
      - 0.28
      - 0.28
      - 0.05
    gains:
      position_frequency:
      - 2.5
      - 2.5
      - 4.0
      position_damping: 1.0
      position_integral_time: 4.0
      attitude_frequency:
      - 25.0
      - 25.0
      - 6.0
      attitude_damping: 0.9
      attitude_integral_time: 2.0
      max_tilt: 30.0
  weather: none+none+snow15+snow30+dust15+dust30+fog15+fog30
collector:
  kind: single
  workers: 1
  frames_per_batch: 32
logger:
  backend: csv
  project: canopy
  mode: offline
train:
  success_streak: 50
  max_episodes: 1500
  max_frames: null
  min_frames: 30000
  max_minutes: null
  updates_per_batch: 4
  warmup_frames: 64
  checkpoint_every: 250
  log_images_every: 50
  image_probe_every: 10
learner:
  gamma: 0.95
  lr: 0.001
  lr_final: null
  lr_decay_frames: 30000
  betas:
  - 0.9
  - 0.999
  ahead_weight: 1.0
  ahead_pos_weight: 3.0
  clutter_weight: 1.0
  image_lr_scale: 0.1
  batch_size: 32
  buffer_size: 20000
  target_update_interval: 100
  epsilon_train: 0.1
  epsilon_mission: 0.05
  epsilon_start: 1.0
  epsilon_anneal_frames: 10000
  epsilon_revisit: null
  greedy_masked: true
  mask_next_action: true
  prioritized: false
  priority_alpha: 0.3
  priority_beta: 0.4
  priority_beta_frames: 30000
  n_steps: 1
  sequence_length: 8
  loss_function: l2
  precision: auto
  weight_average: null
  average_start_frames: 0
  ema_decay: 0.998
evaluation:
  episodes: 200
  world_seed: null
  mission_distance: 100.0
  max_decision_maps: 60
  correction: true
  learn: false
  video: true
  loop_limit: 3
  retarget_failed: true
  retarget_stalled: true
run:
  root: runs
  dir: /work/exp/runs/F-1
  progress: false
seed: 1
device: auto
resume: null
setting: tuned
