"""bf16 autocast in the learner (issue 12): Q-values and TD targets close to fp32, fp32 parameters and Adam state."""

import copy
import pickle

import pytest
import torch
from tensordict import TensorDict

from modules import LearnerConfig, NetworkConfig, make_learner, make_q_network
from modules import precision as precision_module
from modules.precision import autocast, cpu_bf16_flags, float_outputs, resolve_precision

PLAIN = NetworkConfig(visit_plane=False, uav_readout=False, camera_map=False,
                      plan_prior=False)  # the conv branch on m̂ and the frame, nothing added

pytestmark = pytest.mark.filterwarnings("ignore:No target network updater:UserWarning")

GAMMA = 0.95
# bf16 keeps 8 significand bits: unit roundoff u = 2^-8 ≈ 3.9e-3. Autocast rounds each layer's input and
# weights to bf16 (a product is off by at most 2u) and accumulates in fp32, so a layer's output is off by at most
# 2u·Σ|w·x|, which cancellation can make larger than its value; only the scale of the values is a fair yardstick.
# Six roundings lie on the path to a Q-value (three convs, two dense layers, the head; the map branch is shorter):
# worst case ≈ 6·2u ≈ 5e-2 of the scale, as a random walk ≈ √6·u ≈ 1e-2. Measured: ≈ 4e-3. Tolerance: 2e-2 of
# max |Q|.
Q_TOLERANCE = 2e-2
# y = r − γ·(1 − terminated)·Q̂(s', argmax Q(s')). Each Q-value is off by at most ε; with θ̂ = θ (a fresh
# learner) an argmax that flips between two moves picks a value at most 2ε from the fp32 choice: |Δy| ≤ 3γε.
Y_TOLERANCE = 3 * GAMMA * Q_TOLERANCE


def _batch(batch_size: int = 8, seed: int = 0) -> TensorDict:
    """Transitions with the env's keys and shapes, from a seeded generator."""
    g = torch.Generator().manual_seed(seed)

    def obs() -> dict[str, torch.Tensor]:
        mask = torch.rand(batch_size, 4, generator=g) < 0.75
        mask[:, 0] = True
        return {
            "image": torch.rand(batch_size, 1, 84, 84, generator=g) * 2 - 1,
            "decision_map": torch.rand(batch_size, 10, 10, generator=g) * 2 - 1,
            "action_mask": mask,
        }

    done = torch.rand(batch_size, 1, generator=g) < 0.25
    return TensorDict(
        **obs(),
        action=torch.randint(4, (batch_size,), generator=g),
        next=TensorDict(
            **obs(),
            reward=torch.rand(batch_size, 1, generator=g) * 2 - 1,
            done=done,
            terminated=done.clone(),
            batch_size=[batch_size],
        ),
        batch_size=[batch_size],
    )


def _learners(algo: str = "eddqn") -> tuple:
    torch.manual_seed(0)
    net = make_q_network(algo, network=PLAIN)
    fp32, bf16 = (
        make_learner(algo, copy.deepcopy(net), config=LearnerConfig(gamma=GAMMA, precision=p)) for p in ("fp32", "bf16")
    )
    return fp32, bf16


def test_bf16_q_values_and_td_targets_agree_with_fp32():
    batch = _batch()
    results = []
    for learner in _learners():
        net = learner.loss.value_network
        net.eval()  # dropout off, so that both precisions see the same network
        with torch.no_grad(), learner.autocast():
            q = net(batch.clone())["action_value"]
            y = learner.loss.value_estimator.value_estimate(batch.clone())
        assert q.dtype == y.dtype == torch.float32  # the network's outputs are cast back
        results.append((q, y))
    (q32, y32), (q16, y16) = results
    assert not torch.equal(q16, q32)  # the bf16 pass did run in bf16
    scale = q32.abs().max().item()
    assert (q16 - q32).abs().max().item() <= Q_TOLERANCE * scale
    assert (y16 - y32).abs().max().item() <= Y_TOLERANCE * scale


