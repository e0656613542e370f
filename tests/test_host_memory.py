"""Freed host memory kept for the next update (modules/host_memory.py): fewer page faults, the same weights."""

import json
import os
import platform
import subprocess
import sys

import pytest

from modules import host_memory
from tests.conftest import ROOT

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"

# Two learners from the same initial weights, six updates each at batch 16 of the main job's network (image branch):
# the first under glibc's defaults, the second after keep_freed_memory(). Prints each update's minor page faults and
# a digest of each learner's weights. One fresh interpreter, because the setting is the whole process's.
PROBE = """
import hashlib, json, os, resource, sys, torch
sys.path.insert(0, "benchmarks")
from learner import synthetic_batch
from modules import host_memory, make_learner, make_q_network

def six_updates():
    torch.manual_seed(0)
    learner = make_learner("ddqn", make_q_network("ddqn"))
    batch, faults = synthetic_batch(16, 0), []
    for _ in range(6):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        learner.update(batch)
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    weights = b"".join(p.detach().contiguous().numpy().tobytes() for p in learner.loss.parameters())
    return {"kept": host_memory.keep_freed_memory(), "faults": faults,
            "weights": hashlib.sha256(weights).hexdigest()}

os.environ[host_memory.OPT_OUT] = "0"  # make_learner leaves glibc alone
default = six_updates()
os.environ[host_memory.OPT_OUT] = "1"
host_memory._applied = None  # as in a fresh process
print(json.dumps({"default": default, "kept": six_updates()}))
"""


def _probe() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in host_memory.GLIBC_TUNING}
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.skipif(not GLIBC, reason="the thresholds are glibc's")
def test_kept_memory_stops_the_page_faults_of_each_update_and_changes_no_weight():
    probe = _probe()
    kept, handed_back = probe["kept"], probe["default"]
    assert kept["kept"] and not handed_back["kept"]
    # The first updates map their ~60 MB of buffers in either way; from the fourth on, the kept pages are reused,
    # while glibc's defaults trim them and fault them in again (measured: ~0 against ~7 000 per update).
    steady_kept, steady_default = sum(kept["faults"][3:]), sum(handed_back["faults"][3:])
    assert steady_default > 3000, handed_back["faults"]
    assert steady_kept < steady_default / 4, (kept["faults"], handed_back["faults"])
    assert kept["weights"] == handed_back["weights"]  # allocation changes no arithmetic


@pytest.mark.parametrize("setting", [{host_memory.OPT_OUT: "0"}, {"MALLOC_TRIM_THRESHOLD_": "131072"},
                                     {"MALLOC_MMAP_THRESHOLD_": "65536"}])
def test_an_opt_out_or_the_users_own_glibc_tuning_is_left_alone(monkeypatch, setting):
    calls = []
    monkeypatch.setattr(host_memory.ctypes, "CDLL", lambda *a, **k: calls.append(a))  # would load libc
    for name, value in setting.items():
        monkeypatch.setenv(name, value)
    assert host_memory._set_thresholds() is False
    assert calls == []
