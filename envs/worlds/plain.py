"""The plain field with a wind farm: an unseen domain ("Generalisation to Unseen Domains", the wind farm).

Open meadow cut into fields by hedges and post-and-rail fences (each with gates), a few lone trees and hay
bales, and small wind turbines whose rotors turn with the world clock. Towers, hedges, rails, trees and bales
are obstacles; nacelles and rotors sit far above the flight altitude and are scenery. The paper finds this
domain easy (a handful of obstacles per mission), so obstacles are sparse.

Turbines are small (hub 13-16 m, blades 6-7 m): with the camera's 90° field of view and 20 m far plane, a
100 m utility turbine would never show its rotor. Generated per 32 m chunk like the forest, so worlds crop.
"""

from __future__ import annotations

import numpy as np

from envs.worlds.base import Primitives, World, crop_to_world
from envs.worlds.forest import (
    CHUNK,
    chunk_rng,
    chunks_covering,
    ground_texture,
    jittered_palette,
    random_lighting,
)
from envs.worlds.movers import Rotors, rotor_mesh

WOOD, HEDGE, HEDGE_LIGHT, TOWER, NACELLE, BLADE, BARK, LEAVES, STRAW, GRASS = range(10)
COLOURS = [(112, 86, 58), (46, 82, 38), (64, 104, 46), (222, 222, 216), (196, 198, 200), (236, 236, 232),
           (84, 64, 44), (58, 104, 44), (200, 172, 96), (92, 132, 58)]

GATE = 6.0  # m; every hedge and fence leaves at least one gap this wide, so every field opens onto the next
SEGMENT = 6.0  # m; hedges and fences are cut into pieces no longer than this (each lands in one scenery tile)
POST_SPACING = 2.5


def _edge_runs(rng: np.random.Generator) -> list[tuple[float, float]]:
    """Stretches (along a 32 m chunk edge) that a hedge or fence covers, between one or two gates."""
    gates = sorted(rng.uniform(1.0, CHUNK - GATE - 1.0, int(rng.integers(1, 3))))
    runs, at = [], 0.0
    for g in gates:
        if g > at:
            runs.append((at, g))
        at = max(at, g + GATE)
    runs.append((at, float(CHUNK)))
    return [(a, b) for a, b in runs if b - a > 1.0]


def _pieces(a: float, b: float) -> np.ndarray:
    n = max(1, int(np.ceil((b - a) / SEGMENT)))
    edges = np.linspace(a, b, n + 1)
    return np.stack([edges[:-1], edges[1:]], 1)


