# Minutes, not hours: one seed, a short training budget, computer-vision missions capped at a few decision maps.
# The numbers show the pipeline end to end; they are not the paper's experiment.
name: quick
seeds: [0]
train_overrides: [train.max_frames=256, train.updates_per_batch=4, logger=none]
mode: computer_vision
max_decision_maps: 8
max_steps: 40
