# The paper's tables from scratch: every algorithm trained, then flown through Tests I–X learning online, over
# seeds; tables and figures written from the run directories. `python recipes/paper_tables.py preset=full`.
defaults:
  - preset: quick
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

algos: [dqn, ddqn, drqn100, drqn1000, eddqn]
tests: [F100, F400, s15, d15, f15, s30, d30, f30, P400, S400]
root: null                   # output directory; default runs/paper_tables-<preset>-<date>
tables_only: false           # rebuild the tables from an existing root without running anything
progress: true

hydra:
  run:
    dir: .
  output_subdir: null
