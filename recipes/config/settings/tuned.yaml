# @package _global_
# The settings that learn (the defaults written in eddqn_forest.yaml and env/forest.yaml); measured in
# docs/results.md. Nothing to change here: this file exists so that `settings=paper` has a counterpart.
setting: tuned
