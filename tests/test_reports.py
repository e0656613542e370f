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
                  "steps_avg": 5.0, "reward_avg": 0.5, "wall_time_s": 60.0, **values}
        (d / "mission.json").write_text(json.dumps(report))


def mission(success: bool, time: float, obstacles: int, predictions: int, corrections: int, random: int,
            spl: float = 0.0, **extra) -> dict:
    """A record whose SPL by the moves flown is `spl`: 100 steps, a shortest path of 100 · spl m, and every move but
    the blocked ones moved a cell (path 100 − obstacles m)."""
    return dict(success=success, sim_time_s=time, obstacles=obstacles, predictions=predictions,
                corrections=corrections, random=random, steps=100, shortest_path=100 * spl,
                path_length=100.0 - obstacles, **extra)


def test_mean_and_student_t_interval_over_seeds():
    assert mean_ci([3.0]) == (3.0, None)
    m, half = mean_ci([1.0, 2.0, 3.0, 4.0])
    # sd = sqrt(5/3) = 1.29099; t(0.975, 3) = 3.18245; half = 3.18245 * 1.29099 / 2
    assert m == pytest.approx(2.5) and half == pytest.approx(2.0543, abs=1e-4)
    assert fmt([2.0]) == "2.0" and fmt([]) == "–"
    assert fmt([1.0, 1.0, 1.0]) == "1.0 ± 0.0"
    assert fmt([0.5, 0.0], 3) == "0.250 ± 3.177"  # t(0.975, 1) = 12.706; sd 0.35355 / sqrt(2)


WEATHER = ("s15", "d15", "f15", "s30", "d30", "f30")


def test_tables_in_the_paper_layout_with_the_papers_numbers_beside(tmp_path):
    for seed, (t100, ok) in enumerate([(300.0, True), (500.0, False)]):
        flights = {"F100": mission(ok, t100, 8, 200, 100, 20, spl=0.5 if ok else 0.0, steps_per_map=[10, 12, 4],
                                   optimal_steps_per_map=[8, None, 9], reached_per_map=[True, True, False])}
        flights.update({t: mission(True, 1000.0, 10, 900, 400, 50, spl=0.6) for t in WEATHER})
        write_run(tmp_path, "eddqn", seed, dict(steps_avg=10.0 + seed, completed=40 + 10 * seed, reward_avg=-1.0,
                                                time_s=600.0, reached_criterion=bool(seed), env_steps=40000),
                  flights)
    write_run(tmp_path, "drqn100", 0, dict(steps_avg=20.0, completed=5, reward_avg=-3.0, time_s=120.0,
                                           reached_criterion=True, env_steps=31000),
              {t: mission(t != "s15", 800.0, 4, 700, 300, 40) for t in WEATHER})
    written = {p.name for p in build_tables(tmp_path)}
    assert {"training_forest.md", "test_sizes.md", "test_weather.md", "ddrn_ours.md", "summary.md"} <= written
    with open(tmp_path / "tables" / "training_forest.csv") as f:
        rows = {r["Approach"]: r for r in csv.DictReader(f)}
    assert rows["EDDQN"]["seeds"] == "2"
    assert rows["EDDQN"]["criterion reached"] == "1/2 (not reached in 40 000 frames)"
    assert rows["EDDQN"]["Steps (avg)"] == "10.50 ± 6.35 / 64.21"  # (10 + 11) / 2; 12.706 * 0.7071 / sqrt(2)
    assert rows["EDDQN"]["Completed"] == "45 ± 64 / 321"
    assert rows["DRQN*100"]["Time (min)"] == "2.0 / 659.4"  # 120 s, one seed; the paper's 10.99 h
    with open(tmp_path / "tables" / "test_sizes.csv") as f:
        [row] = list(csv.DictReader(f))
    assert row["Method"] == "EDDQN" and row["Test"] == "I F100" and row["completed"] == "1/2"
    assert row["Time (ours / paper)"] == "300.0 s / 368.2 s"  # the completed flight only
    assert row["Obstacles (ours / paper)"] == "8 / 8"
    assert row["SPL"] == "0.250 ± 3.177"  # every flight, a failure counting 0
    # by path: 50 m over 100 − 8 = 92 m moved, 0.5435, and 0; half-width 12.706 · (0.5435 / √2) / √2 = 3.453
    assert row["SPL by path"] == "0.272 ± 3.453"
    # 10 / 8: the map without an optimum left out, and the failed one (cut after 4 of its 9 steps) too
    assert row["steps ÷ optimum"] == "1.25"
    assert row["maps failed"] == "1"  # of the completed flight
    with open(tmp_path / "tables" / "test_weather.csv") as f:
        rows = {(r["Method"], r["Test"]): r for r in csv.DictReader(f)}
    assert rows[("DRQN*100", "III s15")]["completed"] == "0/1"
    assert rows[("DRQN*100", "III s15")]["Time (ours / paper)"] == "fail / 26.38 min"
    assert rows[("EDDQN", "VI s30")]["Time (ours / paper)"] == "16.67 ± 0.00 min / 30.96 min"
    with open(tmp_path / "tables" / "ddrn_ours.csv") as f:
        rows = list(csv.DictReader(f))
    # DRQN*100 failed s15, so only EDDQN completed all six: the table is built from it alone
    assert [(r["Test"], r["Approach"]) for r in rows] == [(t, "EDDQN") for t in ("III", "IV", "V", "VI", "VII",
                                                                                "VIII")]
    assert rows[0]["Time (min)"] == "16.67 ± 0.00 / 29.63"
    assert "(EDDQN; the paper: DRQN*100 and EDDQN)" in (tmp_path / "tables" / "ddrn_ours.md").read_text()
    with open(tmp_path / "tables" / "summary.csv") as f:
        rows = {r["Approach"]: r for r in csv.DictReader(f)}
    # (7 + 6) / 2: no seed has flown all ten yet
    assert rows["EDDQN"]["tests completed per seed (ours / paper, of 10)"] == "6.5 / 10 (so far)"
    assert rows["EDDQN"]["tests flown per seed"] == "7 / 7"
    assert rows["DRQN*100"]["all weather tests completed"] == "no"
    assert (tmp_path / "tables" / "routes_F100.png").exists()


