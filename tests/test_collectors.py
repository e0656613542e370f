"""Collection with workers: multi-process, torch.distributed (launcher mp, loopback) and Ray (local, when installed)
on a small forest. Frames, per-worker seeds (different workers, different episodes; the same seed, the same data),
weights that reach the workers, and faults that end with one line naming the worker instead of a hang."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from collector_helpers import FailingFactory, FakeBackend, StuckStartBackend, mark_weights, q_policy, small_factory
from tensordict import TensorDict

from pipeline.collection.collector_guard import CollectorError, GuardedCollector, stranded_threads
from pipeline.collection.collectors import collector_options, make_collector
from pipeline.collection.distributed import has_ray, has_submitit
from pipeline.collection.worker_env import WorkerEnvFactory, read_report, worker_seed

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent
WORKERS, FRAMES, BATCHES, MARK_AT = 2, 32, 10, 3  # 10 batches of 32: 320 frames; new weights after batch 3
needs_ray = pytest.mark.skipif(not has_ray(), reason="ray is not installed (pip install -e '.[ray]')")

KINDS = [
    pytest.param("multi_sync", {}, id="multi_sync"),
    pytest.param("multi_async", {}, id="multi_async"),
    pytest.param("distributed", {"sync": True}, id="distributed-sync"),
    pytest.param("distributed", {"sync": False}, id="distributed-async"),
    pytest.param("ray", {"sync": True}, id="ray-sync", marks=needs_ray),
    pytest.param("ray", {"sync": False}, id="ray-async", marks=needs_ray),
]


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for the module's Ray tests (collectors reuse a Ray that is already up, and leave it up)."""
    if not has_ray():
        yield None
        return
    import collector_helpers
    import ray

    paths = os.pathsep.join([str(ROOT), str(TESTS)])
    ray.init(num_cpus=max(2, os.cpu_count() or 1), include_dashboard=False, log_to_driver=False,
             logging_level="warning", runtime_env={"env_vars": {"PYTHONPATH": paths}})
    ray.cloudpickle.register_pickle_by_value(collector_helpers)
    yield ray
    ray.shutdown()


def collect(kind: str, options: dict, *, mark: bool = True, count: int = BATCHES) -> tuple[list, torch.Tensor]:
    net, policy = q_policy(seed=0)
    marked = torch.tensor([1.0, 2.0, 3.0, 4.0])
    collector = make_collector(kind, small_factory(), policy, frames_per_batch=FRAMES, workers=WORKERS, seed=0,
                               options=dict(options, timeout_s=240))  # Ray's start-up beside a busy test worker
    batches = []
    try:
        for batch in collector:
            batches.append(batch.exclude("pixels", "depth", ("next", "pixels"), ("next", "depth")))
            if mark and len(batches) == MARK_AT:
                marked = mark_weights(net)
                # the training loop passes the network's weights; the guard maps them onto the acting policy
                assert collector.update_policy_weights_(TensorDict.from_module(net))
            if len(batches) == count:
                break
    finally:
        collector.shutdown()
    return batches, marked


def worker_slices(batch) -> list:
    """[workers, time] batches as one slice per worker; [time] batches (async: one worker's) as themselves."""
    return list(batch.unbind(0)) if batch.ndim == 2 else [batch]


def test_multi_process_workers_see_new_weights_only_when_they_are_sent():
    # torchrl 0.15's SharedMemWeightSyncScheme() (atomic unset) binds the sender's own tensors, so workers would act
    # with weights changed in place before any send; the guard asks for atomic=True (collector_guard.py), so that
    # a worker's weights change only at `update_policy_weights_`, every `collector.sync_every` batches.
    net, policy = q_policy(seed=0)
    before = set(threading.enumerate())
    collector = make_collector("multi_sync", small_factory(), policy, frames_per_batch=FRAMES, workers=WORKERS, seed=0,
                               options=dict(timeout_s=240))
    try:
        batches = iter(collector)
        next(batches)
        marked = mark_weights(net)  # changed in place, not sent
        unsent = [next(batches) for _ in range(2)]
        assert collector.update_policy_weights_(TensorDict.from_module(net))
        sent = [next(batches) for _ in range(2)]
    finally:
        collector.shutdown()
    for batch in unsent:
        values = batch["action_value"]
        assert not torch.isclose(values, marked.expand_as(values)).all(-1).any(), "a worker saw unsent weights"
    assert torch.allclose(sent[-1]["action_value"], marked.expand_as(sent[-1]["action_value"]))
    assert not queue_threads_left(before), "shutdown left the weight-sync scheme's queues open"


