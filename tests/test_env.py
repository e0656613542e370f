"""The env in TorchRL and gymnasium form: specs, checkers, determinism, bad input, transforms."""

import gymnasium
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

import envs
from envs import EnvConfig, ForestEnv, Outcome, ResizeImage, default_transforms

SMALL = dict(mission_distance=30.0, view_distance=15.0)


def test_check_env_specs_raw_and_transformed(env):
    check_env_specs(env, seed=0)
    tenv = TransformedEnv(ForestEnv(**SMALL), default_transforms())
    check_env_specs(tenv, seed=0)
    td = tenv.reset()
    image = td["image"]
    assert image.shape == (1, 84, 84) and image.dtype == torch.float32
    assert -1.0 <= image.min() < image.max() <= 1.0
    assert td["pixels"].dtype == torch.uint8  # raw frame kept for weather and logging
    tenv.close()


def test_rollout_carries_the_paper_fields(env):
    env.set_seed(1)
    td = env.rollout(40, break_when_any_done=False)
    assert td["action_mask"].dtype == torch.bool and td["action_mask"].shape == (40, 4)
    rewards = td["next", "reward"].squeeze(-1)
    outcomes = td["next", "outcome"]
    table = {Outcome.VALID: -0.04, Outcome.REVISIT: -0.25, Outcome.BLOCKED: -1.5, Outcome.INVALID: -0.75,
             Outcome.REACHED: 1.0}
    for o, r in zip(outcomes.tolist(), rewards.tolist()):
        assert r == pytest.approx(table[Outcome(o)])
    # Voided moves leave the UAV in place; any other move changes its cell by exactly one.
    moved = (td["next", "position"] - td["position"]).abs().sum(-1)
    voided = (outcomes == Outcome.BLOCKED) | (outcomes == Outcome.INVALID)
    stayed_in_episode = ~td["next", "done"].squeeze(-1)
    assert (moved[voided & stayed_in_episode] == 0).all()
    assert (moved[~voided & stayed_in_episode] == 1).all()
    assert td["depth"].min() > 0 and td["depth"].max() <= 15.0 + 1e-3


def test_same_seed_same_world_and_first_observations():
    a, b, c = ForestEnv(seed=5, **SMALL), ForestEnv(seed=5, **SMALL), ForestEnv(seed=6, **SMALL)
    for e in (a, b, c):
        e.set_seed(11)
    ta, tb, _ = a.reset(), b.reset(), c.reset()
    np.testing.assert_array_equal(a.core.world.primitives.prisms, b.core.world.primitives.prisms)
    for key in ("pixels", "depth", "decision_map", "position", "goal"):
        assert torch.equal(ta[key], tb[key]), key
    assert not np.array_equal(a.core.blocked, c.core.blocked)
    # Same actions from the same state give the same transitions.
    ra = a.rollout(20, break_when_any_done=False, auto_reset=False, tensordict=ta)
    td = tb
    for t in range(20):
        td = b.step(td.set("action", ra[t]["action"]))
        assert torch.equal(td["next", "pixels"], ra[t]["next", "pixels"])
        assert td["next", "reward"].item() == ra[t]["next", "reward"].item()
        td = b.reset() if td["next", "done"].item() else td["next"].clone()
    for e in (a, b, c):
        e.close()


def test_worlds_are_crop_stable():
    small = envs.make_world("forest", 3, 80)
    large = envs.make_world("forest", 3, 200)
    assert np.array_equal(small.blocked_cells(1.2, 1.0)[:60, :60], large.blocked_cells(1.2, 1.0)[:60, :60])


def test_gymnasium_face_passes_its_checker():
    env = gymnasium.make("UAVForest-v0", **SMALL)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert set(obs) == {"pixels", "depth", "clutter", "decision_map", "visits", "ahead_occupancy", "action_mask",
                        "target_distance"}
    assert {"position", "target_cell", "goal", "outcome"} <= set(info)
    obs, reward, terminated, truncated, info = env.step(int(np.flatnonzero(obs["action_mask"])[0]))
    assert reward in (-0.04, -0.25, -1.5, 1.0)
    with pytest.raises(ValueError, match="action must be an int in"):
        env.step(4)
    env.close()


