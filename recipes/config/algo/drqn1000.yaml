# DRQN*1000: the dual-branch network with an LSTM of 1000 hidden units, trained on replayed sequences
name: drqn1000
