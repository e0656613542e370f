"""A protocol's results kept without the weights (pipeline/evaluation/archive.py): the tables built from the
archive are the root's, a new root restored from it skips the finished jobs, and an archive of another protocol
is refused."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import pytest

from pipeline.evaluation.archive import archive, restore
from pipeline.evaluation.jobs import job_status
from pipeline.evaluation.launchers import LauncherConfig, launch
from pipeline.evaluation.reports import build_tables
from tests.protocol_helpers import TINY, paper_tables, tiny_job


def tables_text(root):
    return {p.name: p.read_text() for p in build_tables(root)}


def test_an_archive_holds_the_results_without_weights_and_restores_the_finished_jobs(tmp_path):
    root, kept = tmp_path / "root", tmp_path / "kept"
    job = tiny_job(root)
    assert launch([job], LauncherConfig(workers=1))["ddqn-0"]["state"] == "done"
    (root / "protocol.json").write_text(json.dumps({"preset": "tiny"}))
    assert archive(root, kept) == ["ddqn-0"]

    files = sorted(str(p.relative_to(kept)) for p in kept.rglob("*") if p.is_file())
    assert "ddqn-0/sequence/02-P100/mission.json" in files and "jobs/ddqn-0/status.json" in files
    assert not [f for f in files if f.endswith((".pt", ".png")) or "/model/" in f or "checkpoint" in f]
    assert sum((kept / f).stat().st_size for f in files) < 50_000  # the root's weights are megabytes
    assert tables_text(kept) == tables_text(root)  # the jobs table too: the job's root is where it lies

    # A new root (the old one lost): the finished job comes back from the archive and nothing is flown again.
    fresh = replace(job, root=str(tmp_path / "fresh"))
    assert restore(kept, tmp_path / "fresh", [fresh]) == ["ddqn-0"]
    assert job_status(fresh)["state"] == "done"
    assert json.loads((fresh.job_dir / "job.json").read_text())["root"] == str(tmp_path / "fresh")
    assert restore(kept, tmp_path / "fresh", [fresh]) == []  # the root holds it now


def test_a_job_is_archived_whole_and_an_unfinished_one_is_not_restored(tmp_path):
    root, kept = tmp_path / "root", tmp_path / "kept"
    job = tiny_job(root)
    launch([job], LauncherConfig(workers=1))
    (root / "protocol.json").write_text(json.dumps({"preset": "tiny"}))
    archive(root, kept)
    # The job starts over (its root was lost): archived again after one test, it keeps nothing of the first
    # attempt's second test.
    shutil.rmtree(job.test_dir(1))
    archive(root, kept)
    assert not (kept / "ddqn-0" / "sequence" / "02-P100").exists()
    assert (kept / "ddqn-0" / "sequence" / "01-F100" / "mission.json").is_file()
    fresh = replace(job, root=str(tmp_path / "fresh"))
    assert restore(kept, tmp_path / "fresh", [fresh]) == []  # it had not finished: it will run from the start
    assert job_status(fresh)["state"] == "pending"


def test_the_q_value_decay_figures_are_archived_without_their_run_lock(tmp_path):
    root, kept = tmp_path / "root", tmp_path / "kept"
    figure = root / "tables" / "q_value_decay-0"
    figure.mkdir(parents=True)
    (root / "protocol.json").write_text(json.dumps({"preset": "tiny"}))
    (figure / "summary.json").write_text("{}")
    (figure / ".lock").touch()  # the recipe's run directory lock: scaffolding, not a result
    assert archive(root, kept) == []
    assert sorted(p.name for p in (kept / "tables" / "q_value_decay-0").iterdir()) == ["summary.json"]


def test_an_archive_of_another_protocol_is_refused_and_left_as_it_was(tmp_path):
    root, kept = tmp_path / "root", tmp_path / "kept"
    (root / "jobs").mkdir(parents=True)
    (root / "protocol.json").write_text(json.dumps({"preset": "quick"}))
    kept.mkdir()
    (kept / "protocol.json").write_text(json.dumps({"preset": "standard"}))
    with pytest.raises(ValueError, match="holds another protocol's results"):
        archive(root, kept)
    assert [p.name for p in kept.iterdir()] == ["protocol.json"]


def test_the_recipe_builds_the_tables_in_the_archive_and_refuses_a_foreign_one(tmp_path):
    root, kept = tmp_path / "quick", tmp_path / "kept"
    tiny = "preset.train_overrides=[" + ",".join(f"'{o}'" for o in TINY) + "]"  # grid-only: seconds, not minutes
    args = ("algos=[ddqn]", "tests=[F100]", f"root={root}", "launcher.workers=1", "preset.weather_draws=0", tiny,
            "progress=false")
    proc = paper_tables(*args, f"archive={kept}")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"archived into {kept}: ddqn-0" in proc.stdout and f"tables in {kept / 'tables'}" in proc.stdout
    assert (kept / "tables" / "summary.md").is_file() and not list(kept.rglob("*.pt"))
    shutil.rmtree(root)  # the machine lost the root: the same command restores the job and runs nothing
    again = paper_tables(*args, f"archive={kept}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert "restored from" in again.stdout and "1 jobs, 1 done, 0 to run" in again.stdout
    other = paper_tables("preset=standard", "algos=[ddqn]", f"root={tmp_path / 'other'}", f"archive={kept}")
    assert other.returncode == 2 and "archive=" in other.stderr and "holds another protocol's runs" in other.stderr
    assert not (tmp_path / "other").exists()


@pytest.mark.parametrize("record, rules_since", [
    ("standard", ("preset.mission.max_flight_time_s=null", "preset.mission.retarget_stalled=false")),
    ("standard-v3", ("preset.mission.retarget_stalled=false",)),
])
def test_an_archive_flown_before_a_rule_is_another_protocol_until_its_rules_are_given(record, rules_since):
    """A protocol.json reads a rule it predates as the rule's default (off): docs/protocol/standard was flown
    before the flight budget and the stalled-T_cell rule, standard-v3 before the second. The preset, which sets
    both, is then another protocol; the archive's own rules continue it."""
    from pathlib import Path

    from pipeline.cli.tables_recipe import plan_protocol, tables_settings
    from tests.test_config_errors import compose_config

    kept = Path(__file__).resolve().parents[1] / "docs" / "protocol" / record
    preset = tables_settings(compose_config("paper_tables", "preset=standard", f"archive={kept}", "tables_only=true"))
    assert preset.preset.mission.max_flight_time_s == 3000 and preset.preset.mission.retarget_stalled
    with pytest.raises(ValueError, match=r"holds another protocol's runs \(its rules differ"):
        plan_protocol(preset)
    own = tables_settings(compose_config("paper_tables", "preset=standard", f"archive={kept}", "tables_only=true",
                                         *rules_since))
    assert plan_protocol(own).rules.retarget_stalled is False
