# DDQN*: double DQN, online argmax evaluated by the target network (Eq. ddqn)
name: ddqn
