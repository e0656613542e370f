# A smoke run of the whole protocol in minutes (CI): one seed, 256 training frames, computer-vision missions
# capped at a few decision maps. The agents are untrained: the numbers show the pipeline, not the paper.
# Fields: pipeline.cli.schemas.PresetSettings; mission: pipeline.evaluation.jobs.MissionRules.
name: quick
seeds: [0]
train_overrides: [train.max_frames=256, train.min_frames=0, train.updates_per_batch=4, evaluation.episodes=0,
                  logger=none]
mission:
  mode: computer_vision
  max_decision_maps: 8
  max_steps: 40
weather_draws: 1             # paired weather flights (F400 clear and each weather, the same ε-draw, frozen model)
