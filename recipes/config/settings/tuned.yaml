# @package _global_
# The settings that learn: the dataclasses' defaults (measured in docs/results.md). Nothing to change here: this
# file exists so that `settings=paper` has a counterpart (MainConfig.setting is tuned).
