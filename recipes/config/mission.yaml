# A mission from a trained model: `python recipes/mission.py checkpoint=runs/<run> mission=F400`.
# The model keeps learning in flight (ε = 0.05, the action-control correction on) and the updated checkpoint is
# written with the report, in <checkpoint>/missions/<mission>-<date>/ unless `out` says otherwise. With
# learn=false the networks alone are read (a protocol test's sequence/NN-<test>/, whose model/ holds them, will do:
# the model that test left) and no checkpoint is written.
# Every key, its default and what it does: pipeline.cli.schemas.MissionSettings (mission, mode, seed, learn,
# correction, max_decision_maps, max_steps, loop_limit, retarget_failed, retarget_stalled, route_memory,
# max_flight_time_s, video, out, progress).
defaults:
  - mission_schema
  - _self_
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

hydra:
  run:
    dir: .
  output_subdir: null
