# The Q-value decay experiment of Section "Extended Double Deep Q-Network" (the DDQN* and EDDQN box plots).
# e.g. `python recipes/q_value_decay.py rounds=100 next_state=same logger=wandb`
# Every key, its default and what it does: pipeline.cli.schemas.QValueDecaySettings (seed, samples, reward, rounds,
# next_state, algos, runs, run.root, run.dir; learner.*: modules.LearnerConfig).
defaults:
  - q_value_decay_schema
  - logger: none          # none | wandb (offline by default) | csv | tensorboard
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

learner:
  target_update_interval: 10  # C: the paper's Table hyper-parameters (LearnerConfig's default is 100)

hydra:
  run:
    dir: .
  output_subdir: null
