# The paper as written: settings=paper (Table hyper-parameters, the dense map branch, the literal T_cell rule),
# stop at the first 50 in a row (train.min_frames=0) or the paper's cap of 1 500 episodes (no frame cap), and the
# paper's missions: no loop cut, a failed T_cell may be aimed at again. Expect failures (docs/results.md).
name: paper
seeds: [0, 1, 2]
train_overrides: [settings=paper, train.min_frames=0, evaluation.episodes=100, logger=csv]
mission:
  mode: multirotor
  max_decision_maps: 400
  max_steps: null
  loop_limit: null
  retarget_failed: false
  epsilon: null
  learn: true
weather_draws: 0             # paired weather flights (F400 clear and each weather, the same ε-draws, frozen model)
weather_mode: computer_vision
