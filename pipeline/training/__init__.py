"""Training in computer-vision mode (Algorithm 1) and everything the loop owns.

- `train`: the explicit loop, its settings (`train:`, `evaluation:`, `run:` nodes) and `validate`, which checks the
  whole config before anything is written.
- `agent`: network + learner + replay + env factory as a config describes them, fresh or read from a run directory.
- `replay`: the replay buffer (uniform, or slices for DRQN*). `episodes`: the success-streak criterion.
- `checkpoint`: sealed, verified torchrl.checkpoint directories; `TrainingDiverged`.
- `run_dir`: run directories (metrics.csv, summary.json) and their one-writer lock. `loggers`: wandb/csv/tensorboard.
- `env_replay`: the single-process collector's checkpoint (its carrier and the env's record, envs/recording.py),
  for an exact resume.
- `config_check`: config values against their annotations, one line naming the key (used by every recipe).
"""
