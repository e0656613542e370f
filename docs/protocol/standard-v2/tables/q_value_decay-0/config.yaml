seed: 0
samples: 100
reward: -0.04
rounds: 40
next_state: shuffled
algos:
- ddqn
- eddqn
runs: /work/protocol-v2
learner:
  gamma: 0.95
  lr: 0.001
  lr_final: null
  lr_decay_frames: 30000
  betas:
  - 0.9
  - 0.999
  ahead_weight: 1.0
  ahead_pos_weight: 1.0
  clutter_weight: 1.0
  image_lr_scale: 0.1
  batch_size: 32
  buffer_size: 20000
  target_update_interval: 10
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
logger:
  backend: none
  project: canopy
  mode: offline
run:
  root: runs/q_value_decay
  dir: /work/protocol-v2/tables/q_value_decay-0
