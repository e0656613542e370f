# The standard preset over five seeds (the paper's tables average one run each; five give a usable interval).
name: full
seeds: [0, 1, 2, 3, 4]
train_overrides: [train.max_frames=40000, evaluation.episodes=100, logger=csv]
mission:
  mode: multirotor
  max_decision_maps: 200   # a test fails beyond this (a trained model flies F400 in ~65)
  max_steps: null
  loop_limit: 3
  retarget_failed: true
  epsilon: null
  learn: true
weather_draws: 3             # the trained model flies F400 clear and under each weather with the same 3 ε-draws,
weather_mode: computer_vision  # frozen: the weather table's paired comparison (heavy against light, against clear)