def test_bf16_update_keeps_fp32_parameters_and_adam_state():
    _, learner = _learners()
    assert learner.precision == "bf16" and learner.device_type == "cpu"
    params = list(learner.loss.value_network_params.values(True, True))
    before = [p.detach().clone() for p in params]
    batch = _batch()
    with learner.autocast():
        out = learner.loss(batch.clone())
    assert out["loss"].dtype == torch.float32
    loss = learner.update(batch.clone())
    assert loss.dtype == torch.float32 and torch.isfinite(loss)
    assert all(p.dtype == torch.float32 and torch.isfinite(p).all() for p in params)
    assert any(not torch.equal(p, b) for p, b in zip(params, before, strict=True))
    states = list(learner.optimizer.state.values())
    assert states and all(s["exp_avg"].dtype == s["exp_avg_sq"].dtype == torch.float32 for s in states)
    convs = [p for p in params if p.ndim == 4 and p.shape[1] > 1]
    assert convs and all(p.is_contiguous(memory_format=torch.channels_last) for p in convs)


def test_fp32_learner_keeps_fp32_and_stores_the_image_convs_channels_last_on_cpu():
    fp32, _ = _learners()
    assert fp32.precision == "fp32"
    params = list(fp32.loss.value_network_params.values(True, True))
    assert all(p.dtype == torch.float32 for p in params)
    convs = [p for p in params if p.ndim == 4 and p.shape[1] > 1]
    assert convs and all(p.is_contiguous(memory_format=torch.channels_last) for p in convs)
    assert not any(m._forward_hooks for m in fp32.loss.value_network.modules())  # no cast hook
    # The layout changes the kernels, not the function: Q-values within fp32 rounding of contiguous weights.
    torch.manual_seed(0)
    contiguous = make_learner("eddqn", make_q_network("eddqn", network=PLAIN), config=LearnerConfig(precision="fp32"),
                              channels_last=False)
    assert all(p.is_contiguous() for p in contiguous.loss.value_network_params.values(True, True))
    batch = _batch()
    with torch.no_grad():
        nets = [fp32.loss.value_network.eval(), contiguous.loss.value_network.eval()]
        q_cl, q = (net(batch.clone())["action_value"] for net in nets)
    assert torch.allclose(q_cl, q, rtol=1e-4, atol=1e-5 * q.abs().max().item())


def test_map_only_fp32_learner_is_left_as_it_was():
    from modules import NetworkConfig

    net = make_q_network("ddqn", network=NetworkConfig(image_branch=False, uav_readout=False))
    learner = make_learner("ddqn", net, config=LearnerConfig(precision="fp32"))
    assert all(p.is_contiguous() for p in learner.loss.value_network_params.values(True, True))


def test_drqn_bf16_update_is_finite():
    torch.manual_seed(0)
    learner = make_learner("drqn100", make_q_network("drqn100", network=PLAIN), config=LearnerConfig(precision="bf16"))
    b, t = 2, 3
    batch = _batch(b * t).reshape(b, t)
    for td in (batch, batch["next"]):
        td["is_init"] = torch.zeros(b, t, 1, dtype=torch.bool)
        td["recurrent_state_h"] = torch.zeros(b, t, 1, 100)
        td["recurrent_state_c"] = torch.zeros(b, t, 1, 100)
    batch["is_init"][:, 0] = True
    assert torch.isfinite(learner.update(batch))
    assert all(p.dtype == torch.float32 for p in learner.loss.value_network_params.values(True, True))


def test_the_cast_hook_survives_pickling():
    net = float_outputs(float_outputs(make_q_network("ddqn", network=PLAIN)))  # idempotent: one hook
    assert len(net._forward_hooks) == 1
    copy_ = pickle.loads(pickle.dumps(net))
    with torch.no_grad(), autocast("bf16", "cpu"):
        assert copy_(_batch(1).exclude("next"))["action_value"].dtype == torch.float32


