# The main job: DDQN* trained in computer-vision mode on the default forest until 50 consecutive successful
# decision maps (or 1 500 episodes), a greedy evaluation on an unseen forest, then one F100-style mission.
# The default algorithm is DDQN*, not EDDQN: Eq. (eddqn)'s negated bootstrap cannot learn to navigate
# (docs/results.md); `algo=eddqn` runs the paper's operator exactly. The defaults are the settings that learn;
# `settings=paper` restores the paper's literal ones (Table hyper-parameters, the table's dense map branch, the
# paper's T_cell rule). Override anything, e.g. `python recipes/eddqn_forest.py algo=eddqn env.seed=3 logger=csv`.
#
# Every key and its default is a field of a dataclass, written there once with a line on what it does
# (`python recipes/eddqn_forest.py --cfg job` prints them all):
#   seed, device, resume, setting            pipeline.training.run_config.MainConfig
#   algo.*                                   modules.NetworkConfig (+ name, AlgoSettings)
#   env.*                                    envs.EnvConfig (+ weather, EnvSettings)
#   learner.*                                modules.LearnerConfig
#   settings=paper                           pipeline.training.run_config.PAPER_SETTINGS (the paper's values, once)
#   train.*, evaluation.*, run.*, logger.*   pipeline.training.run_config (TrainSettings, EvaluationSettings, ...)
#   collector.*                              recipes/config/collector/<kind>.yaml (options: collectors.OPTIONS)
defaults:
  - eddqn_forest_schema      # MainConfig, registered in hydra's ConfigStore: the keys, their types and defaults
  - algo: ddqn
  - env: forest
  - collector: single
  - logger: wandb
  - _self_
  - settings: tuned          # after _self_, so that settings=paper overrides the defaults (registered in Python:
                             # pipeline.training.run_config.PAPER_SETTINGS)
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

hydra:
  run:
    dir: .
  output_subdir: null
