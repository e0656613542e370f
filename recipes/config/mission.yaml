# A mission from a trained model: `python recipes/mission.py checkpoint=runs/<run> mission=F400`.
# The model keeps learning in flight (ε = 0.05, the action-control correction on) and the updated checkpoint is
# written with the report, in <checkpoint>/missions/<mission>-<date>/ unless `out` says otherwise.
defaults:
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

checkpoint: ???              # a training run directory, or an earlier mission directory
mission: F100                # F100 | F400 | s15 | d15 | f15 | s30 | d30 | f30 | P400 | S400 (| P100 | S100)
mode: multirotor             # multirotor (quadrotor physics, the paper's missions) | computer_vision
seed: 0                      # episode and weather seed
learn: true                  # online learning: one mini-batch update after each decision map (Algorithm 1)
correction: true             # the action-control correction
max_decision_maps: 400       # the mission fails when it needs more decision maps than this
max_steps: null              # override the decision-map step limit of the training config
loop_limit: 3                # a decision map fails once the UAV enters one of its cells more than this often (null: off)
retarget_failed: true        # failed maps' T_cells are set aside until a map succeeds closer to ĝ (null + false: the paper's rule)
route_memory: null           # the route m̂ shows: null keeps the run's env.route_memory | decision_map | mission
video: true                  # write the camera frames as a GIF
out: null                    # mission directory; default <checkpoint>/missions/<mission>-<date>
progress: true               # a progress bar over the decision maps

hydra:
  run:
    dir: .
  output_subdir: null
