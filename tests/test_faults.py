"""The fault script's checks (tests/faults.py) under pytest: damaged checkpoints, a second writer, kill -9 and
resume, bad values; each through the recipes in a subprocess, as a user would meet them."""

from __future__ import annotations

import subprocess
import sys

import faults
import pytest


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    return faults.make_run(tmp_path_factory.mktemp("faults") / "base")


@pytest.mark.parametrize("how", ["truncated", "scribbled", "nan"])
def test_a_damaged_checkpoint_is_refused_and_left_as_it_was(base_run, tmp_path, how):
    ok, detail = faults.check_damaged(base_run, tmp_path, how)
    assert ok, detail


def test_a_second_writer_is_refused_with_the_owners_pid(tmp_path):
    ok, detail = faults.check_second_writer(tmp_path)
    assert ok, detail


def test_a_run_killed_after_a_checkpoint_resumes_into_the_uninterrupted_run(tmp_path):
    ok, detail = faults.check_kill_resume(tmp_path)
    assert ok, detail


# The CLI path for a few of them (one of each kind); the rest are checked in-process in tests/test_config_errors.py.
CLI_BAD_VALUES = [case for case in faults.BAD_VALUES
                  if case[1] in (["learner.gamma=abc"], ["train.max_frame=5"], ["algo=rainbow"], []) or
                  case[0] == "q_value_decay.py"]


@pytest.mark.parametrize("name, overrides, key", CLI_BAD_VALUES, ids=lambda v: v if isinstance(v, str) else None)
def test_a_bad_value_is_one_line_naming_the_key_and_makes_no_run_directory(tmp_path, name, overrides, key):
    ok, detail = faults.check_bad_value(tmp_path, name, overrides, key)
    assert ok, detail


@pytest.mark.parametrize("override, key", [("learner.lr=-1", "learner.lr"), ("algo=rainbow", "algo"),
                                           ("env.domain=moon", "env.domain")])
def test_the_main_job_refuses_a_bad_value_before_torch_loads(tmp_path, override, key):
    """The main job's config is composed, typed and range-checked before the recipe imports the training: a bad
    value is one line in about a second, not after torch's, torchrl's and pybullet's imports."""
    script = ("import runpy, sys\n"
              f"sys.argv = ['eddqn_forest.py', {override!r}, 'run.root={tmp_path / 'root'}']\n"
              "try:\n"
              "    runpy.run_path('recipes/eddqn_forest.py', run_name='__main__')\n"
              "except SystemExit as stop:\n"
              "    print('exit', stop.code, 'torch loaded:', 'torch' in sys.modules)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          cwd=faults.ROOT, env=faults._env())
    assert proc.stdout.split() == ["exit", "2", "torch", "loaded:", "False"], proc.stdout + proc.stderr
    lines = faults.error_lines(proc)
    assert len(lines) == 1 and key in lines[0], proc.stderr
    assert not (tmp_path / "root").exists()
