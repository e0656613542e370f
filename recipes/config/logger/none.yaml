# metrics.csv and summary.json are written in the run directory whatever the logger.
backend: none
