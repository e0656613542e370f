"""The env in multirotor mode: TorchRL's spec checker, flights behind steps, collisions, battery, landing."""

import math

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

import envs.core
from envs import EnvConfig, ForestEnv, NavigationCore, Outcome
from envs.multirotor import MultirotorConfig
from envs.navigation import Action
from envs.worlds import Lighting, Primitives, World

MR = dict(mode="multirotor", width=32, height=32, view_distance=10.0)


def hand_world(prisms=(), size=32) -> World:
    rows = np.array([[x, y, r, 0.0, 10.0, 0] for x, y, r in prisms], dtype=float).reshape(-1, 6)
    return World(domain="forest", seed=0, size=size, primitives=Primitives(prisms=rows),
                 lighting=Lighting((0.3, 0.3, 0.9), (1, 1, 1), 0.6, 0.4, 0.05),
                 palette=np.tile(np.array([[90, 70, 50]], dtype=np.uint8), (8, 1)),
                 ground=np.full((8, 8, 3), 100, dtype=np.uint8))


@pytest.fixture
def in_world(monkeypatch):
    """Build cores over a hand-made world instead of a generated one."""
    def use(world: World):
        monkeypatch.setattr(envs.core, "make_world", lambda domain, seed, size: world)
    return use


def test_check_env_specs_in_multirotor_mode():
    env = ForestEnv(mission_distance=12.0, **MR)
    check_env_specs(env, seed=0)
    td = env.rollout(6, break_when_any_done=False)
    assert td["sim_time"].dtype == torch.float32 and td["collisions"].dtype == torch.int64
    env.close()


def test_each_step_flies_to_the_next_cell_centre():
    core = NavigationCore(EnvConfig(mission_distance=12.0, random_start=False, **MR))
    obs = core.reset()
    sim = core.mover.sim
    assert obs["sim_time"] > 1.0  # take-off from the ground to 1.2 m at 1 m/s
    rng = np.random.default_rng(0)
    moved = 0
    for _ in range(8):
        before = float(obs["sim_time"])
        obs, _, term, trunc, _ = core.step(int(rng.choice(np.flatnonzero(obs["action_mask"]))))
        centre = np.append(obs["position"] + 0.5, core.config.altitude)
        assert np.linalg.norm(sim.position() - centre) < core.config.multirotor.arrive_tolerance
        assert sim.position()[2] == pytest.approx(core.config.altitude, abs=0.05)
        if Outcome(int(obs["outcome"])) in (Outcome.VALID, Outcome.REVISIT, Outcome.REACHED):
            moved += 1
            assert 1.4 < obs["sim_time"] - before < 2.0  # 1 m at 1 m/s with 2 m/s² ramps (1.5 s), then settling
        if term or trunc:
            obs = core.reset()
    assert moved >= 4 and int(obs["collisions"]) == 0
    core.close()


def test_flying_into_a_trunk_is_counted_and_sensing_prevents_it(in_world):
    # Trunk at x = 6.0 (radius 0.3) between the centres of cells (5, 4) and (6, 4); the UAV starts at (4, 4)
    # and "forward" is +x (the bearing to ĝ = (10, 10) ties, and ties go to +x).
    in_world(hand_world(prisms=[(6.0, 4.5, 0.3)]))
    base = dict(mission_distance=10.0, world_size=32, random_start=False, start=(4, 4), **MR)
    blind = NavigationCore(EnvConfig(proximity=0.05, **base))  # a 5 cm "sensor" misses the trunk
    obs = blind.reset()
    assert obs["collisions"] == 0
    obs, *_ = blind.step(Action.FORWARD)  # the airframe (0.28 m half-span) reaches the bark before (5, 4)
    assert int(obs["outcome"]) == Outcome.VALID and obs["collisions"] == 1
    assert not blind.mover.last_flight.arrived and blind.mover.last_flight.contacts == 1
    blind.close()

    sensed = NavigationCore(EnvConfig(**base))  # the paper's 1 m: cell (5, 4) lies 0.2 m from the bark
    sensed.reset()
    obs, reward, *_ = sensed.step(Action.FORWARD)
    assert int(obs["outcome"]) == Outcome.BLOCKED and reward == -1.5 and obs["collisions"] == 0
    assert obs["position"].tolist() == [4, 4]
    sensed.close()


def test_mission_lands_at_the_goal(in_world):
    in_world(hand_world())
    core = NavigationCore(EnvConfig(mission_distance=2.9, world_size=32, random_start=False, start=(4, 4), **MR))
    obs = core.reset()
    assert obs["goal"].tolist() == [5, 5]
    core.step(Action.FORWARD)  # (5, 4)
    obs, reward, terminated, truncated, info = core.step(Action.LEFT)  # left of +x is +y: (5, 5) = ĝ
    assert info.reached_goal and terminated and reward == 1.0
    sim = core.mover.sim
    assert sim.landed and sim.position()[2] == pytest.approx(sim.rest_height, abs=0.02)
    assert np.linalg.norm(sim.position()[:2] - 5.5) < 0.1
    core.close()


def test_flight_time_budget_ends_the_mission(in_world):
    in_world(hand_world())
    flight = MultirotorConfig(flight_time_budget=4.0)  # take-off ~1.7 s, one move ~1.5 s
    env = ForestEnv(EnvConfig(mission_distance=12.0, world_size=32, random_start=False, start=(4, 4),
                              multirotor=flight, **MR))
    td = env.reset()
    assert 0.5 < td["battery"].item() < 1.0
    td = env.step(td.set("action", torch.tensor(Action.FORWARD)))["next"]
    assert not td["done"].item() and td["battery"].item() > 0
    td = env.step(td.set("action", torch.tensor(Action.FORWARD)))["next"]
    assert td["battery"].item() == 0.0 and td["truncated"].item() and not td["terminated"].item()
    # The budget is 4 s of hover; climbing and accelerating draw more than hovering, so it empties sooner.
    assert env.core._mission_over and 3.2 < td["sim_time"].item() < 4.0
    fresh = env.reset()  # a new mission with a full battery, back at ŝ
    assert fresh["battery"].item() > 0.5 and fresh["position"].tolist() == [4, 4]
    env.close()


def test_computer_vision_mode_reports_nominal_time():
    env = ForestEnv(mission_distance=12.0, width=32, height=32, view_distance=10.0, random_start=False)
    td = env.rollout(5, break_when_any_done=False)
    assert td["next", "sim_time"].tolist() == pytest.approx([1.0, 2.0, 3.0, 4.0, 5.0][: len(td)])
    assert (td["next", "collisions"] == 0).all() and (td["next", "battery"] == 1.0).all()
    env.close()


def test_multirotor_options_travel_through_from_dict():
    cfg = EnvConfig.from_dict({"mode": "multirotor", "multirotor": {"speed": 0.5, "quadrotor": {"mass": 0.9},
                                                                   "gains": {"position_frequency": [2, 2, 3]}}})
    assert cfg.multirotor.speed == 0.5 and cfg.multirotor.quadrotor.mass == 0.9
    assert cfg.multirotor.gains.position_frequency == (2, 2, 3)
    assert EnvConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match=r"unknown multirotor.quadrotor option\(s\) wings"):
        EnvConfig.from_dict({"multirotor": {"quadrotor": {"wings": 2}}})
    assert math.isclose(cfg.multirotor.dt, 1 / 240)
