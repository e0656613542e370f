# The tuned settings (the main job's defaults), 5 algorithms x 3 seeds, every training capped at 40 000 frames so
# that an algorithm that never meets the criterion costs a known time; multirotor Tests I-X learning online at
# the run's epsilon_mission (0.05) with the model carried over, the tuned rule for failed decision maps (loop cut,
# retarget). Fields: pipeline.cli.schemas.PresetSettings; mission: pipeline.evaluation.jobs.MissionRules.
name: standard
seeds: [0, 1, 2]
train_overrides: [train.max_frames=40000, evaluation.episodes=100, logger=csv]
mission:
  max_decision_maps: 200   # a test fails beyond this (a trained model flies F400 in ~65)
  max_flight_time_s: 3000  # and once its flight passes 50 simulated minutes: a battery's end. The paper's longest
                           # completed test took 45.65 min (DRQN*1000, d15), canopy's 32.7 (docs/results.md)
  retarget_stalled: true   # a T_cell reached without getting closer to ĝ is set aside too (a wall wider than m̂)
weather_draws: 3             # the trained model flies F400 clear and under each weather with the same 3 ε-draws,
                             # frozen: the weather table's paired comparison (heavy against light, against clear)
