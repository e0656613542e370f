# The paper's evaluation with trained agents: one job per (algorithm, seed) trains the main job's agent, then flies
# Tests I-X in the paper's order learning online; the tables are built from whatever has finished. The same
# command run again continues where it stopped. `python recipes/paper_tables.py preset=standard`.
# Every key, its default and what it does: pipeline.cli.schemas.TablesSettings (algos, seeds, tests, root,
# tables_only, progress; launcher.*: pipeline.evaluation.launchers.LauncherConfig, e.g. launcher.name=ray).
defaults:
  - paper_tables_schema
  - preset: quick
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

hydra:
  run:
    dir: .
  output_subdir: null
