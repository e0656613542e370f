"""CLI glue: what the recipes (recipes/*.py) do once hydra has composed their config, and how they fail.

- `command_line`: hydra's refusals as one line, and `exit_status`, the one line and exit status of an error.
- `recipe`: train, then report (recipes/eddqn_forest.py). `mission_recipe`: one mission (recipes/mission.py).
- `tables_recipe`: train every algorithm, fly Tests I–X, tabulate (recipes/paper_tables.py).

Nothing here ends the process: functions raise, and the recipes call `sys.exit`.
"""
