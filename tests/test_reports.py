"""The paper's tables from run directories: numbers worked out by hand on hand-written reports."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.evaluation.reports import build_tables, fmt, mean_ci


def write_run(root: Path, algo: str, seed: int, summary: dict, missions: dict[str, dict]) -> None:
    run = root / f"{algo}-{seed}"
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({"algo": algo, "seed": seed, **summary}))
    for index, (test, values) in enumerate(missions.items()):
        d = run / "sequence" / f"{index + 1:02d}-{test}"
        d.mkdir(parents=True)
        report = {"algo": algo, "mission": test, "route": [[0, 0], [0, 1], [1, 1]], "blocked": [[1, 0]],
                  "steps_avg": 5.0, "reward_avg": 0.5, **values}
        (d / "mission.json").write_text(json.dumps(report))


def mission(success: bool, time: float, obstacles: int, predictions: int, corrections: int, random: int,
            spl: float = 0.0) -> dict:
    return dict(success=success, sim_time_s=time, obstacles=obstacles, predictions=predictions,
                corrections=corrections, random=random, spl=spl)


def test_mean_and_interval_over_seeds():
    assert mean_ci([3.0]) == (3.0, 3.0, 3.0)
    m, lo, hi = mean_ci([1.0, 2.0, 3.0, 4.0])
    assert m == pytest.approx(2.5)
    assert 1.0 <= lo < 2.5 < hi <= 4.0  # a bootstrap interval of the mean lies within the samples' range
    assert fmt([2.0]) == "2.0" and fmt([]) == "–"
    assert fmt([1.0, 1.0, 1.0]) == "1.0 ± 0.0"


def test_tables_in_the_paper_layout(tmp_path):
    for seed, (t100, ok) in enumerate([(300.0, True), (500.0, False)]):
        write_run(tmp_path, "eddqn", seed, dict(steps_avg=10.0 + seed, completed=40 + 10 * seed, reward_avg=-1.0,
                                                time_s=600.0, reached_criterion=bool(seed)),
                  {"F100": mission(ok, t100, 8, 200, 100, 20, spl=0.5 if ok else 0.0),
                   "s15": mission(True, 1000.0, 10, 900, 400, 50)})
    write_run(tmp_path, "drqn100", 0, dict(steps_avg=20.0, completed=5, reward_avg=-3.0, time_s=120.0,
                                           reached_criterion=False),
              {"s15": mission(False, 800.0, 4, 700, 300, 40)})
    written = {p.name for p in build_tables(tmp_path)}
    assert {"training_forest.md", "test_sizes.md", "test_weather.md", "ddrn_ours.md", "comparison.md"} <= written
    with open(tmp_path / "tables" / "training_forest.csv") as f:
        rows = {r["Approach"]: r for r in csv.DictReader(f)}
    assert rows["EDDQN"]["seeds"] == "2" and rows["EDDQN"]["criterion reached"] == "1/2"
    assert rows["EDDQN"]["Steps (avg)"].startswith("10.50 ± ")  # (10 + 11) / 2
    assert rows["EDDQN"]["Completed"].startswith("45.0 ± ")  # (40 + 50) / 2
    assert rows["DRQN*100"]["Time (min)"] == "2.0"  # 120 s, one seed: no interval
    with open(tmp_path / "tables" / "test_sizes.csv") as f:
        [row] = list(csv.DictReader(f))
    assert row["Method"] == "EDDQN" and row["Test"] == "I F100" and row["success"] == "1/2"
    assert row["Time (s)"].startswith("400.0 ± ")  # (300 + 500) / 2
    assert row["SPL"].startswith("0.250")  # (0.5 + 0) / 2
    with open(tmp_path / "tables" / "ddrn_ours.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["Test"], r["Approach"]) for r in rows] == [("III", "DRQN*100"), ("III", "EDDQN")]
    assert rows[1]["Time (min)"].startswith("16.67")  # 1000 s
    comparison = (tmp_path / "tables" / "comparison.md").read_text()
    assert "| EDDQN | 10.50 / 64.21 | 45.0 / 321 |" in comparison
    assert (tmp_path / "tables" / "routes_F100.png").exists()


def paper_tables(*overrides: str) -> subprocess.CompletedProcess:
    recipe = Path(__file__).resolve().parents[1] / "recipes" / "paper_tables.py"
    return subprocess.run([sys.executable, str(recipe), *overrides], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def test_the_tables_recipe_rebuilds_tables_from_run_directories(tmp_path):
    write_run(tmp_path, "eddqn", 0, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0,
                                         reached_criterion=True), {"F100": mission(True, 300.0, 8, 200, 100, 20)})
    proc = paper_tables("tables_only=true", f"root={tmp_path}", "progress=false")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"tables in {tmp_path / 'tables'}" in proc.stdout and "| EDDQN | I F100 | 1/1 |" in proc.stdout


def test_the_tables_recipe_refuses_an_unknown_algorithm_with_one_line(tmp_path):
    proc = paper_tables("algos=[ddqn,rainbow]", f"root={tmp_path / 'root'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert [line for line in proc.stderr.splitlines() if line.startswith("error:")] == [
        "error: algo must be one of eddqn, ddqn, dqn, drqn100, drqn1000; got 'rainbow'"]
    assert not (tmp_path / "root").exists()
