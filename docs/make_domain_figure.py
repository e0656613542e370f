"""Render each domain at 320 × 240 and save docs/domains.png: forest, plain (wind farm), savanna.

Top row at world time 0, bottom row the same poses 3 s later: rotors have turned, animals have walked, the
forest stands still. Poses face a moving body: an animal from 7-12 m, a turbine from 14-18 m (its hub, 13-16 m
up, enters a 90° lens only from about 13 m away); the forest's pose is the fixed mission's start.

    python docs/make_domain_figure.py [--out docs/domains.png] [--seed 0]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from envs import DOMAINS, EnvConfig, NavigationCore  # noqa: E402

LATER = 3.0  # s


def pose(core: NavigationCore) -> tuple[float, float, float, float]:
    """A free cell facing the first moving body that has one at the right range; else the mission start."""
    cfg = core.config
    for group in core.world.movers:
        near, far = (7.0, 12.0) if group.obstacle else (14.0, 18.0)
        pos, _ = group.poses(0.0)
        free = np.argwhere(core._free) + 0.5
        for target in pos[:, :2]:
            d = np.hypot(*(free - target).T)
            ok = np.flatnonzero((d > near) & (d < far))
            if len(ok):
                cam = free[ok[np.argmin(np.abs(d[ok] - (near + far) / 2))]]
                yaw = float(np.arctan2(*(target - cam)[::-1]))
                return float(cam[0]), float(cam[1]), cfg.altitude, yaw
    core.reset()
    x, y = core.navigator.position + 0.5
    return float(x), float(y), cfg.altitude, 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).with_name("domains.png")))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    fig, axes = plt.subplots(2, len(DOMAINS), figsize=(3.2 * len(DOMAINS), 5.6), dpi=100)
    for col, domain in enumerate(DOMAINS):
        core = NavigationCore(EnvConfig(domain=domain, seed=args.seed, width=320, height=240, random_start=False))
        p = pose(core)
        for row, t in enumerate((0.0, LATER)):
            rgb, _ = core.sim.render(*p, t=t)
            ax = axes[row, col]
            ax.imshow(rgb)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{domain}, t = {t:.0f} s", fontsize=10)
        core.close()
    fig.suptitle(f"the three domains (seed {args.seed}, 320 × 240); below, the same pose {LATER:.0f} s later",
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
