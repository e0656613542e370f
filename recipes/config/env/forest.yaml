# envs.EnvConfig fields (see its docstring); the paper's training setting.
domain: forest
seed: 0
mission_distance: 100.0
world_size: null
mode: computer_vision
random_start: true
max_steps: 100
width: 84
height: 84
fov: 90.0
view_distance: 20.0
altitude: 1.2
proximity: 1.0
weather: none               # snow15 | snow30 | dust15 | dust30 | fog15 | fog30 | none (a transform on the RGB frame)