def queue_threads_left(before: set) -> list[str]:
    """multiprocessing queue feeder threads started since `before` and still running. torchrl 0.15's
    `MultiCollector.shutdown` never shuts its weight-sync schemes down, so each scheme's queues (and a feeder thread
    apiece) stay open until the collector is garbage-collected; `collector_guard.shutdown_schemes` closes them."""
    return [t.name for t in threading.enumerate() if t not in before and t.name == "QueueFeederThread"]


def test_a_worker_that_dies_while_the_workers_start_is_named_and_leaves_no_queue_open():
    # torchrl 0.15's collector constructors wait for their workers (MultiSyncCollector: for each worker's
    # "instantiated"); `collector_guard.construct_apart` builds the object apart from its __init__, so the guard sees
    # the worker processes while that wait goes on and names the one that died (without it: "starting the workers
    # failed: RuntimeError: Worker 1 failed to initialize ..."; for DistributedCollector, whose rendezvous waits
    # unbounded, only the deadline).
    _, policy = q_policy()
    factory = FailingFactory(small_factory(), steps=0, kill=True, on_build=True, worker=1, seed=0)
    before = set(threading.enumerate())
    with pytest.raises(CollectorError) as info:
        make_collector("multi_sync", factory, policy, frames_per_batch=FRAMES, workers=WORKERS, seed=0,
                       options=dict(timeout_s=120))
    assert str(info.value) == "collector=multi_sync: worker 1 died: killed by signal SIGKILL"
    assert not queue_threads_left(before), "the torn-down collector left the weight-sync scheme's queues open"


REFERENCE: dict[str, list] = {}  # the first sync run's batches before new weights, shared by the kinds that follow


