# EDDQN: target r - γ·Q_target(s', argmax_a Q_online(s', a)) (Eq. eddqn)
name: eddqn
