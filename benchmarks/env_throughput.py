"""Computer-vision-mode throughput: steps/s with random valid actions, 100 m versus 400 m missions.

Prints, for each mission size, steps/s of the bare core and of the TorchRL env with the default transforms, the
mean time of a bare `getCameraImage` of the same scenes (the floor a step cannot beat) and the ratios the issue
sets goals for: >= 300 steps/s at 84 × 84 on one core, and 400 m ÷ 100 m step time <= 1.2. Then what the camera's
occupancy labels cost a grid-only step (`env.occupancy_labels`, on only with `algo.camera_map`): the bare core
with them off and on, in alternating rounds in one process.

    python benchmarks/env_throughput.py [--steps 1500] [--seed 0]

One core: torch and BLAS threads are pinned to 1 (the env itself is single-threaded).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from envs import EnvConfig, ForestEnv, NavigationCore, default_transforms  # noqa: E402


def core_rate(config: EnvConfig, steps: int, seed: int) -> tuple[float, list]:
    """Steps/s of `NavigationCore` and the camera poses it rendered (to time bare renders of the same views)."""
    core = NavigationCore(config)
    core.seed(seed)
    core.reset()
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(50):  # warm-up: tiles enter the shape cache as they would in a long run
        _, _, term, trunc, _ = core.step(int(rng.choice(np.flatnonzero(core.navigator.action_mask()))))
        if term or trunc:
            core.reset()
    start = time.perf_counter()
    for _ in range(steps):
        action = int(rng.choice(np.flatnonzero(core.navigator.action_mask())))
        _, _, term, trunc, _ = core.step(action)
        nav = core.navigator
        poses.append((nav.position.copy(), nav.heading))
        if term or trunc:
            core.reset()
    rate = steps / (time.perf_counter() - start)
    # Bare renders of the same poses, with the scene already streamed for each: the renderer's floor.
    sim, cfg = core.sim, core.config
    bare = 0.0
    for (pos, heading) in poses[:: max(1, len(poses) // 300)]:
        x, y = pos + 0.5
        yaw = (0.0, np.pi / 2, np.pi, -np.pi / 2)[heading]
        sim.render(float(x), float(y), cfg.altitude, yaw)
        view = sim.view_matrix(float(x), float(y), cfg.altitude, yaw)
        t = time.perf_counter()
        sim.capture(view)
        bare += time.perf_counter() - t
    bare /= len(poses[:: max(1, len(poses) // 300)])
    bodies = sim.bodies_in_scene
    core.close()
    return rate, [bare, bodies]


def grid_step_time(config: EnvConfig, steps: int, seed: int) -> float:
    """Seconds per step of a grid-only `NavigationCore` under random valid moves."""
    core = NavigationCore(config)
    core.seed(seed)
    core.reset()
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = core.step(int(rng.choice(np.flatnonzero(core.navigator.action_mask()))))
        if term or trunc:
            core.reset()
    return (time.perf_counter() - start) / steps


def torchrl_rate(config: EnvConfig, steps: int, seed: int) -> float:
    """Steps/s of `ForestEnv` + default transforms, stepped as a collector does (`step_and_maybe_reset`)."""
    from torchrl.envs import ActionMask, TransformedEnv

    env = TransformedEnv(ForestEnv(config), default_transforms())
    env.append_transform(ActionMask())  # rand_action then draws valid moves only
    env.set_seed(seed)
    td = env.reset()
    for i in range(steps + 50):
        if i == 50:
            start = time.perf_counter()
        _, td = env.step_and_maybe_reset(env.rand_action(td))
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {}
    for distance in (100.0, 400.0):
        cfg = EnvConfig(mission_distance=distance)
        core, (bare, bodies) = core_rate(cfg, args.steps, args.seed)
        trl = torchrl_rate(cfg, args.steps, args.seed)
        rows[distance] = (core, trl, bare)
        print(f"{distance:5.0f} m mission (world {cfg.size} m): core {core:6.1f} steps/s | ForestEnv+transforms "
              f"{trl:6.1f} steps/s | bare getCameraImage {bare * 1e3:.2f} ms ({1 / bare:.0f}/s), "
              f"{bodies} bodies in scene | step / bare render = {1 / core / bare:.2f}")
    for i, name in enumerate(("core", "ForestEnv+transforms")):
        ratio = rows[100.0][i] / rows[400.0][i]
        print(f"{name}: 400 m / 100 m step time = {ratio:.2f} (goal <= 1.2)")
    print(f"best 84x84 rate: {max(rows[100.0][0], rows[400.0][0]):.0f} steps/s (goal >= 300 on one core)")
    times: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(4):
        for labels in (False, True):
            times[labels].append(grid_step_time(EnvConfig(render=False, occupancy_labels=labels), args.steps,
                                                args.seed))
    off, on = (float(np.median(times[k])) for k in (False, True))
    print(f"grid-only step: labels off {off * 1e6:.0f} µs, on {on * 1e6:.0f} µs ({(on - off) / on:.0%} of a step "
          f"with them; the median of 4 alternating rounds)")


if __name__ == "__main__":
    main()
