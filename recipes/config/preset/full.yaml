# The paper's experiment: training to the 50-streak criterion (cap 1 500 episodes), multirotor missions, five seeds.
name: full
seeds: [0, 1, 2, 3, 4]
train_overrides: [logger=none]
mode: multirotor
max_decision_maps: 400
max_steps: null
