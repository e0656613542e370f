"""The pipeline between the recipes and {envs, modules}, one folder per concern (nothing here is imported eagerly):

- `pipeline.training`: the training loop and what it owns (agent, replay, episodes, checkpoints, run directories,
  loggers, the env record for an exact resume, config checks).
- `pipeline.collection`: collectors over `envs.EnvFactory`'s envs, single-process to Ray, behind one guard.
- `pipeline.evaluation`: the greedy evaluation, missions, the paper's test protocol, policy traces, tables, plots.
- `pipeline.cli`: what the recipes share once hydra has composed a config, and their one-line errors.
"""