def test_one_core_serves_both_faces():
    gym_env = envs.UAVForestGymEnv(seed=2, **SMALL)
    trl_env = ForestEnv(seed=2, **SMALL)
    obs, _ = gym_env.reset(seed=4)
    trl_env.set_seed(4)
    td = trl_env.reset()
    np.testing.assert_array_equal(obs["pixels"], td["pixels"].numpy())
    np.testing.assert_array_equal(obs["decision_map"], td["decision_map"].numpy())
    gym_env.close()
    trl_env.close()


@pytest.mark.parametrize("overrides, message", [
    (dict(domain="jungle"), r"domain must be one of forest, plain, savanna; got 'jungle'"),
    (dict(world_size=0), r"world_size must be an int >= 1; got 0"),
    (dict(world_size=-5), r"world_size must be an int >= 1; got -5"),
    (dict(mission_distance=-1.0), r"mission_distance must be a positive number; got -1.0"),
    (dict(seed="3"), r"seed must be an int; got '3'"),
    (dict(seed=2.5), r"seed must be an int; got 2.5"),
    (dict(random_start=False, goal=(500, 3)), r"goal \(500, 3\) lies outside the world"),
    (dict(random_start=False, start=(90, 90)), r"goal \(160, 160\) .* lies outside the world"),
    (dict(mission_distance=400.0, world_size=100), r"world_size 100 m cannot hold the search area"),
    (dict(mode="submarine"), r"mode must be one of computer_vision, multirotor; got 'submarine'"),
    (dict(fov=190.0), r"fov must be in \(0, 180\)"),
])
def test_bad_config_fails_with_one_clear_line(overrides, message):
    with pytest.raises(ValueError, match=message) as err:
        ForestEnv(**overrides)
    assert "\n" not in str(err.value)


def test_actions_outside_the_spec_are_refused(env):
    env.reset()
    td = env.reset()
    with pytest.raises(ValueError, match=r"action must be one of 0 \(forward\).*got 9"):
        env.step(td.set("action", torch.tensor(9)))
    with pytest.raises(ValueError, match="action must be one int"):
        env.step(td.set("action", torch.tensor([0.5])))


def test_unknown_env_option_is_named():
    with pytest.raises(ValueError, match="unknown env option\\(s\\) colour"):
        EnvConfig.from_dict({"colour": "green"})


def test_resize_transform_from_a_larger_native_frame():
    tenv = TransformedEnv(ForestEnv(width=160, height=120, **SMALL), default_transforms())
    td = tenv.reset()
    assert td["pixels"].shape == (120, 160, 3) and td["image"].shape == (1, 84, 84)
    check_env_specs(tenv, seed=0)
    tenv.close()
    r = ResizeImage(4, 4, in_keys=["x"])
    flat = torch.full((1, 8, 8), 0.5)
    assert torch.allclose(r._apply_transform(flat), torch.full((1, 4, 4), 0.5))


# --- solvable decision maps and grid-only mode (issue: the agent learns to navigate) ---------------------------
@pytest.mark.parametrize("domain", ["forest", "plain", "savanna"])
def test_every_training_decision_map_has_a_path_to_t_cell(domain):
    from envs import NavigationCore
    from envs.config import EnvConfig

    for seed in (0, 1):
        core = NavigationCore(EnvConfig(domain=domain, seed=seed, render=False))
        free = ~core.blocked
        for _ in range(200):
            core.reset()
            nav = core.navigator
            assert free[tuple(nav.target)], "T_cell is an obstacle"
            assert nav.steps_to(nav.target, free) is not None, "no path from the start to T_cell"
        # The paper's rule, for contrast: some T_cells cannot be reached (the forest: about a quarter).
        if domain == "forest":
            paper = NavigationCore(EnvConfig(domain=domain, seed=seed, render=False, reachable_target=False))
            misses = 0
            for _ in range(200):
                paper.reset()
                misses += paper.navigator.steps_to(paper.navigator.target, ~paper.blocked) is None
            assert misses > 20


