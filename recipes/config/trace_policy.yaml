# What a trained agent does, step by step: `python recipes/trace_policy.py checkpoint=runs/<run>`.
# Acting only (computer-vision mode, nothing learned, the checkpoint untouched).
# Every key, its default and what it does: pipeline.cli.schemas.TraceSettings (episodes, epsilon, correction, seed,
# max_steps, csv).
defaults:
  - trace_policy_schema
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

hydra:
  run:
    dir: .
  output_subdir: null
