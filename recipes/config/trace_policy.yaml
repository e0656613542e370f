# What a trained agent does, step by step: `python recipes/trace_policy.py checkpoint=runs/<run>`.
# Acting only (computer-vision mode, nothing learned, the checkpoint untouched).
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???              # a training run directory, or a mission directory
episodes: 3                  # decision-map episodes to trace
epsilon: null                # exploration rate; null: the training value (learner.epsilon_train, 0.1)
correction: false            # the action-control correction (off while training in the paper, on in missions)
seed: 0                      # episode and ε seed
max_steps: null              # override the decision-map step limit of the training config
csv: null                    # also write every step as a row of this CSV file

hydra:
  run:
    dir: .
  output_subdir: null
