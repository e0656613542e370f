# The main job: DDQN* trained in computer-vision mode on the default forest until 50 consecutive successful
# decision maps (or 1 500 episodes), a greedy evaluation on an unseen forest, then one F100-style mission.
# The default algorithm is DDQN*, not EDDQN: Eq. (eddqn)'s negated bootstrap cannot learn to navigate
# (docs/results.md); `algo=eddqn` runs the paper's operator exactly. The defaults are the settings that learn;
# `settings=paper` restores the paper's literal ones (Table hyper-parameters, the table's dense map branch, the
# paper's T_cell rule). Override anything, e.g. `python recipes/eddqn_forest.py algo=eddqn env.seed=3 logger=csv`.
defaults:
  - algo: ddqn
  - env: forest
  - collector: single
  - logger: wandb
  - _self_
  - settings: tuned          # after _self_, so that settings=paper overrides the values below
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

seed: 0                      # seeds torch, the collector's envs and the episode generator
device: auto                 # auto: CUDA for the learner when present (collection stays on CPU), else cpu
resume: null                 # a run directory to continue from its last checkpoint

algo:                        # the network (modules.NetworkConfig); the algorithm's own file sets name
  map_branch: conv           # conv: one plane per cell kind, size-preserving 3x3 convs + PReLU (text) | dense (table)
  image_branch: true         # branch I on the camera frame; false: the map-only ablation (with env.render=false)
  image_activation: none     # branch I's 10 outputs: none (linear) | prelu | relu (the table's, dies in training)
  visit_plane: true          # an input plane of visit counts per m̂ cell (a departure from the paper: breaks loops)
  distance_plane: false      # an input plane of free-space moves to T_cell over m̂ (a departure from the paper: dead ends)
  uav_readout: true          # branch M also reads its last conv features at the UAV's cell (a departure: position-free rule)
  map_convs: [32, 64]        # channels of the conv branch's 3x3 layers, one per layer (the paper: "multiple convolutions")

train:
  success_streak: 50         # stop after this many consecutive successful decision-map episodes (paper: 50)
  max_episodes: 1500         # the paper's cap of 1 500 iterations, read as decision-map episodes
  max_frames: null           # optional cap on env steps (tests and smoke runs)
  min_frames: 30000          # train on past the criterion to this many env steps, then stop at the next 50 in a row
                             # (paper: 0, stop at the first; the policy there is still poor on unseen maps, see docs/results.md)
  max_minutes: null          # optional cap on wall time (benchmarks/time_to_solve.py)
  updates_per_batch: 4       # gradient updates after each collected batch (one per 8 frames; 8: ~10 % fewer frames, 2x the learning time)
  warmup_frames: 64          # updates start once the replay holds this many transitions
  checkpoint_every: 250      # batches between checkpoints (one is also written at the end); each holds the replay:
                             # 0.57 GB with images in bf16, ~8 s to write, seal and verify on 2 cores
  log_images_every: 50       # batches between decision-map / camera frames sent to the logger
  image_probe_every: 10      # batches between probes of branch I (metrics.csv image_*: zeros, ΔQ ÷ Q spread and
                             # greedy moves changed when replayed frames are swapped); 0: off

learner:                     # see modules.LearnerConfig for each field; settings=paper puts back the table's values
  gamma: 0.95
  lr: 0.001
  lr_final: null             # Adam's rate after lr_decay_frames, linearly from lr (null: constant, the paper's)
  lr_decay_frames: 30000
  betas: [0.9, 0.999]
  clutter_weight: 1.0        # auxiliary loss: branch I's features predict the free depth per strip of the frame (paper: 0)
  image_lr_scale: 0.1        # branch I's rate as a share of lr (paper: 1; at 1e-3 its convs die in 50 updates)
  batch_size: 32
  buffer_size: 20000         # paper: 800
  target_update_interval: 100  # C; paper: 10
  epsilon_train: 0.1
  epsilon_mission: 0.05
  epsilon_start: 1.0         # ε annealed from here to epsilon_train over epsilon_anneal_frames (paper: constant 0.1)
  epsilon_anneal_frames: 10000
  epsilon_revisit: null      # ε in steps after a revisit (null: epsilon_train; a departure from the paper, off)
  greedy_masked: true        # greedy over the valid moves (paper: over all four, invalid ones punished)
  mask_next_action: true
  prioritized: false         # prioritised replay by TD error (Schaul et al. 2016; a departure from the paper, off)
  priority_alpha: 0.3        # exponent of the squared TD error (0.3: |δ|^0.6)
  priority_beta: 0.4         # importance-weight exponent, annealed to 1 over priority_beta_frames
  priority_beta_frames: 30000
  n_steps: 1                 # n-step TD targets (TorchRL's MultiStepTransform on the replay); 1: TD(0), the paper's
  sequence_length: 8
  loss_function: l2
  precision: auto            # network passes: auto (bf16 where the CPU/GPU has native bf16), fp32 or bf16
  weight_average: null       # the weights a run ends with: null the last update's (the paper's), ema or swa
  average_start_frames: 0    # frames before the average takes its first update
  ema_decay: 0.998           # with ema: the old average's share per update

evaluation:
  episodes: 200              # greedy (ε = 0) decision maps on an unseen forest after training; 0 skips it
  world_seed: null           # the unseen forest; null: env.seed + 1000
  mission_distance: 100.0    # F100
  max_decision_maps: 60      # the mission fails when it needs more decision maps than this
  correction: true           # the action-control correction, as in the paper's missions
  learn: false               # keep learning online during the mission (issue 5's missions do)
  video: true                # write the mission's camera frames as a GIF in the run directory
  loop_limit: 3              # a mission's decision map fails once the UAV enters one of its cells a 4th time (null: off)
  retarget_failed: true      # and its T_cell is set aside until a map succeeds closer to ĝ (both departures from the paper)

run:
  root: runs                 # run directories go to <root>/<date>-<algo>-<seed>/
  dir: null                  # an explicit run directory (tests); default: <root>/<date>-<algo>-<seed>
  progress: true             # tqdm progress bars

hydra:
  run:
    dir: .
  output_subdir: null
