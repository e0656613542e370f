"""The protocol's launchers (pipeline/evaluation/launchers.py): local, Ray and submitit run jobs to the end; a
failing worker is marked with its log, a busy job is left alone; bad protocol input is one line and writes
nothing."""

from __future__ import annotations

import json

import pytest

from pipeline.evaluation.jobs import finished_tests
from pipeline.evaluation.launchers import LauncherConfig, launch
from tests.protocol_helpers import REPO, error_lines, paper_tables, tiny_job


def test_a_failing_job_is_marked_failed_with_its_log_and_the_others_go_on(tmp_path):
    bad = tiny_job(tmp_path, "dqn", extra=("learner.lr=-1",))
    good = tiny_job(tmp_path, "ddqn")
    statuses = launch([bad, good], LauncherConfig(workers=2))
    assert statuses["ddqn-0"]["state"] == "done"
    assert statuses["dqn-0"]["state"] == "failed"
    assert statuses["dqn-0"]["why"] == "the worker exited with status 1"
    assert statuses["dqn-0"]["log"] == str(bad.log)
    assert "learner.lr" in bad.log.read_text()


def test_a_second_process_on_the_same_job_is_refused_not_failed(tmp_path):
    from pipeline.training.run_dir import RunLock

    job = tiny_job(tmp_path)
    job.job_dir.mkdir(parents=True)
    lock = RunLock.acquire(job.job_dir, key="test")
    try:
        status = launch([job], LauncherConfig(workers=1))["ddqn-0"]
    finally:
        lock.release()
    assert status["state"] == "pending" and "is in use by pid" in job.log.read_text()


def test_ray_launcher_on_a_local_ray_with_two_workers(tmp_path):
    pytest.importorskip("ray")
    jobs = [tiny_job(tmp_path, "ddqn"), tiny_job(tmp_path, "dqn")]
    statuses = launch(jobs, LauncherConfig(name="ray", workers=2))
    assert {s["state"] for s in statuses.values()} == {"done"}
    assert all(finished_tests(job) == 2 for job in jobs)
    assert "[ddqn-0] F100:" in jobs[0].log.read_text()


def test_submitit_launcher_on_its_local_executor(tmp_path):
    pytest.importorskip("submitit")
    jobs = [tiny_job(tmp_path, "ddqn"), tiny_job(tmp_path, "dqn", extra=("learner.lr=-1",))]
    statuses = launch(jobs, LauncherConfig(name="submitit", cluster="local"))
    assert statuses["ddqn-0"]["state"] == "done" and finished_tests(jobs[0]) == 2
    assert statuses["dqn-0"]["state"] == "failed" and "learner.lr" in statuses["dqn-0"]["why"]


def test_an_unknown_preset_is_one_line_and_writes_nothing(tmp_path):
    proc = paper_tables("preset=huge", f"root={tmp_path / 'root'}")
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert error_lines(proc) == ["error: preset=huge is not an option of preset; allowed: full, paper, quick, standard"]
    assert not (tmp_path / "root").exists()


@pytest.mark.parametrize("override, line", [
    ("launcher.name=kubernetes", "launcher.name must be one of local, ray, submitit; got 'kubernetes'"),
    ("tests=[F100,F900]", "mission must be one of F100, F400, s15, d15, f15, s30, d30, f30, P400, S400, P100, S100; "
                          "got 'F900'"),
    ("launcher.workers=0", "launcher.workers must be a positive int or null; got 0"),
])
def test_bad_protocol_values_are_one_line_before_anything_is_written(tmp_path, override, line):
    from pipeline.cli.command_line import compose_recipe
    from pipeline.cli.tables_recipe import plan_protocol, tables_settings

    with pytest.raises(ValueError) as err:
        plan_protocol(tables_settings(compose_recipe(REPO / "recipes" / "config", "paper_tables",
                                                     [override, f"root={tmp_path / 'root'}"])))
    assert str(err.value) == line
    assert not (tmp_path / "root").exists()


def test_a_root_of_another_protocol_is_refused(tmp_path):
    (tmp_path / "protocol.json").write_text(json.dumps({"preset": "standard", "train_overrides": [],
                                                        "tests": ["F100"], "rules": {}}))
    proc = paper_tables(f"root={tmp_path}")
    assert proc.returncode == 2
    assert error_lines(proc) == [f"error: root='{tmp_path}' holds another protocol's runs (its preset, rules, tests, "
                                 f"train_overrides differ: see {tmp_path / 'protocol.json'}); choose another root "
                                 "(nothing was written)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["protocol.json"]