def _plain_chunk(seed: int, cx: int, cy: int, wind: float) -> tuple[Primitives, Primitives, np.ndarray]:
    """Obstacles, decor and turbines (rows x, y, hub height, blade length, yaw, omega, phase) of one chunk."""
    rng = chunk_rng(seed, 0xA0, cx, cy)
    ox, oy = cx * CHUNK, cy * CHUNK
    walls, prisms, blobs, logs, tufts = [], [], [], [], []
    decor_walls = []

    # Field boundaries on the chunk's west and south edges: a hedge, a fence or nothing.
    for edge in ("west", "south"):
        kind = rng.choice(["hedge", "fence", "open"], p=[0.25, 0.2, 0.55])
        offset = rng.uniform(-1.5, 1.5)
        runs = _edge_runs(rng)
        if kind == "open":
            continue
        for a, b in runs:
            for s0, s1 in _pieces(a, b):
                if edge == "west":
                    p0, p1 = (ox + offset, oy + s0), (ox + offset, oy + s1)
                else:
                    p0, p1 = (ox + s0, oy + offset), (ox + s1, oy + offset)
                if kind == "hedge":
                    walls.append([*p0, *p1, rng.uniform(0.4, 0.6), 0.0, rng.uniform(1.6, 2.4),
                                  rng.choice([HEDGE, HEDGE_LIGHT])])
                else:
                    for z0, z1 in ((0.45, 0.55), (0.95, 1.05)):
                        walls.append([*p0, *p1, 0.04, z0, z1, WOOD])
                    n_posts = max(1, int(round((s1 - s0) / POST_SPACING)))
                    for f in np.arange(n_posts) / n_posts:
                        prisms.append([p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]), 0.06, 0.0, 1.15,
                                       WOOD])

    # A wind turbine in about half the chunks, clear of the field boundaries.
    turbines = []
    if rng.random() < 0.5:
        x, y = ox + rng.uniform(7, CHUNK - 7), oy + rng.uniform(7, CHUNK - 7)
        hub, blade = rng.uniform(13.0, 16.0), rng.uniform(6.0, 7.0)
        yaw = wind + rng.normal(0, 0.15)
        prisms.append([x, y, 0.55, 0.0, hub - 0.3, TOWER])
        axis = np.array([np.cos(yaw), np.sin(yaw)])
        front, back = np.array([x, y]) + 0.6 * axis, np.array([x, y]) - 1.8 * axis
        decor_walls.append([*back, *front, 0.45, hub - 0.45, hub + 0.45, NACELLE])
        hub_xy = np.array([x, y]) + 0.95 * axis
        turbines.append([*hub_xy, hub, blade, yaw, rng.uniform(0.45, 0.8) * rng.choice([-1, 1]),
                         rng.uniform(0, 2 * np.pi)])

    # Lone trees and round hay bales.
    for _ in range(rng.poisson(0.5)):
        x, y = ox + rng.uniform(3, CHUNK - 3), oy + rng.uniform(3, CHUNK - 3)
        r, z = rng.uniform(1.4, 2.2), rng.uniform(3.0, 4.0)
        prisms.append([x, y, rng.uniform(0.15, 0.25), 0.0, z, BARK])
        blobs.append([x, y, z, r, rng.uniform(0.75, 1.0), LEAVES])
    for _ in range(rng.poisson(0.6)):
        c = np.array([ox, oy]) + rng.uniform(3, CHUNK - 3, 2)
        a = rng.uniform(0, np.pi)
        half = 0.6 * np.array([np.cos(a), np.sin(a)])
        logs.append([*(c - half), *(c + half), 0.6, STRAW])

    # Meadow tufts, sparse.
    n = rng.poisson(CHUNK * CHUNK / 10)
    xy = np.array([ox, oy]) + rng.uniform(0, CHUNK, (n, 2))
    tufts = np.column_stack([xy, rng.uniform(0.12, 0.22, n), rng.uniform(0.2, 0.4, n), np.full(n, GRASS)])

    arr = lambda rows, k: np.array(rows, dtype=np.float64).reshape(-1, k)  # noqa: E731
    obstacles = Primitives(prisms=arr(prisms, 6), blobs=arr(blobs, 6), logs=arr(logs, 6), walls=arr(walls, 8))
    decor = Primitives(walls=arr(decor_walls, 8), tufts=tufts)
    return obstacles, decor, arr(turbines, 7)


def make_plain(seed: int, size: int) -> World:
    """The wind farm of `seed` cropped to `size` × `size` metres: a larger world contains the smaller one."""
    rng = np.random.default_rng([seed & 0xFFFFFFFF, 0xA1])
    wind = float(rng.uniform(0, 2 * np.pi))  # one wind direction per world: every rotor faces it
    chunks = [_plain_chunk(seed, cx, cy, wind) for cx, cy in chunks_covering(size)]
    turbines = np.concatenate([c[2] for c in chunks])
    turbines = turbines[(turbines[:, :2] >= 0).all(1) & (turbines[:, :2] < size).all(1)]
    blades = sorted({round(b, 1) for b in turbines[:, 3]})  # a few distinct rotor meshes
    shape = np.array([blades.index(round(b, 1)) for b in turbines[:, 3]], dtype=np.int64)
    rotors = Rotors(meshes=tuple(rotor_mesh(b, BLADE, NACELLE) for b in blades), shape=shape,
                    hubs=turbines[:, 0:3], yaw=turbines[:, 4], omega=turbines[:, 5], phase=turbines[:, 6])
    ground = ground_texture(rng, (86, 118, 52), (118, 146, 64), speckle=(0.9, 1.08))
    stripes = 1.0 + 0.05 * np.sign(np.sin(2 * np.pi * np.arange(64) / 16.0))  # mown stripes, 4 m wide
    ground = np.clip(ground * stripes[None, :, None], 0, 255).astype(np.uint8)
    return World(domain="plain", seed=seed, size=size, primitives=crop_to_world([c[0] for c in chunks], size),
                 decor=crop_to_world([c[1] for c in chunks], size), movers=(rotors,) if len(shape) else (),
                 lighting=random_lighting(rng), palette=jittered_palette(rng, COLOURS, spread=8), ground=ground)
