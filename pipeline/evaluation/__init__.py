"""Evaluation of a trained agent: what it does, and the paper's tables from the files it leaves.

- `greedy`: the greedy policy on decision maps of an unseen forest (summary.json "evaluation").
- `mission`: one mission ŝ to ĝ over decision maps, with the paper's counters (`MissionReport`, `run_mission`).
- `protocol`: Tests I–X flown one after another, learning online (`fly`, `write_report`, `run_sequence`).
- `policy_trace`: a trained agent's moves step by step. `reports`: the paper's tables from run directories.
- `plots`: training curves, mission routes, GIFs.
"""
