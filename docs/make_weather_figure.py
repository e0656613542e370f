"""Render one forest frame at 320 × 240 under every weather of the paper and save docs/weather.png (a grid).

Rows: snow, dust, fog; columns: none, light (15 %), heavy (30 %). Every panel is the same TensorDict (the start
frame of the fixed mission of `seed`: pixels and depth) through one `Weather` transform, reset and then run for
a few frames so that the particle fields have moved; V is the visibility each condition maps to.

    python docs/make_weather_figure.py [--out docs/weather.png] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import envs  # noqa: E402

FRAMES_OF_MOTION = 3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_name("weather.png")))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = envs.ForestEnv(width=320, height=240, random_start=False, seed=args.seed)
    td = env.reset()
    fig, axes = plt.subplots(3, 3, figsize=(9.6, 7.6), dpi=100)
    for row, kind in enumerate(("snow", "dust", "fog")):
        for col, name in enumerate(("none", f"{kind}15", f"{kind}30")):
            weather = envs.weather_from_name(name, seed=args.seed, view_distance=env.config.view_distance)
            out = weather._reset(td.empty(), td.clone())
            for _ in range(FRAMES_OF_MOTION):
                out = weather._call(td.clone())
            ax = axes[row, col]
            ax.imshow(out["pixels"].numpy())
            ax.set_xticks([])
            ax.set_yticks([])
            label = "none" if name == "none" else f"{kind} {name[-2:]} % (V = {_visibility(name, env):.0f} m)"
            ax.set_title(label, fontsize=10)
    fig.suptitle(f"the same forest frame (seed {args.seed}, 320 × 240, view distance "
                 f"{env.config.view_distance:.0f} m) under each weather", fontsize=11)
    fig.tight_layout()
    fig.savefig(args.out)
    env.close()
    print(f"wrote {args.out}")


def _visibility(name: str, env: envs.ForestEnv) -> float:
    from envs.weather import PRESETS, visibility

    kind, intensity = PRESETS[name]
    return visibility(kind, intensity, env.config.view_distance)


if __name__ == "__main__":
    main()
