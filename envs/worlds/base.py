"""A world: obstacle geometry on a 1 m grid, scenery meshes per tile, lighting. Pure numpy, no pybullet.

Worlds hand the Sim geometry; they never talk to pybullet themselves. The same primitives drive the picture
(meshes) and the proximity test that marks cells blocked ("Policy for obstacle avoidance": an object closer than
1 m to the UAV), so what the camera sees and what the rewards read cannot drift apart. `decor` is the one
exception, by design: scenery that never stops a UAV (tall grass, a nacelle 14 m up) is drawn but not tested.

Time-varying bodies (animals, turbine rotors) are `movers` (envs/worlds/movers.py): their pose is a pure
function of the world clock, the Sim draws them where they stand at that time, and `moving_obstacle_near` is
the proximity test for the ones that are obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from envs.worlds import mesh as meshes

# Materials are swatches of the texture atlas; a domain chooses their colours.
BARK, LEAVES_DARK, LEAVES_MID, LEAVES_LIGHT, BUSH, LOG, STONE, MISC = range(8)


@dataclass(frozen=True)
class Lighting:
    """Directional light handed to TinyRenderer (`getCameraImage(lightDirection=...)`)."""

    direction: tuple[float, float, float]
    colour: tuple[float, float, float]
    ambient: float
    diffuse: float
    specular: float


@dataclass
class Primitives:
    """Obstacle geometry, one array per kind (metres; z up; the ground is z = 0).

    - `prisms`  (N, 6): x, y, radius, z0, z1, material — vertical trunks, posts, towers.
    - `cones`   (N, 6): x, y, radius, z0, z1, material — canopies (a cone, occupancy as its cylinder).
    - `blobs`   (N, 6): x, y, z, radius, squash, material — bushes, rocks (occupancy as a sphere).
    - `logs`    (N, 6): x0, y0, x1, y1, radius, material — fallen trunks lying on the ground.
    - `walls`   (N, 8): x0, y0, x1, y1, half_width, z0, z1, material — upright slabs along a segment: hedges,
      fence rails, nacelles (occupancy as the segment's stadium swept from z0 to z1).
    - `tufts`   (N, 5): x, y, radius, height, material — grass tufts of crossed blades (occupancy as a cylinder).
    """

    prisms: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    cones: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    blobs: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    logs: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, 8)))
    tufts: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    KINDS = ("prisms", "cones", "blobs", "logs", "walls", "tufts")

    def count(self) -> int:
        return sum(len(getattr(self, kind)) for kind in self.KINDS)

    def anchors(self, kind: str) -> np.ndarray:
        """(N, 2) anchor point of each primitive of `kind`: its centre, or a segment's midpoint."""
        arr = getattr(self, kind)
        return (arr[:, 0:2] + arr[:, 2:4]) / 2 if kind in ("logs", "walls") else arr[:, 0:2]


def crop_to_world(parts: list[Primitives], size: int) -> Primitives:
    """Chunks' primitives merged, keeping those anchored inside [0, size)²: how chunked worlds stay crop-stable."""
    out = {}
    for kind in Primitives.KINDS:
        arr = np.concatenate([getattr(p, kind) for p in parts])
        xy = Primitives(**{kind: arr}).anchors(kind)
        out[kind] = arr[(xy >= 0).all(1) & (xy < size).all(1)]
    return Primitives(**out)


@dataclass
class World:
    """A square world of `size` × `size` one-metre cells, cell (x, y) spanning [x, x+1) × [y, y+1)."""

    domain: str
    seed: int
    size: int
    primitives: Primitives
    lighting: Lighting
    palette: np.ndarray  # (8, 3) uint8: colour of each material swatch
    ground: np.ndarray  # (h, w, 3) uint8: ground texture, stretched over each tile
    tile_size: int = 16
    decor: Primitives = field(default_factory=Primitives)  # drawn, never an obstacle
    movers: tuple = ()  # MovingBodies groups (envs/worlds/movers.py): poses are functions of the world clock

    # --- obstacle grid ------------------------------------------------------------------------------------
    def blocked_cells(self, altitude: float, radius: float) -> np.ndarray:
        """Bool grid [x, y]: True where some object lies closer than `radius` to the cell centre at `altitude`."""
        key = (round(altitude, 6), round(radius, 6))
        cache = self.__dict__.setdefault("_blocked_cache", {})
        if key not in cache:
            cache[key] = _blocked_grid(self.primitives, self.size, altitude, radius)
        return cache[key]

    def moving_obstacle_near(self, point: np.ndarray, t: float, radius: float) -> bool:
        """True where a moving obstacle (an animal) lies closer than `radius` to `point` (x, y, z) at time `t`."""
        return obstacle_near(self.movers, point, t, radius)

    # --- scenery ------------------------------------------------------------------------------------------
    @property
    def tiles_per_side(self) -> int:
        return -(-self.size // self.tile_size)

    def _members(self, prims: Primitives) -> dict[str, np.ndarray]:
        """Tile index (tx * tiles_per_side + ty) of each primitive, by its anchor point."""
        out = {}
        for kind in Primitives.KINDS:
            t = np.clip((prims.anchors(kind) // self.tile_size).astype(np.int64), 0, self.tiles_per_side - 1)
            out[kind] = t[:, 0] * self.tiles_per_side + t[:, 1]
        return out

    @cached_property
    def _tile_members(self) -> dict[str, np.ndarray]:
        return self._members(self.primitives)

    @cached_property
    def _decor_members(self) -> dict[str, np.ndarray]:
        return self._members(self.decor)

    def tile_mesh(self, tx: int, ty: int) -> meshes.Mesh:
        """One merged mesh of everything anchored in tile (tx, ty), ground and decor included."""
        builder = meshes.MeshBuilder()
        ts = self.tile_size
        faces, uv = meshes.ground_faces(tx * ts, ty * ts, ts)
        builder.add_faces(faces, uv)
        tile = tx * self.tiles_per_side + ty
        _add_primitives(builder, self.primitives, self._tile_members, tile)
        _add_primitives(builder, self.decor, self._decor_members, tile)
        return builder.build()

    def atlas(self) -> np.ndarray:
        """The texture atlas (256 × 256 RGB): one flat swatch per material, the ground in the last row."""
        px = 256 // meshes.ATLAS_SWATCHES
        atlas = np.zeros((256, 256, 3), dtype=np.uint8)
        for index, colour in enumerate(self.palette):
            row, col = divmod(index, meshes.ATLAS_SWATCHES)
            atlas[row * px:(row + 1) * px, col * px:(col + 1) * px] = colour
        rows = np.linspace(0, self.ground.shape[0] - 1, px).astype(int)
        cols = np.linspace(0, self.ground.shape[1] - 1, 256).astype(int)
        atlas[meshes.GROUND_ROW * px:] = self.ground[rows][:, cols]
        # pybullet reads textures with v = 0 at the bottom row of the image file.
        return atlas[::-1].copy()


def _add_primitives(builder: meshes.MeshBuilder, p: Primitives, members: dict[str, np.ndarray], tile: int) -> None:
    for x, y, r, z0, z1, m in p.prisms[members["prisms"] == tile]:
        builder.add_faces(meshes.prism_faces(x, y, r, z0, z1, phase=x + y), meshes.swatch_uv(int(m)))
    for x, y, r, z0, z1, m in p.cones[members["cones"] == tile]:
        builder.add_faces(meshes.cone_faces(x, y, r, z0, z1, sides=7, phase=x - y), meshes.swatch_uv(int(m)))
    for x, y, z, r, squash, m in p.blobs[members["blobs"] == tile]:
        builder.add_faces(meshes.blob_faces(x, y, z, r, squash, phase=x * y), meshes.swatch_uv(int(m)))
    for x0, y0, x1, y1, r, m in p.logs[members["logs"] == tile]:
        builder.add_faces(meshes.log_faces(x0, y0, x1, y1, r), meshes.swatch_uv(int(m)))
    for x0, y0, x1, y1, hw, z0, z1, m in p.walls[members["walls"] == tile]:
        builder.add_faces(meshes.slab_faces(x0, y0, x1, y1, hw, z0, z1), meshes.swatch_uv(int(m)))
    tufts = p.tufts[members["tufts"] == tile]
    if len(tufts):
        for material in np.unique(tufts[:, 4]):
            same = tufts[tufts[:, 4] == material]
            builder.add_faces(meshes.tuft_faces(same[:, 0], same[:, 1], same[:, 2], same[:, 3]),
                              meshes.swatch_uv(int(material)))


def _segment_distance(px, py, x0, y0, x1, y1):
    """Horizontal distance from points (px, py) to segments (x0, y0)-(x1, y1); arrays broadcast."""
    dx, dy = x1 - x0, y1 - y0
    t = np.clip(((px - x0) * dx + (py - y0) * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
    return np.hypot(px - x0 - t * dx, py - y0 - t * dy)


def obstacle_near(groups, point, t: float, radius: float) -> bool:
    """True where a body of the obstacle groups among `groups` (movers) lies closer than `radius` to `point`
    (x, y, z) at time `t`: `World.moving_obstacle_near` over all of a world's, a flight over the ones it can meet."""
    for group in groups:
        if group.obstacle:
            x, y, r, z0, z1 = group.occupancy(t).T  # (N, 5) cylinders x, y, r, z0, z1
            if (cylinder_distance(point[0], point[1], point[2], x, y, r, z0, z1) < radius).any():
                return True
    return False


def cylinder_distance(px, py, pz, x, y, r, z0, z1):
    """Distance from the point (px, py, pz) to upright cylinders (x, y, radius r, from z0 to z1); 0 inside."""
    dh = np.maximum(np.hypot(px - x, py - y) - r, 0.0)
    dz = np.maximum(np.maximum(z0 - pz, pz - z1), 0.0)
    return np.hypot(dh, dz)


def _blocked_grid(prims: Primitives, size: int, altitude: float, radius: float) -> np.ndarray:
    """Mark every cell whose centre, at `altitude`, is within `radius` of some primitive.

    Vectorised per kind over a stencil of nearby cells: each primitive only visits the cells its reach covers.
    """
    grid = np.zeros((size, size), dtype=bool)

    def mark(anchor_xy: np.ndarray, reach: np.ndarray, dist_fn) -> None:
        if not len(anchor_xy):
            return
        k = int(np.ceil(reach.max())) + 1
        off = np.arange(-k, k + 1)
        ox, oy = np.meshgrid(off, off, indexing="ij")
        cx = np.floor(anchor_xy[:, 0:1]).astype(np.int64) + ox.reshape(1, -1)
        cy = np.floor(anchor_xy[:, 1:2]).astype(np.int64) + oy.reshape(1, -1)
        hit = dist_fn(cx + 0.5, cy + 0.5) < radius
        hit &= (cx >= 0) & (cx < size) & (cy >= 0) & (cy < size)
        grid[cx[hit], cy[hit]] = True

    z = altitude
    for arr in (prims.prisms, prims.cones):
        if len(arr):
            x, y, r, z0, z1 = (arr[:, i:i + 1] for i in range(5))
            mark(arr[:, :2], arr[:, 2] + radius, lambda px, py, x=x, y=y, r=r, z0=z0, z1=z1:
                 cylinder_distance(px, py, z, x, y, r, z0, z1))
    if len(prims.blobs):
        b = prims.blobs
        x, y, bz, r = (b[:, i:i + 1] for i in range(4))
        mark(b[:, :2], b[:, 3] + radius,
             lambda px, py: np.sqrt((px - x) ** 2 + (py - y) ** 2 + (z - bz) ** 2) - r)
    if len(prims.logs):
        lg = prims.logs
        x0, y0, x1, y1, r = (lg[:, i:i + 1] for i in range(5))
        half = np.hypot(x1 - x0, y1 - y0)[:, 0] / 2

        def log_distance(px, py):
            dx, dy = x1 - x0, y1 - y0
            t = np.clip(((px - x0) * dx + (py - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
            return np.sqrt((px - x0 - t * dx) ** 2 + (py - y0 - t * dy) ** 2 + (z - r) ** 2) - r

        mark((lg[:, 0:2] + lg[:, 2:4]) / 2, half + lg[:, 4] + radius, log_distance)
    if len(prims.walls):
        w = prims.walls
        x0, y0, x1, y1, hw, z0, z1 = (w[:, i:i + 1] for i in range(7))
        half = np.hypot(x1 - x0, y1 - y0)[:, 0] / 2

        def wall_distance(px, py):
            dh = np.maximum(_segment_distance(px, py, x0, y0, x1, y1) - hw, 0.0)
            return np.hypot(dh, np.maximum(np.maximum(z0 - z, z - z1), 0.0))

        mark((w[:, 0:2] + w[:, 2:4]) / 2, half + w[:, 4] + radius, wall_distance)
    if len(prims.tufts):
        tf = prims.tufts
        x, y, r, h = (tf[:, i:i + 1] for i in range(4))
        mark(tf[:, :2], tf[:, 2] + radius, lambda px, py: cylinder_distance(px, py, z, x, y, r, 0.0, h))
    return grid