@pytest.mark.parametrize("kind, options", KINDS)
def test_workers_collect_seeded_episodes_and_receive_new_weights(kind, options, local_ray):
    batches, marked = collect(kind, options)
    sync = kind == "multi_sync" or options.get("sync")
    assert sum(b.numel() for b in batches) == BATCHES * FRAMES
    assert all(b.shape == ((WORKERS, FRAMES // WORKERS) if sync else (FRAMES,)) for b in batches)

    # Seeds: worker i's stream is fixed by worker_seed(0, i), whatever the kind. Different workers start
    # different episodes; the same seed gives the same data (every batch before the new weights of each sync kind
    # is compared slice by slice with the first sync run's, which another kind made, so a second run of one kind
    # is not needed; async batches must each begin as one of those workers' streams).
    first = worker_slices(batches[0])
    if sync:
        assert not torch.equal(first[0]["position"], first[1]["position"])
        assert first[0]["position"][0].tolist() != first[1]["position"][0].tolist()
        REFERENCE.setdefault("first", first)
        REFERENCE.setdefault("before_weights", batches[:MARK_AT])
        for batch, reference in zip(batches[:MARK_AT], REFERENCE["before_weights"], strict=True):
            for mine, ref in zip(worker_slices(batch), worker_slices(reference), strict=True):
                for key in ("position", "action", ("next", "reward"), ("next", "done")):
                    assert torch.equal(mine[key], ref[key]), key
                # kinds may give torch different thread counts per worker: the same values up to summation order
                assert torch.allclose(mine["action_value"], ref["action_value"], atol=1e-5)
    elif "first" in REFERENCE:
        half = FRAMES // WORKERS
        seen = set()
        for batch in batches[:MARK_AT]:
            for w, ref in enumerate(REFERENCE["first"]):
                if torch.equal(batch["position"][:half], ref["position"]) and torch.equal(
                        batch["action"][:half], ref["action"]):
                    seen.add(w)
        assert seen, "an async batch should start as one worker's seeded stream"

    # Weights: after the sync every worker acts with the marked network (sync kinds from the next batch on; an
    # async worker may still hand over a batch it had finished, queued, and the one it was collecting).
    stale_allowed = 0 if sync else 2 * WORKERS
    after = batches[MARK_AT + stale_allowed:]
    assert after, "collect more batches"
    for batch in after:
        values = batch["action_value"].reshape(-1, 4)
        assert torch.allclose(values, marked.expand_as(values)), "a worker acted with old weights"
    for batch in batches[:MARK_AT]:
        assert not torch.allclose(batch["action_value"].reshape(-1, 4)[0], marked)


# --- faults -------------------------------------------------------------------------------------------------------
FAULT_SCRIPT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {tests!r})
    from collector_helpers import FailingFactory, q_policy, small_factory
    from pipeline.collection.collectors import CollectorError, make_collector
    net, policy = q_policy()
    factory = FailingFactory(small_factory(), steps=40, kill={kill!r}, hang={hang!r}, worker=1, seed=0)
    started = time.monotonic()
    try:  # the start-up too: on a loaded machine the hung worker may already hold it past timeout_s
        collector = make_collector({kind!r}, factory, policy, frames_per_batch=32, workers=2, seed=0,
                                   options={options!r})
        for batch in collector:
            collector.update_policy_weights_(net)
    except CollectorError as err:  # as a recipe ends (os._exit where a start-up thread was left running)
        from pipeline.cli.command_line import end_process
        print("error:", err)
        print("seconds:", round(time.monotonic() - started, 1))
        end_process(3)
""")


@pytest.mark.parametrize("kind, options, kill, hang, expected", [
    ("distributed", {"sync": False}, False, False,
     "worker 1 failed: its env raised RuntimeError: simulated env failure after 40 steps"),
    ("distributed", {"sync": True}, True, False, "worker 1 died: killed by signal SIGKILL"),
    ("multi_async", {}, False, False,
     "worker 1 failed: its env raised RuntimeError: simulated env failure after 40 steps"),
    # 20 s: longer than a loaded machine's start-up (8 s was not), so that the hang this catches is the worker's
    ("distributed", {"sync": True, "timeout_s": 20}, False, True, "took longer than collector.timeout_s=20 s"),
], ids=["distributed-raise", "distributed-kill", "multi_async-raise", "distributed-hang"])
def test_failing_worker_ends_the_process_with_one_line_and_no_hang(kind, options, kill, hang, expected):
    script = FAULT_SCRIPT.format(tests=str(TESTS), kill=kill, hang=hang, kind=kind,
                                 options=dict({"timeout_s": 60}, **options))
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    started = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=150, cwd=ROOT,
                          env=env)
    elapsed = time.monotonic() - started
    lines = [line for line in proc.stdout.splitlines() if line.startswith("error:")]
    assert proc.returncode == 3, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert len(lines) == 1 and lines[0].startswith(f"error: collector={kind}: "), lines
    assert expected in lines[0], lines[0]
    assert elapsed < 100, f"took {elapsed:.0f} s to end"


def test_collector_failure_ends_training_with_one_line_and_keeps_the_last_checkpoint(tmp_path, monkeypatch, capsys):
    import pipeline.training.agent
    from pipeline.cli.command_line import compose_recipe, exit_status
    from pipeline.cli.recipe import start_training
    from pipeline.training.agent import load_agent

    real = pipeline.training.agent.env_factory
    monkeypatch.setattr(pipeline.training.agent, "env_factory",
                        lambda cfg, extra=(): FailingFactory(real(cfg, extra), steps=120, worker=1, seed=0))
    run_dir = tmp_path / "run"
    # the command line's composition: collector.timeout_s is multi_async's option, set though its YAML omits it
    cfg = compose_recipe(ROOT / "recipes" / "config", "eddqn_forest", [
        "collector=multi_async", "collector.frames_per_batch=16", "collector.timeout_s=60",
        "env.mission_distance=30", "env.view_distance=10", "env.max_steps=8", "train.updates_per_batch=1",
        "train.warmup_frames=32", "train.checkpoint_every=1", "train.max_frames=100000", "logger=none",
        "run.progress=false", f"run.dir={run_dir}"])
    with pytest.raises(CollectorError) as err:
        start_training(cfg)
    assert exit_status(err.value) == 3  # what recipes/eddqn_forest.py exits with
    [line] = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert line.startswith("error: collector=multi_async: worker 1 failed: its env raised RuntimeError: "
                           "simulated env failure after 120 steps"), line
    # the last good checkpoint is whole and loads; nothing half-written lies next to it; no summary was written
    assert sorted(p.name for p in run_dir.iterdir() if p.name.startswith("checkpoint")) == ["checkpoint"]
    assert not (run_dir / "summary.json").exists()
    _, agent = load_agent(run_dir)
    assert len(agent.replay) > 0


def test_process_that_crashes_elsewhere_still_exits():
    """An exception in the learner's loop never reaches collector.shutdown(); the process must still end (TorchRL's
    torch.distributed ranks are not daemonic: multiprocessing would wait for them at exit)."""
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from collector_helpers import q_policy, small_factory
        from pipeline.collection.collectors import make_collector
        net, policy = q_policy()
        collector = make_collector("distributed", small_factory(), policy, frames_per_batch=32, workers=2, seed=0)
        for i, batch in enumerate(collector):
            if i == 2:
                raise RuntimeError("the learner crashed")
    """)
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env=env)
    assert proc.returncode == 1 and "RuntimeError: the learner crashed" in proc.stderr, proc.stderr[-2000:]


