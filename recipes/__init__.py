"""Entry points (thin hydra apps) and their config tree, `recipes/config/`, installed with the package.

Run from a checkout (`python recipes/eddqn_forest.py ...`) or from an installed canopy (`python -m
recipes.eddqn_forest ...`); both find `config/` beside the recipe. Only these scripts end the process: library code
raises, and each recipe turns what `pipeline.cli.command_line.exit_status` knows into one line and an exit status.
"""
