"""Evaluation of a trained agent: what it does, and the paper's tables from the files it leaves.

- `greedy`: the greedy policy on decision maps of an unseen forest (summary.json "evaluation").
- `mission`: one mission ŝ to ĝ over decision maps, with the paper's counters (`MissionReport`, `run_mission`).
- `protocol`: one test flown learning online, and its mission directory (`fly`, `write_report`).
- `jobs`: the protocol as resumable jobs, one per (algorithm, seed): train, then Tests I–X in order.
  `launchers`: where the jobs run (local processes, Ray, submitit). `paper_numbers`: the paper's tables.
- `policy_trace`: a trained agent's moves step by step. `reports`: the paper's tables from run directories.
- `plots`: training curves, mission routes, GIFs.
"""