@pytest.mark.skipif(not has_submitit(), reason="submitit is not installed (.[slurm])")
def test_submitit_launcher_collects_and_names_a_failing_job(tmp_path, monkeypatch):
    """launcher=submitit through submitit's local executor (what AutoExecutor picks where there is no Slurm)."""
    monkeypatch.chdir(tmp_path)  # submitit's job folder, ./log_test, lands here
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), str(TESTS)]))  # the jobs import the test helpers
    net, policy = q_policy()
    factory = FailingFactory(small_factory(), steps=40, worker=1, seed=0)
    collector = make_collector("distributed", factory, policy, frames_per_batch=32, workers=2, seed=0,
                               options={"launcher": "submitit", "timeout_s": 60, "slurm": {"timeout_min": 5}})
    batches = 0
    with pytest.raises(CollectorError) as info:
        for _ in collector:
            batches += 1
            collector.update_policy_weights_(net)
    assert batches >= 1
    # worker 0's job may end too once its peer left the process group: named after the cause, never before it
    assert re.fullmatch(r"collector=distributed: worker 1 \(Slurm job \d+\) failed: its env raised RuntimeError: "
                        r"simulated env failure after 40 steps"
                        r"(; worker 0 \(Slurm job \d+\) died: the job ended without a result \(Slurm state \w+\))?",
                        str(info.value)), str(info.value)


@needs_ray
def test_ray_worker_whose_env_raises_is_named_with_its_cause(local_ray):
    net, policy = q_policy()
    factory = FailingFactory(small_factory(), steps=40, worker=1, seed=0)
    collector = make_collector("ray", factory, policy, frames_per_batch=32, workers=2, seed=0,
                               options={"timeout_s": 60})
    with pytest.raises(CollectorError) as info:
        for _ in collector:
            pass
    assert str(info.value) == "collector=ray: worker 1 failed: RuntimeError: simulated env failure after 40 steps"


