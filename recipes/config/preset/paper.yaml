# The paper as written: settings=paper (Table hyper-parameters, the dense map branch, the literal T_cell rule),
# stop at the first 50 in a row (train.min_frames=0) or the paper's cap of 1 500 episodes (no frame cap), and the
# paper's missions: no loop cut, a failed T_cell may be aimed at again. Expect failures (docs/results.md).
# Fields: pipeline.cli.schemas.PresetSettings; mission: pipeline.evaluation.jobs.MissionRules.
name: paper
seeds: [0, 1, 2]
train_overrides: [settings=paper, train.min_frames=0, evaluation.episodes=100, logger=csv]
mission:
  loop_limit: null
  retarget_failed: false
