# DRQN*100: the dual-branch network with an LSTM of 100 hidden units, trained on replayed sequences
name: drqn100
# The plan prior adds to a feed-forward Q-head (DRQN*'s reads the LSTM), and the camera map was measured only for
# the feed-forward networks: DRQN* keeps the network it was measured with (docs/results.md)
plan_prior: false
camera_map: false