def test_resolve_precision(monkeypatch, tmp_path):
    assert resolve_precision("fp32", "cpu") == "fp32"
    assert resolve_precision("bf16", "cpu") == "bf16"  # explicit bf16 is kept, even where it is emulated
    monkeypatch.setattr(precision_module, "cpu_bf16_flags", lambda: {"amx_bf16"})
    assert resolve_precision("auto", torch.device("cpu")) == "bf16"
    assert make_learner("eddqn").precision == "bf16"
    monkeypatch.setattr(precision_module, "cpu_bf16_flags", lambda: set())
    assert resolve_precision("auto", "cpu") == "fp32"
    assert make_learner("eddqn").precision == "fp32"
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda including_emulation=True: True)
    assert resolve_precision("auto", "cuda:0") == "bf16"
    assert resolve_precision("auto", "mps") == "fp32"
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nflags\t\t: fpu sse avx512f avx512_bf16 amx_tile\n")
    assert cpu_bf16_flags(cpuinfo) == {"avx512_bf16"}


def test_unknown_precisions_are_rejected():
    with pytest.raises(ValueError, match=r"^precision must be one of auto, fp32, bf16; got 'fp16'$"):
        resolve_precision("fp16", "cpu")
    with pytest.raises(ValueError, match=r"^learner.precision must be one of auto, fp32, bf16; got 'fp16'$"):
        LearnerConfig(precision="fp16")
    with pytest.raises(ValueError, match="resolved to fp32 or bf16"):
        autocast("auto", "cpu")


def test_a_bf16_learner_replays_frames_stored_in_bf16_with_identical_updates(tmp_path):
    """The replay keeps frames in bf16 under bf16 precision (half the memory and checkpoint) and the learner's
    updates are bit-identical to those from an fp32 replay, because autocast rounds the frame to bf16 anyway."""
    from pipeline.training.checkpoint import ReplayState
    from pipeline.training.replay import bf16_stored_keys, make_replay_buffer

    torch.manual_seed(0)
    net = make_q_network("ddqn", network=PLAIN)
    bf16, twin = (make_learner("ddqn", copy.deepcopy(net), config=LearnerConfig(precision="bf16")) for _ in range(2))
    keys = bf16_stored_keys(bf16.loss.value_network.in_keys, bf16.precision)
    assert keys == ("image", ("next", "image"))
    assert bf16_stored_keys(bf16.loss.value_network.in_keys, "fp32") == ()
    packed, plain = make_replay_buffer(16, 8, bf16_keys=keys), make_replay_buffer(16, 8)
    data = _batch(8)
    packed.extend(data.clone())
    plain.extend(data.clone())
    assert packed.storage[:8]["image"].dtype == packed.storage[:8]["next", "image"].dtype == torch.bfloat16
    assert packed.storage[:8]["decision_map"].dtype == torch.float32
    index = torch.arange(8)
    sampled = packed[index]
    assert sampled["image"].dtype == torch.float32  # sampled back as fp32 (bf16 → fp32 is exact)
    assert torch.equal(sampled["image"], data["image"].to(torch.bfloat16).float())
    for step in range(3):
        losses = []
        for learner, replay in ((bf16, packed), (twin, plain)):
            torch.manual_seed(step)  # the same dropout mask for both
            losses.append(learner.update(replay[index]))
        assert torch.equal(*losses)
    for a, b in zip(bf16.loss.value_network_params.values(True, True),
                    twin.loss.value_network_params.values(True, True), strict=True):
        assert torch.equal(a, b)
    # A checkpoint of the bf16 replay restores it unchanged.
    state = ReplayState(packed).state_dict()
    restored = make_replay_buffer(16, 8, bf16_keys=keys)
    ReplayState(restored).load_state_dict(state)
    assert restored.storage[:8]["image"].dtype == torch.bfloat16
    assert torch.equal(restored.storage[:8]["image"], packed.storage[:8]["image"])
