# The standard preset over five seeds (the paper's tables average one run each; five give a usable interval).
# Fields: pipeline.cli.schemas.PresetSettings; mission: pipeline.evaluation.jobs.MissionRules (its defaults: the
# multirotor tests learning online at the run's epsilon_mission, the loop cut and the retarget rule).
name: full
seeds: [0, 1, 2, 3, 4]
train_overrides: [train.max_frames=40000, evaluation.episodes=100, logger=csv]
mission:
  max_decision_maps: 200   # a test fails beyond this (a trained model flies F400 in ~65)
  max_flight_time_s: 3000  # and once its flight passes 50 simulated minutes: a battery's end. The paper's longest
                           # completed test took 45.65 min (DRQN*1000, d15), canopy's 32.7 (docs/results.md)
  retarget_stalled: true   # a T_cell reached without getting closer to ĝ is set aside too (a wall wider than m̂)
weather_draws: 3             # the trained model flies F400 clear and under each weather with the same 3 ε-draws,
                             # frozen: the weather table's paired comparison (heavy against light, against clear)
