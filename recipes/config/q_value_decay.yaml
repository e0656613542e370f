# The Q-value decay experiment of Section "Extended Double Deep Q-Network" (the DDQN* and EDDQN box plots).
seed: 0
samples: 100            # state-action pairs, all rewarded as a free cell
reward: -0.04           # r_valid of Eq. (1)
rounds: 40              # update rounds; every round updates each sample once (mini-batches of learner.batch_size)
next_state: shuffled    # s' of sample i: "shuffled" (another sample's state) or "same" (s' = s, a revisit)
algos: [ddqn, eddqn]
learner:                # modules.LearnerConfig; the paper's Table hyper-parameters
  gamma: 0.95
  lr: 1.0e-3
  betas: [0.9, 0.999]
  batch_size: 32
  target_update_interval: 10
  mask_next_action: true
logger: null            # null | wandb (offline, never asks to log in) | csv | tensorboard

hydra:
  run:
    dir: runs/q_value_decay/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
