"""Mission metrics on the true map: shortest obstacle-free path (A*), path length and SPL. Pure numpy.

The grid method moves the UAV one cell at a time in four directions ("Mapping and Navigation"), so the optimal
route on the world's blocked grid is a 4-connected, unit-cost shortest path; A* with the Manhattan heuristic
(admissible and consistent on that graph) finds it. SPL, "success weighted by (normalized inverse) path length"
(Anderson et al., 2018, *On Evaluation of Embodied Navigation Agents*), is

    SPL = (1/N) Σ_i S_i · l_i / max(p_i, l_i)

with S_i the success of mission i, l_i its shortest path length and p_i the length the agent flew. A UAV that
meets an obstacle has flown toward it and back: `flight_spl` takes p_i as the moves flown (blocked ones included),
and gives the path-based figure beside it.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence

import numpy as np

_STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def shortest_path(blocked: np.ndarray, start: Sequence[int], goal: Sequence[int],
                  bounds: tuple[int, int, int, int] | None = None) -> list[tuple[int, int]] | None:
    """Cells (x, y) of a shortest 4-connected path from `start` to `goal` over free cells of `blocked` (indexed
    [x, y]), both ends included; None if the goal cannot be reached.

    `bounds` (x0, y0, x1, y1), inclusive, confines the path, e.g. to the search area T_sa the navigator keeps to.
    Ties between equally short paths are broken deterministically (lowest f, then lowest g, then first pushed).
    """
    blocked = np.asarray(blocked, dtype=bool)
    x0, y0, x1, y1 = bounds if bounds is not None else (0, 0, blocked.shape[0] - 1, blocked.shape[1] - 1)
    x0, y0 = max(x0, 0), max(y0, 0)
    x1, y1 = min(x1, blocked.shape[0] - 1), min(y1, blocked.shape[1] - 1)
    s, g = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for name, c in (("start", s), ("goal", g)):
        if not (x0 <= c[0] <= x1 and y0 <= c[1] <= y1):
            raise ValueError(f"{name} {c} lies outside the grid bounds {(x0, y0, x1, y1)}")
    if blocked[s] or blocked[g]:
        return None
    free = ~blocked
    parent: dict[tuple[int, int], tuple[int, int] | None] = {s: None}
    cost = {s: 0}
    counter = 0
    frontier = [(abs(s[0] - g[0]) + abs(s[1] - g[1]), 0, counter, s)]
    while frontier:
        _, d, _, cell = heapq.heappop(frontier)
        if cell == g:
            path = [cell]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        if d > cost[cell]:
            continue  # a stale entry
        cx, cy = cell
        for dx, dy in _STEPS:
            nx, ny = cx + dx, cy + dy
            if not (x0 <= nx <= x1 and y0 <= ny <= y1) or not free[nx, ny]:
                continue
            nd = d + 1
            nxt = (nx, ny)
            if nd < cost.get(nxt, 1 << 60):
                cost[nxt] = nd
                parent[nxt] = cell
                counter += 1
                heapq.heappush(frontier, (nd + abs(nx - g[0]) + abs(ny - g[1]), nd, counter, nxt))
    return None


def path_length(cells: Iterable[Sequence[int]]) -> float:
    """Length (m, one cell = 1 m) of a route given as its successive cells: the sum of the steps between
    consecutive cells (a repeated cell, as after a voided move, adds nothing)."""
    arr = np.asarray(list(cells), dtype=np.float64).reshape(-1, 2)
    if len(arr) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(arr, axis=0), axis=1).sum())


def shortest_path_length(blocked: np.ndarray, start: Sequence[int], goal: Sequence[int],
                         bounds: tuple[int, int, int, int] | None = None) -> float:
    """l: the length (m) of the shortest obstacle-free path; inf when there is none."""
    path = shortest_path(blocked, start, goal, bounds)
    return float("inf") if path is None else float(len(path) - 1)


def spl(successes: Sequence[bool], shortest: Sequence[float], taken: Sequence[float]) -> float:
    """Success weighted by path length, (1/N) Σ S_i l_i / max(p_i, l_i) (Anderson et al., 2018)."""
    s = np.asarray(successes, dtype=np.float64)
    lengths = np.asarray(shortest, dtype=np.float64)
    flown = np.asarray(taken, dtype=np.float64)
    if not (s.shape == lengths.shape == flown.shape) or s.ndim != 1 or not len(s):
        raise ValueError(f"successes, shortest and taken must be equal-length, non-empty sequences; got shapes "
                         f"{s.shape}, {lengths.shape}, {flown.shape}")
    if (lengths < 0).any() or (flown < 0).any():
        raise ValueError("path lengths must be non-negative")
    if (s.astype(bool) & ~np.isfinite(lengths)).any():
        raise ValueError("a successful mission needs a finite shortest path length")
    ratio = np.zeros_like(s)
    ok = s > 0
    denom = np.maximum(flown[ok], lengths[ok])
    ratio[ok] = np.where(denom > 0, lengths[ok] / np.where(denom > 0, denom, 1.0), 1.0)
    return float(np.mean(s * ratio))


def flight_spl(success: bool, shortest: float, steps: int, path_length: float) -> tuple[float, float]:
    """(SPL by the moves flown, SPL by the path): S·l / max(p, l) with p the decisions flown, each one cell's flight
    whether the UAV moved or met an obstacle and turned back (blocked moves cost battery and time: a flight of 225
    blocked moves over 710 cells is not a 0.79 flight), and with p the metres moved, as Anderson et al. (2018) write
    it for agents that cannot bump. A failed flight scores 0 either way."""
    if not success:
        return 0.0, 0.0
    return spl([True], [shortest], [float(steps)]), spl([True], [shortest], [path_length])