RAY_OWN_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from collector_helpers import q_policy, small_factory
    from pipeline.collection.collectors import make_collector
    net, policy = q_policy()
    collector = make_collector("ray", small_factory(), policy, frames_per_batch=32, workers=2, seed=0,
                               options={{"timeout_s": 120}})
    try:
        for i, batch in enumerate(collector):
            collector.update_policy_weights_(net)
            if i == 1:
                break
    finally:
        collector.shutdown()
    print("batches:", i + 1)
""")


@needs_ray
def test_ray_collector_starts_its_own_local_ray_and_collects():
    """collector=ray with no Ray running, as a recipe starts it: RayBackend.prepare starts Ray from the main thread.
    (torchrl 0.15's RayCollector would call ray.init in the guard's helper thread, and a local Ray's daemons die with
    the thread that started them: the first batch then fails with "worker 1 died: ActorUnavailableError".)"""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    proc = subprocess.run([sys.executable, "-c", RAY_OWN_SCRIPT.format(tests=str(TESTS))], capture_output=True,
                          text=True, timeout=240, cwd=ROOT, env=env)
    assert proc.returncode == 0 and "batches: 2" in proc.stdout, proc.stderr[-2000:]


# --- the guard itself, on a backend without processes (collector_helpers.FakeBackend) --------------------------
def test_guard_sends_weights_every_sync_every_batches_as_policy_weights():
    net, policy = q_policy()
    backend = FakeBackend()
    guard = GuardedCollector(backend, policy, sync_every=3, timeout_s=10)
    assert guard.update_policy_weights_(net)  # before the first batch: always (initial / resumed weights)
    sent = []
    for i, _ in enumerate(guard):
        sent.append(guard.update_policy_weights_(TensorDict.from_module(net)))
        if i == 8:
            break
    assert sent == [False, False, True, False, False, True, False, False, True]
    policy_keys = set(TensorDict.from_module(policy).keys(True, True))
    assert all(set(w.keys(True, True)) == policy_keys for w in backend.sent)
    guard.shutdown()


def test_guard_times_out_on_a_stuck_batch_and_names_a_dead_worker():
    _, policy = q_policy()
    guard = GuardedCollector(FakeBackend(hang_after=2), policy, timeout_s=1.0)
    started = time.monotonic()
    with pytest.raises(CollectorError, match=r"collector=fake: waiting for a batch took longer than "
                                             r"collector.timeout_s=1 s"):
        for _ in guard:
            pass
    assert time.monotonic() - started < 10
    with pytest.raises(CollectorError):  # a failed collector stays failed
        guard.update_policy_weights_()
    guard.shutdown()

    guard = GuardedCollector(FakeBackend(die_after=1), policy, timeout_s=5.0)
    with pytest.raises(CollectorError, match="collector=fake: worker 0 died: killed by signal SIGKILL"):
        for _ in guard:
            time.sleep(0.5)


def test_a_start_up_given_up_on_is_stranded_until_it_returns():
    _, policy = q_policy()
    backend = StuckStartBackend()
    earlier = set(stranded_threads())  # the registry is process-wide: only this test's thread counts here
    with pytest.raises(CollectorError, match=r"collector=fake: starting the workers took longer than "
                                             r"collector.timeout_s=0.5 s"):
        GuardedCollector(backend, policy, timeout_s=0.5)
    [thread] = set(stranded_threads()) - earlier
    assert thread.name == "canopy-fake-collector"
    backend.release.set()
    thread.join(5)
    assert thread not in stranded_threads()


STRANDED_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from collector_helpers import StuckStartBackend, q_policy
    from pipeline.cli.command_line import end_process, exit_status
    from pipeline.collection.collector_guard import CollectorError, GuardedCollector
    print("before", end="")  # unflushed on purpose: os._exit must not lose it
    try:
        GuardedCollector(StuckStartBackend(), q_policy()[1], timeout_s=0.5)
    except CollectorError as err:
        end_process(exit_status(err))
""")


