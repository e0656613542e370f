# @package _global_
# The paper's literal settings (Table hyper-parameters, Table network_structure's dense map branch, T_cell as the
# cell of m̂ ∩ T_sa closest to ĝ whether or not it can be reached, only bumped-into obstacles recorded, a constant
# ε = 0.1 and an argmax over all four moves). Agents do not reach the criterion with them (docs/results.md).
# `python recipes/eddqn_forest.py settings=paper algo=eddqn` is the paper's main job as written.
setting: paper
algo:
  map_branch: dense
  image_activation: relu
  visit_plane: false
  uav_readout: false
  distance_plane: false
env:
  reachable_target: false
  sense_neighbours: false
  route_memory: mission      # m̂ shows every cell flown since the mission began (the earlier literal reading)
train:
  min_frames: 0              # stop at the first 50 in a row
evaluation:
  loop_limit: null           # a looping decision map runs to its step limit
  retarget_failed: false     # and the next one may aim at the same T_cell
learner:
  buffer_size: 800
  target_update_interval: 10
  epsilon_start: 0.1
  epsilon_anneal_frames: 0
  greedy_masked: false
  image_lr_scale: 1.0
  clutter_weight: 0.0
