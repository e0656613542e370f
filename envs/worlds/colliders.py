"""Collision geometry of a world, per scenery tile, for multirotor mode. Pure numpy, no pybullet.

The same primitives that draw the scenery and fill the blocked grid become simple solids, so that what the UAV
can hit, what its proximity sensing reads and what computer-vision mode marks blocked agree (each solid is the
occupancy `World.blocked_cells` tests): prisms (trunks, posts), cones (canopies, as their cylinder) and tufts are
upright cylinders, blobs (bushes, rocks) spheres, logs horizontal capsules lying on the ground, and walls
(hedges, rails) a box along their segment with a cylinder at each end (a stadium swept from z0 to z1). `decor`
is never solid, as in the blocked grid; moving bodies are not covered here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.worlds.base import Primitives, World

SPHERE, CYLINDER, CAPSULE, BOX = "sphere", "cylinder", "capsule", "box"
MAX_CHILDREN = 16  # pybullet's MAX_COMPOUND_COLLISION_SHAPES


@dataclass
class TileColliders:
    """The solids anchored in one tile, ready for a compound collision shape (local z along each solid's axis)."""

    kinds: list[str]
    radii: np.ndarray  # (N,) spheres, cylinders, capsules
    lengths: np.ndarray  # (N,) cylinder height or capsule segment length
    half_extents: np.ndarray  # (N, 3) boxes
    positions: np.ndarray  # (N, 3) centres
    orientations: np.ndarray  # (N, 4) quaternions (x, y, z, w)
    lower: np.ndarray  # (3,) bounds of everything in the tile
    upper: np.ndarray  # (3,)
    lows: np.ndarray  # (N, 3) bounds of each solid
    highs: np.ndarray  # (N, 3)

    def __len__(self) -> int:
        return len(self.kinds)

    def groups(self, size: int = MAX_CHILDREN) -> list[TileColliders]:
        """The solids split into groups of at most `size`, each spatially compact (bands of 4 m along x, then y),
        with its own bounds: pybullet caps a compound shape at 16 children."""
        if len(self) <= size:
            return [self]
        order = np.lexsort((self.positions[:, 1], np.floor(self.positions[:, 0] / 4.0)))
        out = []
        for start in range(0, len(order), size):
            idx = order[start:start + size]
            out.append(TileColliders([self.kinds[i] for i in idx], self.radii[idx], self.lengths[idx],
                                     self.half_extents[idx], self.positions[idx], self.orientations[idx],
                                     self.lows[idx].min(0), self.highs[idx].max(0), self.lows[idx],
                                     self.highs[idx]))
        return out


def _yaw_quaternion(angle: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, float(np.sin(angle / 2)), float(np.cos(angle / 2)))


def _lying_quaternion(angle: float) -> tuple[float, float, float, float]:
    """Local z turned a quarter about z × d, so that it lies along d = (cos a, sin a, 0)."""
    s = float(np.sin(np.pi / 4))
    return (-float(np.sin(angle)) * s, float(np.cos(angle)) * s, 0.0, s)


class _Solids:
    def __init__(self) -> None:
        self.rows: list[tuple] = []
        self.lows: list[tuple] = []
        self.highs: list[tuple] = []

    def add(self, kind: str, position, radius=0.0, length=0.0, half=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0),
            low=None, high=None) -> None:
        self.rows.append((kind, radius, length, half, position, quat))
        self.lows.append(low)
        self.highs.append(high)

    def cylinder(self, x, y, r, z0, z1) -> None:
        self.add(CYLINDER, (x, y, (z0 + z1) / 2), radius=r, length=z1 - z0, low=(x - r, y - r, z0),
                 high=(x + r, y + r, z1))

    def build(self) -> TileColliders:
        if not self.rows:
            none = np.zeros((0, 3))
            return TileColliders([], np.zeros(0), np.zeros(0), none, none, np.zeros((0, 4)), np.zeros(3),
                                 np.zeros(3), none, none)
        kinds, radii, lengths, halves, positions, quats = zip(*self.rows)
        lows, highs = np.asarray(self.lows, float), np.asarray(self.highs, float)
        return TileColliders(list(kinds), np.asarray(radii, float), np.asarray(lengths, float),
                             np.asarray(halves, float), np.asarray(positions, float), np.asarray(quats, float),
                             lows.min(0), highs.max(0), lows, highs)


def tile_colliders(world: World, tx: int, ty: int) -> TileColliders:
    """Solids of every primitive anchored in tile (tx, ty) (the anchor rule of `World.tile_mesh`)."""
    p, n, ts = world.primitives, world.tiles_per_side, world.tile_size
    tile = tx * n + ty

    def members(kind: str) -> np.ndarray:
        arr = getattr(p, kind, None)
        if arr is None or not len(arr):
            return np.zeros((0, 8))
        anchors = p.anchors(kind) if hasattr(p, "anchors") else (
            (arr[:, 0:2] + arr[:, 2:4]) / 2 if kind in ("logs", "walls") else arr[:, 0:2])
        t = np.clip((anchors // ts).astype(np.int64), 0, n - 1)
        return arr[t[:, 0] * n + t[:, 1] == tile]

    out = _Solids()
    for kind in ("prisms", "cones"):
        for x, y, r, z0, z1, _ in members(kind):
            out.cylinder(x, y, r, z0, z1)
    for x, y, r, h, _ in members("tufts"):
        out.cylinder(x, y, r, 0.0, h)
    for x, y, z, r, _squash, _ in members("blobs"):
        out.add(SPHERE, (x, y, z), radius=r, low=(x - r, y - r, z - r), high=(x + r, y + r, z + r))
    for x0, y0, x1, y1, r, _ in members("logs"):
        out.add(CAPSULE, ((x0 + x1) / 2, (y0 + y1) / 2, r), radius=r, length=float(np.hypot(x1 - x0, y1 - y0)),
                quat=_lying_quaternion(np.arctan2(y1 - y0, x1 - x0)),
                low=(min(x0, x1) - r, min(y0, y1) - r, 0.0), high=(max(x0, x1) + r, max(y0, y1) + r, 2 * r))
    for x0, y0, x1, y1, hw, z0, z1, _ in members("walls"):
        length = float(np.hypot(x1 - x0, y1 - y0))
        if length > 0:
            out.add(BOX, ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), half=(length / 2, hw, (z1 - z0) / 2),
                    quat=_yaw_quaternion(np.arctan2(y1 - y0, x1 - x0)),
                    low=(min(x0, x1) - hw, min(y0, y1) - hw, z0), high=(max(x0, x1) + hw, max(y0, y1) + hw, z1))
        out.cylinder(x0, y0, hw, z0, z1)
        out.cylinder(x1, y1, hw, z0, z1)
    return out.build()


def max_overhang(primitives: Primitives) -> float:
    """How far (m) any solid reaches horizontally beyond its anchor point: the margin for streaming by tile."""
    p = primitives
    reach = [0.0]
    for kind, column in (("prisms", 2), ("cones", 2), ("blobs", 3), ("tufts", 2)):
        arr = getattr(p, kind, None)
        if arr is not None and len(arr):
            reach.append(float(arr[:, column].max()))
    for kind, column in (("logs", 4), ("walls", 4)):
        arr = getattr(p, kind, None)
        if arr is not None and len(arr):
            reach.append(float((np.hypot(arr[:, 2] - arr[:, 0], arr[:, 3] - arr[:, 1]) / 2 + arr[:, column]).max()))
    return max(reach)
