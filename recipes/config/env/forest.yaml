# envs.EnvConfig fields (see its docstring); the paper's training setting.
domain: forest
seed: 0
mission_distance: 100.0
world_size: null
mode: computer_vision
random_start: true
maps_per_mission: 1          # with random_start: decision maps chained from one random start (1: a fresh mission each)
near_goal_starts: 0.0        # with random_start: the fraction of missions starting within 4 cells of ĝ (its last map)
detour_starts: 0.0           # with random_start: the fraction of missions whose first m̂ needs a detour of >= 4 steps
max_steps: 100
reachable_target: true      # T_cell among cells reachable through free ones (false: the paper's rule, 27 % unsolvable)
sense_neighbours: true      # blocked neighbour cells recorded in M on arrival (false: only cells bumped into)
sense_ahead: 0              # an oracle: obstacles in the camera's wedge this many cells ahead recorded in M (0: off)
loop_limit: null             # training: only max_steps ends a decision map (missions set their own rules)
retarget_failed: false      # training: each decision map is a fresh mission, so there is nothing to retarget
route_memory: decision_map   # the route m̂ shows (and revisits count): this decision map's | mission (the whole way)
render: true                # false: grid-only, no pybullet (a constant black frame; pair with algo.image_branch=false)
width: 84
height: 84
fov: 90.0
view_distance: 20.0
altitude: 1.2
proximity: 1.0
weather: none               # snow15 | snow30 | dust15 | dust30 | fog15 | fog30 | none (a transform on the RGB frame)
