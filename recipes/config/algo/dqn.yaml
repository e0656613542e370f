# DQN*: the frozen target network's max
name: dqn
