# The forest of the paper's training setting: envs.EnvConfig's defaults (each field's line says what it does),
# e.g. env.seed=3 (another forest), env.render=false (grid-only, with algo.image_branch=false), env.weather=fog15.
