"""Multirotor-mode speed: simulated seconds per wall-clock second, with the camera rendered every step and
physics only.

Flies a 100 m forest mission (take-off, random valid moves cell to cell at 1 m/s, turns at each new decision
map) through `NavigationCore`, then the same kind of flying with the render left out, and prints both rates as
multiples of real time and their ratio. Goal: >= 20x real time with rendering, on one core.

    python benchmarks/multirotor_speed.py [--steps 300] [--seed 0]

One core: torch and BLAS threads are pinned to 1 (the simulation itself is single-threaded).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from envs import EnvConfig, NavigationCore  # noqa: E402


def with_rendering(config: EnvConfig, steps: int, seed: int) -> tuple[float, float, int]:
    """(simulated s, wall s, scenery contacts) of `steps` env steps, each rendering the on-board camera."""
    core = NavigationCore(config)
    core.seed(seed)
    core.reset()
    rng = np.random.default_rng(seed)
    sim = core.mover.sim
    clock0, contacts0 = sim.clock, sim.contacts
    start = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = core.step(int(rng.choice(np.flatnonzero(core.navigator.action_mask()))))
        if term or trunc:
            core.reset()
    wall = time.perf_counter() - start
    out = (sim.clock - clock0, wall, sim.contacts - contacts0)
    core.close()
    return out


def physics_only(config: EnvConfig, steps: int, seed: int) -> tuple[float, float]:
    """(simulated s, wall s) of the same flying with no camera: navigator and quadrotor only."""
    core = NavigationCore(config)
    core.seed(seed)
    core.reset()
    rng = np.random.default_rng(seed)
    nav, mover = core.navigator, core.mover
    clock0 = mover.sim.clock
    start = time.perf_counter()
    for _ in range(steps):
        result = nav.step(int(rng.choice(np.flatnonzero(nav.action_mask()))))
        mover.after_step(nav, result)
        if result.reached_goal:
            break
        if result.reached_target or result.truncated:
            nav.new_decision_map()
            mover.new_decision_map(nav)
    wall = time.perf_counter() - start
    out = (mover.sim.clock - clock0, wall)
    core.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    config = EnvConfig(mode="multirotor", random_start=False, mission_distance=100.0)
    hz = config.multirotor.physics_hz
    sim_r, wall_r, contacts = with_rendering(config, args.steps, args.seed)
    sim_p, wall_p = physics_only(config, args.steps, args.seed)
    rate_r, rate_p = sim_r / wall_r, sim_p / wall_p
    print(f"multirotor mode, {config.width}x{config.height} camera, physics at {hz} Hz, "
          f"{config.mission_distance:.0f} m forest mission, {args.steps} steps")
    print(f"  with rendering each step: {sim_r:7.1f} simulated s in {wall_r:6.2f} wall s = {rate_r:6.1f}x real time "
          f"({args.steps / wall_r:.1f} steps/s, {sim_r / args.steps:.2f} simulated s per step, {contacts} contacts)")
    print(f"  physics only            : {sim_p:7.1f} simulated s in {wall_p:6.2f} wall s = {rate_p:6.1f}x real time "
          f"({sim_p * hz / wall_p:.0f} physics steps/s)")
    print(f"  rendering / physics-only rate = {rate_r / rate_p:.2f}; goal >= 20x real time with rendering: "
          f"{'met' if rate_r >= 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
