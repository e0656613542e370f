"""The fault script's checks (tests/faults.py) under pytest: damaged checkpoints, a second writer, kill -9 and
resume, bad values; each through the recipes in a subprocess, as a user would meet them."""

from __future__ import annotations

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