def test_a_recipe_with_a_stranded_start_up_ends_with_its_status_and_its_line():
    """The path a recipe takes when a torch.distributed start-up outlasts collector.timeout_s: exit 3 after the one
    line, through os._exit while the start-up thread still runs (sys.exit there ended in SIGABRT on a loaded
    machine), with everything printed before it still written."""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    proc = subprocess.run([sys.executable, "-c", STRANDED_SCRIPT.format(tests=str(TESTS))], capture_output=True,
                          text=True, timeout=60, cwd=ROOT, env=env)
    assert proc.returncode == 3, proc.stderr[-2000:]
    assert proc.stdout == "before"
    [line] = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert line.startswith("error: collector=fake: starting the workers took longer than collector.timeout_s=0.5 s")


DISTRIBUTED_START_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    from collector_helpers import q_policy, small_factory
    from pipeline.cli.command_line import end_process, exit_status
    from pipeline.collection.collectors import CollectorError, make_collector
    try:  # 1 s: the ranks are still importing torch, rank 0 waits in torch.distributed's rendezvous
        make_collector("distributed", small_factory(), q_policy()[1], frames_per_batch=32, workers=2, seed=0,
                       options={{"timeout_s": 1}})
    except CollectorError as err:
        end_process(exit_status(err))  # exit_status prints the one line
