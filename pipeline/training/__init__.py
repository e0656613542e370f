"""Training in computer-vision mode (Algorithm 1) and everything the loop owns.

- `train`: the explicit loop (collect, extend, update, record, log, checkpoint) and the stopping rule.
- `build`: everything a run needs from one config (`Training`), after `validate` has checked what no single node
  can before anything is written; a resumed run's state read back.
- `update_step`: one learning round, shared by training and missions that learn online. `loop_state`: the loop's
  counters and episode tracker. `summary`: summary.json (the paper's training-table columns, branch I's effect).
- `agent`: network + learner + replay + env factory as a config describes them, fresh or read from a run directory.
- `replay`: the replay buffer (uniform, or slices for DRQN*). `episodes`: the success-streak criterion.
- `checkpoint`: sealed, verified torchrl.checkpoint directories; `TrainingDiverged`.
- `run_dir`: run directories (metrics.csv, summary.json) and their one-writer lock. `loggers`: wandb/csv/tensorboard.
- `env_replay`: the single-process collector's checkpoint (its carrier and the env's record, envs/recording.py),
  for an exact resume.
- `run_config`: the main job's config as one typed record (`MainConfig`, hydra's schema), `main_config` the one
  place a composed config becomes it.
- `config_schema`: the recipes' schemas in hydra's ConfigStore, overrides and group choices checked against them
  before hydra composes; `config_check`: config values against their annotations, one line naming the key.
"""