def test_grid_only_mode_never_touches_pybullet():
    e = ForestEnv(mission_distance=30.0, view_distance=15.0, render=False)
    e.set_seed(0)
    torch.manual_seed(0)  # the rollout's random moves; and an episode that ends early restarts, so 20 steps is 20
    td = e.rollout(20, break_when_any_done=False)
    assert not e.core.sim.connected
    assert int(td["pixels"].max()) == 0 and td["depth"].unique().tolist() == [e.config.view_distance]
    assert td["visits"].shape == (20, 10, 10)
    e.close()


def test_random_starts_can_chain_decision_maps_into_one_mission():
    from envs import NavigationCore
    from envs.config import EnvConfig

    core = NavigationCore(EnvConfig(render=False, maps_per_mission=3, max_steps=5))
    starts = []
    for _ in range(6):
        core.reset()
        starts.append((core.missions, core.navigator.decision_maps))
        for a in range(5):  # run the decision map out (or reach T_cell)
            if core.step(a % 4)[2] or core.navigator.steps >= 5:
                break
    # Three decision maps per random start (unless ĝ is reached first, which 5-step maps cannot do here).
    assert starts == [(1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3)]
    paper = NavigationCore(EnvConfig(render=False))  # maps_per_mission=1: a fresh mission every episode
    paper.reset()
    paper.reset()
    assert paper.missions == 2
    with pytest.raises(ValueError, match="maps_per_mission must be an int >= 1; got 0"):
        EnvConfig(maps_per_mission=0)


def _first_maps(seed: int, count: int, read, **changes) -> list:
    """`read(core)` after each of `count` resets of a grid-only NavigationCore on forest `seed`."""
    from envs import NavigationCore
    from envs.config import EnvConfig

    core = NavigationCore(EnvConfig(render=False, seed=seed, **changes))
    out = []
    for _ in range(count):
        core.reset()
        out.append(read(core))
    return out


def test_near_goal_starts_put_the_goal_in_the_first_decision_map():
    from envs.config import EnvConfig

    def starts(**changes):
        return _first_maps(1, 200, lambda core: (tuple(core.navigator.start), tuple(core.navigator.goal),
                                                 tuple(core.navigator.target)), **changes)

    def near(s, g):  # within 4 cells of ĝ on both axes
        return max(abs(s[0] - g[0]), abs(s[1] - g[1])) <= 4

    uniform, every, quarter = starts(), starts(near_goal_starts=1.0), starts(near_goal_starts=0.25)
    assert sum(near(s, g) for s, g, _ in uniform) <= 6  # 1 of 200 here: ~0.5 % of a 71 x 71 square
    # Every start near ĝ, and ĝ the first T_cell (the 10 x 10 m̂ holds it, and with reachable_target it is reachable
    # or another cell is chosen: in a forest almost always ĝ).
    assert all(near(s, g) and s != g for s, g, _ in every)
    assert sum(t == g for _, g, t in every) >= 180  # 190 of 200 here
    assert 30 <= sum(near(s, g) for s, g, _ in quarter) <= 70  # 46 here, 50 expected
    assert starts(near_goal_starts=0.0) == uniform  # 0 draws nothing: the same missions as before the option
    with pytest.raises(ValueError, match=r"near_goal_starts must be a number in \[0, 1\]; got 1.5"):
        EnvConfig(near_goal_starts=1.5)


def test_detour_starts_put_walls_between_the_uav_and_its_first_t_cell():
    from envs.config import EnvConfig

    def detour(core):  # measured here, not with core.detour: BFS over the true grid inside m̂ ∩ T_sa - Manhattan
        nav = core.navigator
        return nav.steps_to(nav.target, ~core.blocked) - int(abs(nav.target - nav.position).sum())

    def detours(**changes):
        return _first_maps(0, 150, detour, **changes)

    uniform, every, half = detours(), detours(detour_starts=1.0), detours(detour_starts=0.5)
    assert sum(d >= 4 for d in uniform) <= 15  # 7 of 150 here: ~4 % of uniform starts in forest 0
    assert all(d >= 4 for d in every)
    assert 55 <= sum(d >= 4 for d in half) <= 95  # 65 here, ~77 expected (a half plus the uniform few)
    assert detours(detour_starts=0.0) == uniform  # 0 draws nothing: the same missions as before the option
    with pytest.raises(ValueError, match=r"detour_starts must be a number in \[0, 1\]; got -0.1"):
        EnvConfig(detour_starts=-0.1)