""")


def test_a_distributed_start_up_that_outlasts_the_timeout_ends_with_its_status():
    """A real torch.distributed rendezvous given up on at collector.timeout_s: the one line, then exit status 3,
    with the helper thread still inside torch's rendezvous. (end_process ends such a process with os._exit: a
    sys.exit was once seen to end in SIGABRT there, under load; this test does not reproduce that, see
    docs/torchrl_workarounds.md.)"""
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), str(TESTS)]))
    proc = subprocess.run([sys.executable, "-c", DISTRIBUTED_START_SCRIPT.format(tests=str(TESTS))],
                          capture_output=True, text=True, timeout=120, cwd=ROOT, env=env)
    assert proc.returncode == 3, proc.stderr[-2000:]
    [line] = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert line.startswith("error: collector=distributed: starting the workers took longer than "
                           "collector.timeout_s=1 s (a worker may be stuck)"), line


# --- seeds, options, reports ------------------------------------------------------------------------------------
def test_worker_seeds_are_distinct_stable_and_independent_of_the_worker_count():
    seeds = [worker_seed(7, i) for i in range(8)]
    assert len(set(seeds)) == 8
    assert seeds == [worker_seed(7, i) for i in range(8)]
    assert worker_seed(7, 0) != worker_seed(8, 0)


def test_worker_env_factory_writes_the_env_error_where_the_main_process_reads_it(tmp_path):
    factory = WorkerEnvFactory(small_factory(), worker=3, seed=worker_seed(0, 3), report_dir=str(tmp_path),
                               torch_threads=None, home=("elsewhere", -1))  # as if built in a worker
    env = factory()
    env.rollout(2)

    def boom(tensordict):
        raise RuntimeError("the sim lost its client\nsecond line")

    env.base_env._step = boom
    with pytest.raises(RuntimeError):
        env.rollout(2)
    env.close()
    assert read_report(tmp_path, 3) == "RuntimeError: the sim lost its client"
    assert read_report(tmp_path, 0) is None


@pytest.mark.parametrize("kind, options, message", [
    ("distributed", {"launcher": "slurm"}, "collector.launcher must be one of mp, submitit; got 'slurm'"),
    ("distributed", {"workerz": 3}, "unknown collector option(s) workerz for collector=distributed; allowed:"),
    ("multi_sync", {"sync_every": 0}, "collector.sync_every must be an int >= 1; got 0"),
    ("ray", {"timeout_s": -1}, "collector.timeout_s must be a positive number; got -1"),
])
def test_bad_collector_options_fail_with_one_line(kind, options, message, monkeypatch):
    monkeypatch.setattr("pipeline.collection.collectors.has_ray", lambda: True)
    with pytest.raises(ValueError) as info:
        collector_options(kind, options)
    assert str(info.value).startswith(message), str(info.value)


def test_ray_missing_is_one_clear_line(monkeypatch):
    monkeypatch.setattr("pipeline.collection.collectors.has_ray", lambda: False)
    with pytest.raises(ValueError, match=r'^collector=ray needs Ray, an optional extra: pip install -e "\.\[ray\]"$'):
        collector_options("ray", {})


def test_sync_batches_need_frames_divisible_by_workers():
    _, policy = q_policy()
    with pytest.raises(ValueError, match=r"collector.frames_per_batch \(33\) must be a multiple of collector.workers"):
        make_collector("distributed", small_factory(), policy, frames_per_batch=33, workers=2,
                       options={"sync": True})


def test_the_async_distributed_loop_waits_politely_on_a_rank_that_is_not_done(monkeypatch):
    # torchrl 0.15's DistributedCollector._next_async asks each rank's "_status" back to back until one is done;
    # PoliteStore sleeps half a millisecond after each "not yet", so the learner keeps its core.
    from pipeline.collection import distributed

    class Store:
        values = {"NODE_1_status": b"busy", "NODE_2_status": b"done", "weights": b"w"}

        def get(self, key):
            return self.values[key]

        def set(self, key, value):
            self.values[key] = value

    pauses = []
    monkeypatch.setattr(distributed.time, "sleep", pauses.append)
    store = distributed.PoliteStore(Store())
    assert store.get("NODE_1_status") == b"busy" and pauses == [0.0005]  # "not yet": a pause
    assert store.get("NODE_2_status") == b"done" and store.get("weights") == b"w" and pauses == [0.0005]
    store.set("NODE_1_status", b"done")  # everything else reaches the store itself
    assert store.get("NODE_1_status") == b"done" and pauses == [0.0005]


def test_killing_an_async_distributed_collector_ends_its_wait_for_ranks_that_never_report():
    # torchrl 0.15's async DistributedCollector._next_async asks each rank's "_status" until one says "done"; a rank
    # that was killed never will, so the collector's loop thread would poll forever after the guard gave up on it.
    # DistributedBackend.kill marks every rank done (`_release_waiters`), which lets torchrl's own loop return.
    from torchrl.collectors.distributed import DistributedCollector

    from pipeline.collection.distributed import DistributedBackend, PoliteStore

    class Store:  # a TCPStore as the killed ranks left it: every status "busy"
        def __init__(self):
            self.values, self.closed = {}, False

        def get(self, key):
            if self.closed:
                raise RuntimeError("store closed")
            return self.values.get(key, b"busy")

        def set(self, key, value):
            self.values[key] = value

    class KilledRank:
        exitcode = -9

        def join(self, timeout=None):
            pass

    store = Store()
    collector = SimpleNamespace(num_workers=2, _store=PoliteStore(store), jobs=[KilledRank(), KilledRank()],
                                _tensordict_out=[TensorDict({"x": torch.zeros(4)}, [4]) for _ in range(2)],
                                update_after_each_batch=False, _batches_since_weight_update=[0, 0])
    loop = threading.Thread(target=DistributedCollector._next_async, args=(collector, 0, [[], []]), daemon=True)
    loop.start()
    try:
        loop.join(0.5)
        assert loop.is_alive(), "the loop should be waiting for a rank"
        _, policy = q_policy()
        backend = DistributedBackend(small_factory(), policy, frames_per_batch=8, workers=2, seed=0, sync=False,
                                     launcher="mp", backend="gloo", tcp_port=None, slurm={})
        backend.collector = collector
        backend.kill()
        loop.join(5.0)
        assert not loop.is_alive(), "the async loop still polls ranks that were killed"
    finally:
        store.closed = True  # ends the loop either way
        loop.join(5.0)
