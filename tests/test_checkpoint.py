"""The checkpoint protocol (pipeline/training/checkpoint.py) on small components: sealed, verified, read-only, published
only once sound; the run-directory lock; the exact-resume record of the env (pipeline/training/env_replay.py)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import torch
from torchrl.checkpoint import Checkpoint

from pipeline.training.checkpoint import CHECKSUMS, CheckpointError, TrainCheckpoint, TrainingDiverged


def components(seed: int = 0) -> dict:
    torch.manual_seed(seed)
    net = torch.nn.Linear(4, 3)
    optimizer = torch.optim.Adam(net.parameters())
    net(torch.randn(2, 4)).sum().backward()
    optimizer.step()
    return {"loss": net, "optimizer": optimizer, "trainer_state": {"frames": 16 * (seed + 1), "loss": 0.25}}


def files(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_a_checkpoint_is_sealed_and_restores_what_was_saved(tmp_path):
    saved = components(0)
    TrainCheckpoint(tmp_path / "checkpoint", "ddqn", **saved).save()
    table = json.loads((tmp_path / "checkpoint" / CHECKSUMS).read_text())["files"]
    assert set(table) == set(files(tmp_path / "checkpoint")) - {CHECKSUMS}
    assert all(len(r["sha256"]) == 64 and r["size"] > 0 for r in table.values())
    restored = components(1)
    before = files(tmp_path)
    TrainCheckpoint(tmp_path / "checkpoint", "ddqn", **restored).load()
    assert files(tmp_path) == before  # reading writes nothing
    assert torch.equal(restored["loss"].weight, saved["loss"].weight)
    assert restored["optimizer"].state_dict()["state"][0]["step"] == 1
    assert restored["trainer_state"] == {"frames": 16, "loss": 0.25}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left behind


def test_a_foreign_algo_and_a_missing_checkpoint_are_refused(tmp_path):
    TrainCheckpoint(tmp_path / "checkpoint", "ddqn", **components()).save()
    with pytest.raises(CheckpointError, match="was written by algo=ddqn; this run is algo=dqn"):
        TrainCheckpoint(tmp_path / "checkpoint", "dqn", **components()).load()
    with pytest.raises(CheckpointError, match="no checkpoint in"):
        TrainCheckpoint(tmp_path / "elsewhere", "ddqn", **components()).load()


def test_a_new_checkpoint_replaces_the_old_one_only_once_it_has_been_read_back(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint"
    TrainCheckpoint(path, "ddqn", **components(0)).save()
    good = files(path)
    broken = TrainCheckpoint(path, "ddqn", **components(1))

    def unreadable(*args, **kwargs):
        raise CheckpointError("simulated: the new checkpoint did not read back")

    monkeypatch.setattr(broken, "_decode", unreadable)
    with pytest.raises(CheckpointError, match="simulated"):
        broken.save()
    assert files(path) == good


def test_non_finite_weights_are_never_saved_over_a_good_checkpoint(tmp_path):
    path = tmp_path / "checkpoint"
    TrainCheckpoint(path, "ddqn", **components(0)).save()
    good = files(path)
    diverged = components(1)
    with torch.no_grad():
        diverged["loss"].weight[0, 0] = float("nan")
    with pytest.raises(TrainingDiverged, match=r"loss weight is no longer finite; the last good checkpoint"):
        TrainCheckpoint(path, "ddqn", **diverged).save()
    assert files(path) == good


def test_a_kill_between_the_two_renames_of_a_publish_loses_nothing(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint"
    TrainCheckpoint(path, "ddqn", **components(0)).save()
    real_replace = os.replace

    def killed(src, dst):  # the old checkpoint is moved aside, then the process "dies" before the new one lands
        if Path(dst) == path:
            raise KeyboardInterrupt
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        TrainCheckpoint(path, "ddqn", **components(1)).save()
    monkeypatch.setattr(os, "replace", real_replace)
    assert not path.exists()
    reader = TrainCheckpoint(path, "ddqn", **components(2))
    assert reader.locate().name == ".checkpoint.next"  # the newest complete one, found without writing
    reader.load()
    assert reader.components["trainer_state"]["frames"] == 32
    reader.repair()  # what a resume (the directory's owner) does first
    assert path.is_dir() and sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint"]
    TrainCheckpoint(path, "ddqn", **components(2)).load()


def test_a_checkpoint_of_an_earlier_canopy_flies_missions_but_does_not_resume(tmp_path):
    old = components(0)
    path = tmp_path / "checkpoint"
    Checkpoint(format="directory", **old).save(path, metadata={"format": "canopy-train-1", "algo": "ddqn"})
    before = files(path)
    with pytest.raises(CheckpointError, match="written by an earlier canopy"):
        TrainCheckpoint(path, "ddqn", **components(1)).load()
    fresh = components(1)
    TrainCheckpoint(path, "ddqn", **fresh).load(["loss", "optimizer"], allow_legacy=True)
    assert torch.equal(fresh["loss"].weight, old["loss"].weight)
    assert files(path) == before  # read from a copy: TensorDict's loader cannot grow a file here


def test_a_run_directory_has_one_writer(tmp_path):
    from pipeline.training.run_dir import RunDirectory

    run = RunDirectory.create("unused", "ddqn", 0, str(tmp_path / "run"))
    run.write_config("seed: 0\n")
    with pytest.raises(ValueError, match=rf"in use by this process \(pid {os.getpid()}\)"):
        RunDirectory.existing(tmp_path / "run", lock=True)
    run.release()
    with pytest.raises(ValueError, match="already holds a run; continue it with resume="):
        RunDirectory.create("unused", "ddqn", 0, str(tmp_path / "run"))
    again = RunDirectory.existing(tmp_path / "run", lock=True)  # released: a resume may take it
    again.release()


def test_a_short_payload_of_an_earlier_canopy_is_refused_without_growing_the_file(tmp_path):
    old = components(0)
    path = tmp_path / "checkpoint"
    Checkpoint(format="directory", **old).save(path, metadata={"format": "canopy-train-1", "algo": "ddqn"})
    payload = max((p for p in path.rglob("*") if p.is_file() and p.suffix != ".json"), key=lambda p: p.stat().st_size)
    payload.write_bytes(payload.read_bytes()[: payload.stat().st_size // 2])  # a copy cut short
    before = files(path)
    try:
        TrainCheckpoint(path, "ddqn", **components(1)).load(["loss", "optimizer"], allow_legacy=True)
    except CheckpointError:
        pass  # refused is right; what matters is the file on disk
    assert files(path) == before  # read from a copy: TensorDict's memory-mapped loader grows a short file


def test_a_checkpoint_holds_the_replay_stored_so_far_not_its_capacity(tmp_path):
    # torchrl 0.15's ReplayBuffer.state_dict saves its LazyTensorStorage whole: every slot of learner.buffer_size,
    # filled or not (20 000 frames with their images, from the first checkpoint on). ReplayState saves the filled
    # part and the write cursor, and puts them back into an empty buffer of the same capacity.
    from tensordict import TensorDict

    from pipeline.training.checkpoint import ReplayState
    from pipeline.training.replay import make_replay_buffer

    def transitions(start: int, count: int) -> TensorDict:
        obs = torch.arange(start, start + count, dtype=torch.float32)[:, None].expand(count, 256)
        return TensorDict({"obs": obs, "next": {"obs": obs + 1, "reward": torch.ones(count, 1)}}, [count])

    saved = make_replay_buffer(2000, 32)
    saved.extend(transitions(0, 20))
    TrainCheckpoint(tmp_path / "checkpoint", "ddqn", replay=ReplayState(saved)).save()
    on_disk = sum(p.stat().st_size for p in (tmp_path / "checkpoint").rglob("*") if p.is_file())
    stored = 20 * (2 * 256 + 1) * 4  # bytes of the 20 transitions
    assert on_disk < 2 * stored + 20_000, f"{on_disk} bytes on disk for {stored} bytes of transitions"

    restored = make_replay_buffer(2000, 32)
    TrainCheckpoint(tmp_path / "checkpoint", "ddqn", replay=ReplayState(restored)).load()
    assert len(restored) == 20
    assert torch.equal(restored.storage[:20]["obs"], saved.storage[:20]["obs"])
    restored.extend(transitions(20, 5))  # the run goes on writing after what it had stored
    assert len(restored) == 25 and restored.storage[24]["obs"][0] == 24


def test_a_resumed_run_keeps_the_target_network_update_schedule(tmp_path):
    # The learner's HardUpdate counts updates since its last target copy; it is no part of any network's state
    # dict, so canopy keeps it in the loop's state (LoopState.target_counter) and puts it back on resume. Without
    # it a resumed run would copy the target network `counter` updates later than the uninterrupted run.
    from hydra import compose, initialize_config_dir

    from pipeline.cli.recipe import start_training
    from pipeline.training.build import build
    from pipeline.training.run_config import main_config

    root = Path(__file__).resolve().parents[1]
    run_dir = tmp_path / "run"
    with initialize_config_dir(str(root / "recipes" / "config"), version_base="1.3"):
        cfg = compose("eddqn_forest", overrides=[
            "env.render=false", "algo.image_branch=false", "env.mission_distance=30", "env.view_distance=10",
            "env.max_steps=10", "collector.frames_per_batch=12", "train.updates_per_batch=1",
            "train.warmup_frames=24", "train.max_frames=60", "learner.target_update_interval=7", "logger=none",
            "evaluation.episodes=0", "evaluation.max_decision_maps=1", "evaluation.video=false",
            "run.progress=false", f"run.dir={run_dir}"])
        first = start_training(cfg)
        counter = int(first.agent.learner.target_updater.counter)
        first.close()
        resumed = build(main_config(compose("eddqn_forest", overrides=[f"resume={run_dir}"])))
    try:
        assert 0 < counter < 7, "the run should end between two target copies"
        assert int(resumed.agent.learner.target_updater.counter) == counter
    finally:
        resumed.collector.shutdown()
        resumed.close()
