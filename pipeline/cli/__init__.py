"""CLI glue: what the recipes (recipes/*.py) do once hydra has composed their config, and how they fail.

- `command_line`: hydra's refusals as one line, and `exit_status`, the one line and exit status of an error.
- `recipe`: train, then report (recipes/eddqn_forest.py). `mission_recipe`: one mission (recipes/mission.py).
- `tables_recipe`: train every algorithm, fly Tests I–X, tabulate (recipes/paper_tables.py).
- `schemas`: the typed configs of the recipes other than the main job (mission, trace, q_value_decay,
  paper_tables), registered in hydra's ConfigStore.

Nothing here ends the process but `command_line.end_process`, which the recipes call: functions raise.
"""