def test_a_mission_that_loops_on_a_decision_map_fails_it_and_aims_elsewhere_next():
    from envs import NavigationCore
    from envs.config import EnvConfig

    def loop_once(**rules):
        """The 100 m mission's first decision map, looped between two cells until it ends; then the next one."""
        core = NavigationCore(EnvConfig(render=False, random_start=False, **rules))
        core.reset()
        nav = core.navigator
        start, target = nav.position.copy(), nav.target.copy()
        action = int(np.flatnonzero(nav.action_mask())[0])
        back = {0: 1, 1: 0, 2: 3, 3: 2}[action]
        steps = 0
        while True:  # out and back: the same two cells until the map is over
            _, _, terminated, truncated, _ = core.step(action if steps % 2 == 0 else back)
            steps += 1
            assert not terminated
            if truncated:
                break
        core.reset()  # the next decision map, generated where the loop ended
        return steps, start, target, core.navigator

    steps, start, target, nav = loop_once(loop_limit=3, retarget_failed=True)
    assert steps == 6  # the start cell entered a 4th time
    assert (nav.position == start).all() and not (nav.target == target).all()
    steps, start, target, nav = loop_once()  # the paper: the step limit, then the same map again
    assert steps == 100 and (nav.position == start).all() and (nav.target == target).all()


def test_grid_only_factory_gives_the_pipelines_blank_image_and_passes_check_env_specs():
    from envs.factory import EnvFactory
    from envs.transforms import default_transforms

    cfg = EnvConfig(mission_distance=30.0, view_distance=15.0, render=False)
    env = EnvFactory(env=cfg)()
    check_env_specs(env, seed=0)
    td = env.rollout(5, break_when_any_done=False)  # 5 frames even if a random walk reaches T_cell sooner
    # What the paper's pipeline makes of the env's own blank frame: black -> grey 0 -> 0 * 2 - 1 = -1 everywhere.
    reference = TransformedEnv(ForestEnv(cfg), default_transforms()).reset()["image"]
    assert td["image"].shape == (5, 1, 84, 84) and torch.equal(td["image"][0], reference)
    assert td["image"].unique().tolist() == [-1.0]
    assert not env.base_env.core.sim.connected
    with pytest.raises(ValueError, match="weather='fog15' needs camera frames; env.render=false"):
        EnvFactory(env=cfg, weather="fog15")


def test_make_env_is_the_env_the_pipeline_builds():
    """The README's first example: `envs.make_env` is the env every collector gets from `EnvFactory`, observation
    for observation, with the keys the README lists."""
    from envs.factory import EnvFactory

    env = envs.make_env(seed=0, **SMALL)
    assert isinstance(env, TransformedEnv) and isinstance(envs.make_env(transforms=False, **SMALL), ForestEnv)
    pipeline_env = EnvFactory(env=EnvConfig(seed=0, **SMALL))()
    actions = torch.tensor([0, 3, 0, 2, 1, 0])
    tds = []
    for e in (env, pipeline_env):
        e.set_seed(0)
        td = e.reset()
        steps = []
        for a in actions:
            td["action"] = a
            out, td = e.step_and_maybe_reset(td)
            steps.append(out)
        tds.append(torch.stack(steps))
        e.close()
    mine, theirs = tds
    assert set(mine.keys(True, True)) == set(theirs.keys(True, True))
    for key in ("pixels", "depth", "decision_map", "action_mask", "image", "position", "outcome", "step_count"):
        assert torch.equal(mine["next", key], theirs["next", key]), key