def test_spl_counts_blocked_moves_and_corrections_read_na_under_masked_greedy(tmp_path):
    # ddqn-2's S400 of the archive: 564 m shortest, 935 moves of which 225 blocked, 710 m moved; written before
    # "spl_path" existed, its "spl" (path-based, 0.794) is recomputed, not read.
    s400 = dict(success=True, sim_time_s=1118.9, obstacles=225, predictions=891, corrections=0, random=44, steps=935,
                shortest_path=564.0, path_length=710.0, spl=0.7944)
    write_run(tmp_path, "ddqn", 2, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0,
                                        reached_criterion=True, env_steps=30000), {"S400": s400})
    (tmp_path / "ddqn-2" / "config.yaml").write_text("learner:\n  greedy_masked: true\n")
    write_run(tmp_path, "dqn", 0, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0,
                                       reached_criterion=True, env_steps=30000),
              {"S400": {**s400, "corrections": 7, "greedy_masked": False}})  # the paper's rule: corrections fire
    build_tables(tmp_path)
    with open(tmp_path / "tables" / "test_domains.csv") as f:
        rows = {r["Method"]: r for r in csv.DictReader(f)}
    assert rows["DDQN*"]["SPL"] == "0.603"  # 564 / 935
    assert rows["DDQN*"]["SPL by path"] == "0.794"  # 564 / 710
    assert rows["DDQN*"]["Corrections (ours / paper)"].startswith("n/a (masked greedy) / ")
    assert rows["DQN*"]["Corrections (ours / paper)"].startswith("7 / ")
    assert rows["DDQN*"]["collisions"] == "0"


def test_the_jobs_table_lists_the_planned_jobs_not_started_yet(tmp_path):
    from pipeline.evaluation.reports import jobs_table

    assert jobs_table(tmp_path / "tables", tmp_path) is None  # nothing started, nothing planned
    jobs_table(tmp_path / "tables", tmp_path, planned=["eddqn-2", "ddqn-0"])
    with open(tmp_path / "tables" / "jobs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["job"], r["state"], r["tests missing"]) for r in rows] == [("ddqn-0", "not started", "all"),
                                                                         ("eddqn-2", "not started", "all")]


def test_a_seed_still_flying_does_not_count_as_failures(tmp_path):
    every = ("F100", "F400", *WEATHER, "P400", "S400")
    for seed, tests in ((0, every), (1, every[:3])):  # seed 1 has flown 3 of 10 so far, one of them failed
        write_run(tmp_path, "ddqn", seed, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0,
                                               reached_criterion=True, env_steps=30000),
                  {t: mission(ok, 900.0, 0, 800, 0, 40, spl=0.6 if ok else 0.0)
                   for t in tests for ok in [not (seed == 1 and t == "s15")]})
    build_tables(tmp_path)
    with open(tmp_path / "tables" / "summary.csv") as f:
        [row] = list(csv.DictReader(f))
    assert row["seeds"] == "2" and row["tests flown per seed"] == "10 / 3"
    assert row["tests completed per seed (ours / paper, of 10)"] == "10.0 / 7"  # seed 0 alone has flown all ten
    assert row["SPL (mean of the tests flown)"] == "0.500 ± 1.271"  # seeds 0.6 and 0.4: mean 0.5, t 12.706 * 0.1


def paper_tables(*overrides: str) -> subprocess.CompletedProcess:
    recipe = Path(__file__).resolve().parents[1] / "recipes" / "paper_tables.py"
    return subprocess.run([sys.executable, str(recipe), *overrides], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def test_the_tables_recipe_rebuilds_tables_from_run_directories(tmp_path):
    write_run(tmp_path, "eddqn", 0, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0, env_steps=9000,
                                         reached_criterion=True), {"F100": mission(True, 300.0, 8, 200, 100, 20)})
    proc = paper_tables("tables_only=true", f"root={tmp_path}", "progress=false")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"tables in {tmp_path / 'tables'}" in proc.stdout
    assert "| EDDQN | I F100 | 1/1 | 300.0 s / 368.2 s |" in proc.stdout


