# DRQN*100: the dual-branch network with an LSTM of 100 hidden units, trained on replayed sequences
name: drqn100
