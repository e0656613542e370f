"""`learner.weight_average`: the run ends with the average of θ over its updates, and training never reads it."""

import torch

from modules import LearnerConfig, NetworkConfig, make_learner, make_q_network
from pipeline.training.weight_average import finish_with_average, make_weight_average
from tests.test_pipeline import GRID_ONLY as GRID_ONLY_OVERRIDES
from tests.test_pipeline import TINY, compose_config

GRID_ONLY = NetworkConfig(image_branch=False, plan_prior=False)  # a network that the Q-loss trains


def _filled(q_net: torch.nn.Module, value: float) -> None:
    with torch.no_grad():
        for p in q_net.parameters():
            p.fill_(value)


def _averaged_to(kind: str, values: list[float], **config) -> tuple[torch.nn.Module, object]:
    q_net = make_q_network("ddqn", network=GRID_ONLY)
    config = LearnerConfig(weight_average=kind, **config)
    learner = make_learner("ddqn", q_net, config=config)
    average = make_weight_average(q_net, config)
    for value in values:  # θ after three updates, set by hand
        _filled(q_net, value)
        average.update_parameters(q_net)
    _filled(q_net, -1.0)  # the last update's θ, which the average replaces
    assert finish_with_average(average, q_net, learner)
    return q_net, learner


def _all_equal(tensors, value: float) -> bool:
    return all(torch.allclose(t, torch.full_like(t, value)) for t in tensors)


def _target_is_online(learner) -> bool:
    online, target = learner.loss.value_network_params, learner.loss.target_value_network_params
    return all(torch.equal(online.get(k), v) for k, v in target.items(True, True))


def test_swa_ends_with_the_plain_mean_of_the_updates_in_both_networks():
    q_net, learner = _averaged_to("swa", [1.0, 3.0, 8.0])
    assert _all_equal(q_net.parameters(), 4.0)  # (1 + 3 + 8) / 3
    assert _target_is_online(learner)  # θ̂: a fresh copy of the average


def test_ema_ends_with_the_moving_average():
    q_net, learner = _averaged_to("ema", [1.0, 3.0, 8.0], ema_decay=0.5)
    # the first update starts the average at θ: 1; then 0.5·1 + 0.5·3 = 2; then 0.5·2 + 0.5·8 = 5
    assert _all_equal(q_net.parameters(), 5.0)
    assert _target_is_online(learner)


def test_an_average_that_never_took_an_update_leaves_the_weights_alone():
    q_net = make_q_network("ddqn", network=GRID_ONLY)
    learner = make_learner("ddqn", q_net)
    before = [p.detach().clone() for p in q_net.parameters()]
    assert not finish_with_average(make_weight_average(q_net, LearnerConfig(weight_average="swa")), q_net, learner)
    assert all(torch.equal(a, b) for a, b in zip(before, q_net.parameters(), strict=True))
    assert make_weight_average(q_net, LearnerConfig()) is None  # off: the paper's last weights


def test_a_run_with_an_average_trains_the_same_and_ends_with_it(tmp_path):
    from pipeline.training.agent import load_agent
    from pipeline.training.train import train

    def run(name: str, *extra: str):
        # grid-only (a learner: no plan prior): the average is over whatever parameters the network has; rendering
        # would only add time
        t = train(compose_config(*TINY, *GRID_ONLY_OVERRIDES, "logger=none", "train.max_frames=96",
                                 "evaluation.episodes=0", f"run.dir={tmp_path / name}", *extra))
        t.close()
        metrics = [{k: v for k, v in r.items() if k != "wall_time"} for r in t.run.read_metrics()]
        return t, metrics

    plain, plain_metrics = run("plain")
    ema, ema_metrics = run("ema", "learner.weight_average=ema", "learner.ema_decay=0.9")
    assert len(plain_metrics) >= 6 and ema_metrics == plain_metrics  # acting and updates never read the average
    assert int(ema.agent.weight_average.n_averaged) == ema.state.updates > 0
    averaged = [p.detach() for p in ema.agent.weight_average.module.parameters()]
    assert all(torch.equal(a, p) for a, p in zip(averaged, ema.agent.q_net.parameters(), strict=True))
    assert not all(torch.equal(a, p) for a, p in zip(averaged, plain.agent.q_net.parameters(), strict=True))
    _, agent = load_agent(ema.run.path)  # what a mission starts from
    assert all(torch.equal(a, p) for a, p in zip(averaged, agent.q_net.parameters(), strict=True))
    assert _target_is_online(agent.learner)
