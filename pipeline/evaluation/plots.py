"""Figures written into run directories: training curves, and the route over the map (like the paper's route figure)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pipeline.evaluation.mission import MissionReport  # noqa: E402


def rolling_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean over the last `window` values at every episode (over all so far for the first ones), so that the
    curve starts at the first episode instead of after `window` of them: a run of 20 episodes still has one."""
    values = np.asarray(values, dtype=float)
    if not len(values):
        return values
    totals = np.cumsum(np.concatenate([[0.0], values]))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(0, ends - window)
    return (totals[ends] - totals[starts]) / (ends - starts)


def training_curves(rows: Sequence[dict], path: Path, window: int = 50) -> Path:
    """Reward and steps per decision-map episode, rolling success rate and the success streak."""
    episode = np.array([int(r["episode"]) for r in rows])
    reward = np.array([float(r["reward"]) for r in rows])
    steps = np.array([int(r["steps"]) for r in rows])
    success = np.array([int(r["success"]) for r in rows], dtype=float)
    streak = np.array([int(r["streak"]) for r in rows])
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, values, label in ((axes[0], reward, "reward per episode"), (axes[1], steps, "steps per episode")):
        ax.plot(episode, values, lw=0.6, alpha=0.5)
        if len(values) >= 2:
            ax.plot(episode, rolling_mean(values, window), lw=1.5)
        ax.set_ylabel(label)
    if len(success):
        axes[2].plot(episode, rolling_mean(success, window), marker="." if len(success) < 2 else None,
                     label=f"success (last {min(window, len(success))} ep)")
    axes[2].plot(episode, streak / max(1, streak.max(initial=1)), lw=0.8, label="streak (scaled)")
    axes[2].set_ylim(-0.05, 1.05)
    axes[2].set_xlabel("decision-map episode")
    axes[2].legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def route_map(report: MissionReport, blocked_truth: np.ndarray, path: Path, title: str = "") -> Path:
    """The mission's route over the true obstacle grid, with the obstacles it met circled in red."""
    xs = [c[0] for c in report.route] + [report.goal[0]]
    ys = [c[1] for c in report.route] + [report.goal[1]]
    x0, x1 = max(0, min(xs) - 6), min(blocked_truth.shape[0], max(xs) + 7)
    y0, y1 = max(0, min(ys) - 6), min(blocked_truth.shape[1], max(ys) + 7)
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.imshow(blocked_truth[x0:x1, y0:y1].T, origin="lower", cmap="Greys", alpha=0.35,
              extent=(x0, x1, y0, y1), interpolation="nearest")
    route = np.array(report.route, dtype=float) + 0.5
    ax.plot(route[:, 0], route[:, 1], "-", lw=1.2, color="tab:blue", label="route")
    if report.blocked:
        b = np.array(report.blocked, dtype=float) + 0.5
        ax.scatter(b[:, 0], b[:, 1], s=60, facecolors="none", edgecolors="red", label="obstacles met")
    ax.scatter([report.start[0] + 0.5], [report.start[1] + 0.5], marker="o", color="green", label="start ŝ")
    ax.scatter([report.goal[0] + 0.5], [report.goal[1] + 0.5], marker="*", s=150, color="gold", label="goal ĝ")
    ax.set_title(title or f"{report.distance:.0f} m mission: {'success' if report.success else 'failed'}")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_gif(frames: Sequence[np.ndarray], path: Path, fps: int = 8, scale: int = 2) -> Path:
    from PIL import Image

    images = [Image.fromarray(f).resize((f.shape[1] * scale, f.shape[0] * scale), Image.NEAREST) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path