def test_the_tables_recipe_refuses_an_unknown_algorithm_with_one_line(tmp_path):
    proc = paper_tables("algos=[ddqn,rainbow]", f"root={tmp_path / 'root'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert [line for line in proc.stderr.splitlines() if line.startswith("error:")] == [
        "error: algo must be one of eddqn, ddqn, dqn, drqn100, drqn1000; got 'rainbow'"]
    assert not (tmp_path / "root").exists()


def write_pair(root: Path, algo: str, seed: int, draw: int, test: str, steps: int, route: list) -> None:
    d = root / f"{algo}-{seed}" / "weather_pairs" / f"{draw}-{test}"
    d.mkdir(parents=True)
    (d / "mission.json").write_text(json.dumps({"algo": algo, "mission": test, "steps": steps, "route": route,
                                                "success": True, "shortest_path": 100.0, "path_length": float(steps),
                                                "blocked": [],
                                                "wall_time_s": 0.3 * steps}))


def test_weather_pairs_against_the_clear_flight_of_the_same_draw(tmp_path):
    for seed in (0, 1):
        write_run(tmp_path, "ddqn", seed, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=600.0,
                                               reached_criterion=True, env_steps=30000), {})
    clear = [[0, 0], [0, 1]]
    # seed 0: clear 100 steps; s15 110 (another route), s30 120. seed 1: clear 200; s15 200 (the same route), s30 180
    for seed, (c, light, heavy) in enumerate([(100, 110, 120), (200, 200, 180)]):
        write_pair(tmp_path, "ddqn", seed, 0, "F400", c, clear)
        write_pair(tmp_path, "ddqn", seed, 0, "s15", light, clear if light == c else [[0, 0], [1, 0]])
        write_pair(tmp_path, "ddqn", seed, 0, "s30", heavy, [[0, 0], [1, 1]])
    build_tables(tmp_path)
    with open(tmp_path / "tables" / "weather_pairs.csv") as f:
        rows = {r["Test"]: r for r in csv.DictReader(f)}
    assert rows["III s15"]["pairs"] == "2" and rows["III s15"]["route differs from clear"] == "1/2"
    assert rows["III s15"]["steps ÷ clear's"].startswith("1.05 ± ")  # (1.10 + 1.00) / 2
    assert rows["VI s30"]["steps ÷ clear's"].startswith("1.05 ± ")  # (1.20 + 0.90) / 2
    assert rows["VI s30"]["route differs from clear"] == "2/2"
    with open(tmp_path / "tables" / "weather_order.csv") as f:
        [snow] = list(csv.DictReader(f))
    assert snow["kind"] == "snow" and snow["heavy costs more"] == "1/2" and snow["same steps"] == "0/2"


def test_job_costs_add_training_tests_and_weather_pairs_per_job(tmp_path):
    # ddqn-0: 30 min of training, tests 60 + 120 s = 3 min, pairs 30 s (F400, 100 steps) + 90 s (s15, 300 steps)
    # = 2 min: 35 min = 0.58 h. eddqn-0: 60 min, one test of 600 s = 10 min, no pairs yet: 70 min = 1.17 h.
    write_run(tmp_path, "eddqn", 0, dict(steps_avg=90.0, completed=5, reward_avg=-2.0, time_s=3600.0,
                                         reached_criterion=False, env_steps=40000),
              {"F100": mission(False, 900.0, 0, 800, 0, 40, wall_time_s=600.0)})
    write_run(tmp_path, "ddqn", 0, dict(steps_avg=10.0, completed=40, reward_avg=-1.0, time_s=1800.0,
                                        reached_criterion=True, env_steps=30000),
              {"F100": mission(True, 300.0, 0, 200, 0, 20, wall_time_s=60.0),
               "F400": mission(True, 900.0, 0, 800, 0, 40, wall_time_s=120.0)})
    write_pair(tmp_path, "ddqn", 0, 0, "F400", 100, [[0, 0]])
    write_pair(tmp_path, "ddqn", 0, 0, "s15", 300, [[0, 0]])
    (tmp_path / "ddqn-1").mkdir()  # still training: no summary.json, so no cost yet
    build_tables(tmp_path)
    with open(tmp_path / "tables" / "job_costs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["job"] for r in rows] == ["ddqn-0", "eddqn-0", "all 2 jobs"]  # the paper's order of approaches
    ddqn, eddqn, total = rows
    assert (ddqn["training (min)"], ddqn["tests flown"], ddqn["tests (min)"]) == ("30.0", "2", "3.0")
    assert (ddqn["weather pairs flown"], ddqn["weather pairs (min)"], ddqn["job so far (h)"]) == ("2", "2.0", "0.58")
    assert (eddqn["training frames"], eddqn["tests (min)"], eddqn["weather pairs (min)"]) == ("40000", "10.0", "0.0")
    assert eddqn["job so far (h)"] == "1.17"
    assert (total["training (min)"], total["tests (min)"], total["job so far (h)"]) == ("90.0", "13.0", "1.75")
