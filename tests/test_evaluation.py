"""The greedy evaluation after training (pipeline/evaluation/greedy.py): success, steps and the BFS optimum."""

import pytest
from tensordict.nn import TensorDictModule
from torch import nn

from envs import EnvConfig
from envs.factory import EnvFactory
from pipeline.evaluation.greedy import evaluate_greedy

SMALL = dict(mission_distance=30.0, view_distance=10.0, render=False)


class TowardTarget(nn.Module):
    """Q = -(distance to T_cell after the move): a greedy policy that heads straight for T_cell."""

    def forward(self, target_distance):
        return -target_distance


HEURISTIC = TensorDictModule(TowardTarget(), in_keys=["target_distance"], out_keys=["action_value"])


def test_straight_line_policy_is_optimal_where_nothing_is_in_the_way():
    # The wind farm's turbines are sparse: every decision map's BFS optimum is the straight (Manhattan) route,
    # which heading for T_cell takes, so each episode succeeds in exactly its optimal number of steps.
    report = evaluate_greedy(EnvFactory(EnvConfig(domain="plain", **SMALL)), HEURISTIC, world_seed=5, episodes=60)
    assert report.success_rate == 1.0 and report.unreachable == 0
    assert report.steps_mean == report.optimal_steps_mean
    assert report.path_ratio == 1.0
    assert report.to_dict()["world_seed"] == 5


def test_forest_detours_cost_steps_and_no_path_beats_the_optimum():
    report = evaluate_greedy(EnvFactory(EnvConfig(**SMALL)), HEURISTIC, world_seed=5, episodes=60)
    assert 0.5 < report.success_rate < 1.0  # trees box the straight line in: some episodes loop to the limit
    assert report.path_ratio >= 1.0  # a path shorter than the BFS optimum would be a bug in one of them
    assert report.steps_mean > report.optimal_steps_mean


def test_paper_rule_counts_unreachable_targets_and_bad_episode_counts_fail():
    factory = EnvFactory(EnvConfig(**SMALL, reachable_target=False))
    report = evaluate_greedy(factory, HEURISTIC, world_seed=5, episodes=60)
    assert report.unreachable > 0
    with pytest.raises(ValueError, match="evaluation.episodes must be an int >= 1; got 0"):
        evaluate_greedy(factory, HEURISTIC, world_seed=5, episodes=0)


def test_evaluation_starts_are_uniform_unless_asked_for_a_missions_last_maps():
    # A training env with near-goal or detour starts is still evaluated from uniform starts (comparable across
    # settings); near_goal_starts=1 evaluates maps that start within 4 cells of ĝ, so every optimum is at most 8 steps.
    plain = dict(SMALL, domain="plain")
    uniform = evaluate_greedy(EnvFactory(EnvConfig(**plain)), HEURISTIC, world_seed=5, episodes=40)
    trained_near = evaluate_greedy(EnvFactory(EnvConfig(**plain, near_goal_starts=0.5, detour_starts=0.5)),
                                   HEURISTIC, world_seed=5, episodes=40)
    last_maps = evaluate_greedy(EnvFactory(EnvConfig(**plain)), HEURISTIC, world_seed=5, episodes=40,
                                near_goal_starts=1.0)
    assert trained_near == uniform
    assert last_maps.optimal_steps_mean <= 8 < uniform.optimal_steps_mean


def test_detour_maps_are_the_ones_a_straight_line_cannot_solve():
    # min_detour=4 keeps maps whose BFS optimum exceeds the Manhattan distance to T_cell by >= 4 steps: walls in
    # the way. Heading straight for T_cell solves most uniform maps of a forest and few of these (35 / 40 and
    # 2 / 40 here); each kept optimum is >= 1 + 4 steps.
    factory = EnvFactory(EnvConfig(domain="forest", **SMALL))
    uniform = evaluate_greedy(factory, HEURISTIC, world_seed=5, episodes=40)
    detour = evaluate_greedy(factory, HEURISTIC, world_seed=5, episodes=40, min_detour=4)
    assert uniform.success_rate >= 0.75 and detour.success_rate <= 0.15
    assert detour.optimal_steps_mean >= 5 and detour.optimal_steps_mean > uniform.optimal_steps_mean
    with pytest.raises(ValueError, match="min_detour must be an int >= 0; got -1"):
        evaluate_greedy(factory, HEURISTIC, world_seed=5, episodes=1, min_detour=-1)
