"""The paper's evaluation as resumable jobs (pipeline/evaluation/jobs.py): jobs end done, a rerun skips what
finished and leaves it byte-identical, a kill resumes; the quick preset end to end."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from pipeline.cli.tables_recipe import q_value_decay_figure
from pipeline.evaluation.jobs import finished_tests, job_status
from pipeline.evaluation.launchers import LauncherConfig, launch
from tests.protocol_helpers import REPO, files_of, paper_tables, tiny_job


def test_local_jobs_end_done_and_a_rerun_changes_nothing(tmp_path):
    jobs = [tiny_job(tmp_path, algo, extra=("train.max_frames=128",)) for algo in ("ddqn", "eddqn")]  # 100 states
    statuses = launch(jobs, LauncherConfig(workers=2))
    assert {name: s["state"] for name, s in statuses.items()} == {"ddqn-0": "done", "eddqn-0": "done"}
    for job in jobs:
        assert finished_tests(job) == 2 and (job.run_dir / "summary.json").is_file()
        first, last = job.test_dir(0), job.test_dir(1)
        assert (first / "model" / "checksums.json").is_file() and (last / "model" / "checksums.json").is_file()
        assert not (first / "checkpoint").exists()  # only the newest test keeps the replay
        assert (last / "checkpoint" / "checksums.json").is_file()
        assert json.loads((first / "mission.json").read_text())["mission"] == "F100"
    before = {job.name: files_of(job) for job in jobs}
    stamps = {p: p.stat().st_mtime_ns for job in jobs for p in job.run_dir.rglob("*") if p.is_file()}
    launch(jobs, LauncherConfig(workers=2))
    assert {job.name: files_of(job) for job in jobs} == before
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps  # nothing rewritten
    # The Q-value decay figure, from the two trained models (their networks, learners and replayed states).
    decay = q_value_decay_figure(tmp_path, rounds=3)
    summary = json.loads((decay / "summary.json").read_text())
    assert set(summary) == {"ddqn", "eddqn"} and len(summary["ddqn"]["median_per_round"]) == 4  # round 0 + 3
    assert summary["eddqn"]["self_loop_fixed_point"] == pytest.approx(-0.04 / 1.95)  # r / (1 + γ)
    assert (decay / "q_value_decay_eddqn.png").is_file()


def test_a_test_killed_in_flight_is_flown_again_from_the_model_the_previous_test_left(tmp_path):
    whole = tiny_job(tmp_path / "whole")
    launch([whole], LauncherConfig(workers=1))
    # The same job stopped after Test 1 (as a kill during Test 2 leaves it), then run again.
    cut = tiny_job(tmp_path / "cut", tests=("F100",))
    launch([cut], LauncherConfig(workers=1))
    half_written = cut.run_dir / "sequence" / "02-P100"
    half_written.mkdir()
    (half_written / "mission_row.csv").write_text("a killed flight's leftovers\n")
    resumed = tiny_job(tmp_path / "cut")
    assert job_status(resumed) == {"state": "flying", "tests": 1}
    assert launch([resumed], LauncherConfig(workers=1))["ddqn-0"]["state"] == "done"
    assert "flying P100 from" in resumed.log.read_text()
    ours = json.loads((resumed.test_dir(1) / "mission.json").read_text())
    theirs = json.loads((whole.test_dir(1) / "mission.json").read_text())
    for report in (ours, theirs):
        report.pop("wall_time_s")
    assert ours == theirs  # the same flight as without the interruption


def test_a_job_killed_in_training_resumes_from_its_checkpoint(tmp_path):
    job = tiny_job(tmp_path, extra=("train.max_frames=1000",))
    job.job_dir.mkdir(parents=True)
    (job.job_dir / "job.json").write_text(job.to_json())
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1")
    worker = subprocess.Popen([sys.executable, "-m", "pipeline.evaluation.jobs", str(job.job_dir / "job.json")],
                              cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (job.run_dir / "checkpoint" / "checksums.json").is_file():
        assert worker.poll() is None and time.monotonic() < deadline, "no checkpoint before the deadline"
        time.sleep(0.2)
    time.sleep(1.0)
    worker.send_signal(signal.SIGKILL)
    worker.wait()
    assert job_status(job)["state"] == "training"
    assert launch([job], LauncherConfig(workers=1))["ddqn-0"]["state"] == "done"
    assert f"resuming training from {job.run_dir}" in job.log.read_text()
    summary = json.loads((job.run_dir / "summary.json").read_text())
    assert summary["env_steps"] == 1024 and finished_tests(job) == 2  # 32 batches of 32: the first past 1 000


def test_the_quick_preset_end_to_end_through_the_recipe(tmp_path):
    """The CI smoke run: images, 256 frames, two tests and the paired weather flights; a rerun runs nothing."""
    root = tmp_path / "quick"
    args = ("algos=[ddqn]", "tests=[F100,s15]", f"root={root}", "launcher.workers=1")
    proc = paper_tables(*args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ddqn-0: done, 2 tests flown" in proc.stdout
    tables = {p.name for p in (root / "tables").glob("*.md")}
    assert {"training_forest.md", "test_sizes.md", "test_weather.md", "summary.md", "weather_pairs.md",
            "weather_order.md"} <= tables
    assert len(list((root / "ddqn-0" / "weather_pairs").glob("*/mission.json"))) == 7  # F400 + six weathers
    jobs = (root / "tables" / "jobs.csv").read_text().splitlines()
    assert jobs[1] == "ddqn-0,done,2/2,7/7,–,"  # what the tables hold: nothing missing
    again = paper_tables(*args)
    assert "1 jobs, 1 done, 0 to run" in again.stdout
