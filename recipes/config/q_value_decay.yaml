# The Q-value decay experiment of Section "Extended Double Deep Q-Network" (the DDQN* and EDDQN box plots).
# e.g. `python recipes/q_value_decay.py rounds=100 next_state=same logger=wandb`
defaults:
  - logger: none          # none | wandb (offline by default) | csv | tensorboard
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

seed: 0
samples: 100              # state-action pairs, all rewarded as a free cell
reward: -0.04             # r_valid of Eq. (1)
rounds: 40                # update rounds; each round updates every sample once (mini-batches of learner.batch_size)
next_state: shuffled      # s' of sample i: "shuffled" (another sample's state) or "same" (s' = s, a revisit)
algos: [ddqn, eddqn]
runs: null                # a protocol root (recipes/paper_tables.py): start from its trained <algo>-<seed> models
learner:                  # modules.LearnerConfig's fields (its defaults: γ 0.95, Adam 1e-3, batches of 32, ...)
  target_update_interval: 10  # C: the paper's Table hyper-parameters

run:
  root: runs/q_value_decay  # run directories go to <root>/<date>-q_value_decay-<seed>/
  dir: null                 # an explicit run directory (tests)

hydra:
  run:
    dir: .
  output_subdir: null
