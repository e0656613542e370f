"""Evaluation after training: the greedy policy (ε = 0) on decision maps of a forest it has not seen.

Training success counts ε-draws and a world the agent has learnt; this asks what the learnt policy does alone,
elsewhere. Each episode is one decision map from a random start (as in training) on world `world_seed`; its
optimum is the breadth-first shortest path on the *true* grid inside m̂ ∩ T_sa (`Navigator.steps_to`), so

    path_ratio = Σ steps / Σ optimal steps, over the successful episodes

is 1.0 for a policy that always takes a shortest path (voided moves count as steps: they cost a decision).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp
from tqdm import tqdm

from envs.checks import check_int
from envs.factory import EnvFactory
from modules import make_policy

if TYPE_CHECKING:
    from pipeline.training.build import Training


@dataclass(frozen=True)
class Evaluation:
    """The `evaluation` entry of summary.json."""

    world_seed: int
    episodes: int
    success_rate: float
    steps_mean: float
    optimal_steps_mean: float | None  # over the episodes whose T_cell can be reached at all
    path_ratio: float | None  # Σ steps / Σ optimum over successful episodes; None without one
    unreachable: int  # episodes whose T_cell no path reaches (only with env.reachable_target=false)

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_greedy(env_factory: EnvFactory, q_network: TensorDictModuleBase | None, *, world_seed: int,
                    episodes: int = 200, seed: int = 0, greedy_masked: bool = True,
                    progress: bool = False, policy: TensorDictModuleBase | None = None,
                    near_goal_starts: float = 0.0, min_detour: int = 0) -> Evaluation:
    """Run `episodes` decision maps of world `world_seed` with the greedy policy of `q_network` (no correction), or
    with `policy` in its place (e.g. :class:`modules.free_space_planner.FreeSpacePlanner`, a baseline).

    Starts are uniform whatever the training env's `near_goal_starts` and `detour_starts`, so that evaluations
    compare across training settings; `near_goal_starts=1.0` evaluates a mission's last decision maps instead (ĝ in m̂).
    `min_detour` > 0 keeps only maps whose optimum exceeds the Manhattan distance to T_cell by at least that many
    steps (walls in the way: the dead ends and pockets that missions lose their steps in); the others are
    drawn and skipped unflown."""
    check_int("evaluation.episodes", episodes, 1)
    check_int("min_detour", min_detour, 0)
    env = env_factory.with_env(seed=int(world_seed), random_start=True, near_goal_starts=float(near_goal_starts),
                               detour_starts=0.0)()
    env.set_seed(seed)
    forest = env.base_env
    if policy is None:
        policy = make_policy(q_network, epsilon=0.0, greedy_masked=greedy_masked)
    successes, steps, optimal, success_steps, success_optimal, unreachable = 0, [], [], 0, 0, 0
    bar = tqdm(total=episodes, desc="evaluate (greedy)", unit="map", disable=not progress, dynamic_ncols=True)
    try:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            for _ in range(episodes):
                td = env.reset() if not min_detour else _detour_map(env, min_detour, world_seed)
                best = forest.map_optimum()
                n = 0
                while True:
                    td = env.step(policy(td))
                    n += 1
                    nxt = td["next"]
                    if bool(nxt["done"]):
                        break
                    td = step_mdp(td)
                success = bool(nxt["terminated"])
                steps.append(n)
                if best is None:
                    unreachable += 1
                else:
                    optimal.append(best)
                    if success:
                        success_steps += n
                        success_optimal += best
                successes += int(success)
                bar.update(1)
    finally:
        bar.close()
        env.close()
    return Evaluation(
        world_seed=int(world_seed), episodes=episodes, success_rate=successes / episodes,
        steps_mean=sum(steps) / len(steps), optimal_steps_mean=sum(optimal) / len(optimal) if optimal else None,
        path_ratio=success_steps / success_optimal if success_optimal else None, unreachable=unreachable)


def evaluate_training(t: Training) -> Evaluation | None:
    """The greedy evaluation after a training run (`evaluation.episodes` decision maps of the training world's seed
    + 1000 unless `evaluation.world_seed` is set), added to its summary.json as "evaluation"; None if off."""
    ev, agent = t.config.evaluation, t.agent
    if ev.episodes <= 0:
        return None
    world = int(agent.env_factory.env.seed) + 1000 if ev.world_seed is None else ev.world_seed
    evaluation = evaluate_greedy(agent.env_factory, agent.actor, world_seed=world, episodes=ev.episodes,
                                 seed=t.config.seed, greedy_masked=agent.learner_cfg.greedy_masked,
                                 progress=t.config.run.progress)
    t.run.write_summary({**t.run.read_summary(), "evaluation": evaluation.to_dict()})
    return evaluation


def _detour_map(env, min_detour: int, world_seed: int):
    """Reset until the decision map needs a detour of at least `min_detour` steps; its first observation."""
    for _ in range(10_000):
        td = env.reset()
        if env.base_env.core.detour() >= min_detour:
            return td
    raise ValueError(f"no decision map with a detour of {min_detour} steps in 10 000 draws of world seed {world_seed}")
