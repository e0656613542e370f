# Weights & Biases, offline by default: the run lands in <run dir>/wandb and `wandb sync` uploads it later.
backend: wandb
project: canopy
mode: offline                # offline | online
