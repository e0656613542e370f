# Weights & Biases, offline by default (logger.mode): the run lands in <run dir>/wandb and `wandb sync` uploads it
# later; logger.project names the project (pipeline.training.run_config.LoggerSettings).
backend: wandb
