"""Per-frame rendering cost of each domain at 84 × 84 (TinyRenderer, one core), and of each weather transform.

For every domain: random valid moves through `NavigationCore` (with the world clock, so animals walk and rotors
turn), then the mean time of a full step, of a bare `getCameraImage` of the scene as it stood (the renderer's
floor) and the triangles in the scene. Then the time of each `Weather` on an 84 × 84 frame.

    python benchmarks/render_domains.py [--steps 400] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402

from envs import DOMAINS, WEATHER_NAMES, EnvConfig, NavigationCore, weather_from_name  # noqa: E402


def domain_cost(domain: str, steps: int, seed: int) -> tuple[float, float, int, int]:
    """(ms per step, ms per bare capture, mean triangles in the scene, mean moving bodies in the scene)."""
    core = NavigationCore(EnvConfig(domain=domain, seed=seed))
    core.seed(seed)
    core.reset()
    rng = np.random.default_rng(seed)
    step_time, capture_time, triangles, movers = 0.0, 0.0, 0, 0
    sim, cfg = core.sim, core.config
    for i in range(steps + 20):
        valid = np.flatnonzero(core.navigator.action_mask())
        action = int(rng.choice(valid)) if len(valid) else 0  # boxed in: the step limit ends the episode
        t = time.perf_counter()
        _, _, term, trunc, _ = core.step(action)
        if i >= 20:
            step_time += time.perf_counter() - t
            x, y = core.navigator.position + 0.5
            yaw = (0.0, np.pi / 2, np.pi, -np.pi / 2)[core.navigator.heading]
            view = sim.view_matrix(float(x), float(y), cfg.altitude, yaw)
            t = time.perf_counter()
            sim.capture(view)
            capture_time += time.perf_counter() - t
            triangles += sum(sim.world.tile_mesh(*tile).triangles for tile in sim._bodies) if i % 50 == 0 else 0
            movers += len(sim._movers)
        if term or trunc:
            core.reset()
    core.close()
    return step_time / steps * 1e3, capture_time / steps * 1e3, triangles // max(1, steps // 50), movers / steps


def weather_cost(name: str, frames: int = 200) -> float:
    """ms per 84 × 84 frame of one weather transform."""
    weather = weather_from_name(name, view_distance=20.0)
    gen = torch.Generator().manual_seed(0)
    td = TensorDict(pixels=torch.randint(0, 256, (84, 84, 3), dtype=torch.uint8, generator=gen),
                    depth=torch.rand(84, 84, generator=gen) * 20)
    weather._reset(td, td.clone())
    t = time.perf_counter()
    for _ in range(frames):
        weather._call(td.clone())
    return (time.perf_counter() - t) / frames * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for domain in DOMAINS:
        step, capture, tris, movers = domain_cost(domain, args.steps, args.seed)
        print(f"{domain:8s} step {step:5.2f} ms | bare getCameraImage {capture:5.2f} ms | ~{tris} scenery triangles"
              f" | {movers:.1f} moving bodies in the scene")
    for name in WEATHER_NAMES:
        print(f"weather {name:7s} {weather_cost(name):5.2f} ms per 84x84 frame")


if __name__ == "__main__":
    main()
