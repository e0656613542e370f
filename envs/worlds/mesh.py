"""Low-poly meshes for scenery, merged per tile.

TinyRenderer's cost grows with the number of bodies in the scene, so each tile of a world is drawn as one mesh
whose triangles take their colour from a small texture atlas (one swatch per material). Faces get their own
vertices (flat normals), which keeps the low-poly look and lets the renderer light each face evenly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Atlas layout: an 8×8 grid of swatches on a square texture. A material is a swatch index; its UV is the swatch
# centre, so neighbouring swatches never bleed in. The last row is reserved for the ground, which samples a
# noise texture across the whole row.
ATLAS_SWATCHES = 8
GROUND_ROW = ATLAS_SWATCHES - 1


def swatch_uv(index: int) -> tuple[float, float]:
    """UV of the centre of swatch `index` (row-major)."""
    row, col = divmod(index, ATLAS_SWATCHES)
    return ((col + 0.5) / ATLAS_SWATCHES, (row + 0.5) / ATLAS_SWATCHES)


@dataclass
class Mesh:
    """Triangle soup for `pybullet.createVisualShape(GEOM_MESH, ...)`."""

    vertices: np.ndarray  # (V, 3) float
    indices: np.ndarray  # (3T,) int
    uvs: np.ndarray  # (V, 2) float
    normals: np.ndarray  # (V, 3) float

    @property
    def triangles(self) -> int:
        return len(self.indices) // 3


class MeshBuilder:
    """Accumulates flat-shaded faces; `build()` returns one merged `Mesh`."""

    def __init__(self) -> None:
        self._verts: list[np.ndarray] = []
        self._uvs: list[np.ndarray] = []
        self._normals: list[np.ndarray] = []
        self._count = 0

    def add_faces(self, faces: np.ndarray, uv: tuple[float, float] | np.ndarray) -> None:
        """Add triangles `faces` of shape (F, 3, 3); `uv` is one UV for all, or (F, 3, 2)."""
        faces = np.asarray(faces, dtype=np.float64).reshape(-1, 3, 3)
        normal = np.cross(faces[:, 1] - faces[:, 0], faces[:, 2] - faces[:, 0])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
        self._verts.append(faces.reshape(-1, 3))
        self._normals.append(np.repeat(normal, 3, axis=0))
        uv = np.asarray(uv, dtype=np.float64)
        self._uvs.append(np.broadcast_to(uv, (len(faces), 3, 2)).reshape(-1, 2) if uv.ndim == 1 else uv.reshape(-1, 2))
        self._count += len(faces) * 3

    def build(self) -> Mesh:
        if not self._count:
            return Mesh(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 3)))
        return Mesh(
            vertices=np.concatenate(self._verts),
            indices=np.arange(self._count, dtype=np.int64),
            uvs=np.concatenate(self._uvs),
            normals=np.concatenate(self._normals),
        )


def _ring(center: np.ndarray, radius: float, z: float, sides: int, phase: float) -> np.ndarray:
    angle = phase + 2 * np.pi * np.arange(sides) / sides
    return np.stack([center[0] + radius * np.cos(angle), center[1] + radius * np.sin(angle), np.full(sides, z)], 1)


def prism_faces(x: float, y: float, radius: float, z0: float, z1: float, sides: int = 6, phase: float = 0.0,
                top_radius: float | None = None) -> np.ndarray:
    """Side faces of a vertical prism (a frustum when `top_radius` differs); caps are never seen from the UAV."""
    centre = np.array([x, y])
    low = _ring(centre, radius, z0, sides, phase)
    high = _ring(centre, radius if top_radius is None else top_radius, z1, sides, phase)
    nxt = np.roll(np.arange(sides), -1)
    tri_a = np.stack([low, low[nxt], high[nxt]], 1)
    tri_b = np.stack([low, high[nxt], high], 1)
    return np.concatenate([tri_a, tri_b])


def cone_faces(x: float, y: float, radius: float, z0: float, z1: float, sides: int = 6, phase: float = 0.0,
               ) -> np.ndarray:
    """A closed cone: its underside is what the camera sees from below the canopy."""
    centre = np.array([x, y])
    base = _ring(centre, radius, z0, sides, phase)
    nxt = np.roll(np.arange(sides), -1)
    apex = np.broadcast_to(np.array([x, y, z1]), (sides, 3))
    hub = np.broadcast_to(np.array([x, y, z0]), (sides, 3))
    return np.concatenate([np.stack([base, base[nxt], apex], 1), np.stack([hub, base[nxt], base], 1)])


_OCTA = np.array([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=np.float64)
_OCTA_FACES = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [1, 0, 5], [2, 1, 5], [3, 2, 5], [0, 3, 5]])


def blob_faces(x: float, y: float, z: float, radius: float, squash: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """A low-poly sphere (octahedron subdivided once, 32 faces), squashed vertically by `squash`."""
    tris = _OCTA[_OCTA_FACES]
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
    sub = np.concatenate([np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    sub /= np.linalg.norm(sub, axis=2, keepdims=True)
    rot = np.array([[np.cos(phase), -np.sin(phase), 0], [np.sin(phase), np.cos(phase), 0], [0, 0, 1]])
    sub = sub @ rot.T
    return sub * np.array([radius, radius, radius * squash]) + np.array([x, y, z])


def log_faces(x0: float, y0: float, x1: float, y1: float, radius: float, sides: int = 5) -> np.ndarray:
    """A horizontal prism lying on the ground from (x0, y0) to (x1, y1)."""
    axis = np.array([x1 - x0, y1 - y0, 0.0])
    length = np.linalg.norm(axis)
    axis /= length
    side = np.array([-axis[1], axis[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    angle = 2 * np.pi * np.arange(sides) / sides
    ring = (np.cos(angle)[:, None] * side + np.sin(angle)[:, None] * up) * radius + np.array([x0, y0, radius])
    far = ring + axis * length
    nxt = np.roll(np.arange(sides), -1)
    return np.concatenate([np.stack([ring, far[nxt], ring[nxt]], 1), np.stack([ring, far, far[nxt]], 1)])


def ground_faces(x0: float, y0: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Two triangles covering a square tile, and UVs that span the atlas' ground row."""
    corners = np.array([[x0, y0, 0], [x0 + size, y0, 0], [x0 + size, y0 + size, 0], [x0, y0 + size, 0]], float)
    v_lo, v_hi = (GROUND_ROW + 0.02) / ATLAS_SWATCHES, (GROUND_ROW + 0.98) / ATLAS_SWATCHES
    uv = np.array([[0.01, v_lo], [0.99, v_lo], [0.99, v_hi], [0.01, v_hi]])
    faces = corners[[[0, 1, 2], [0, 2, 3]]]
    return faces, uv[[[0, 1, 2], [0, 2, 3]]]


def hexahedron_faces(bottom: np.ndarray, top: np.ndarray, caps: tuple[bool, bool] = (False, True)) -> np.ndarray:
    """A closed-sided box between two quads, each (4, 3) counter-clockwise seen from above (+z).

    Sides wind counter-clockwise seen from outside, as `prism_faces` does; `caps` adds the bottom and top quads.
    The quads need not be level or equal, so tilted and tapered boxes (a neck, a blade) come out of it too.
    """
    b, t = np.asarray(bottom, dtype=np.float64), np.asarray(top, dtype=np.float64)
    nxt = np.array([1, 2, 3, 0])
    faces = [np.stack([b, b[nxt], t[nxt]], 1), np.stack([b, t[nxt], t], 1)]
    if caps[0]:
        faces.append(np.stack([b[[0, 0]], b[[2, 3]], b[[1, 2]]], 1))
    if caps[1]:
        faces.append(np.stack([t[[0, 0]], t[[1, 2]], t[[2, 3]]], 1))
    return np.concatenate(faces)


def slab_faces(x0: float, y0: float, x1: float, y1: float, half_width: float, z0: float, z1: float,
               bottom: bool = False) -> np.ndarray:
    """An upright box along the segment (x0, y0)-(x1, y1): a hedge, a fence rail, a nacelle (10 or 12 faces)."""
    axis = np.array([x1 - x0, y1 - y0], dtype=np.float64)
    axis /= np.linalg.norm(axis) + 1e-12
    side = np.array([-axis[1], axis[0]]) * half_width
    a, b = np.array([x0, y0], dtype=np.float64), np.array([x1, y1], dtype=np.float64)
    ring = np.stack([a - side, b - side, b + side, a + side])
    return hexahedron_faces(np.column_stack([ring, np.full(4, z0)]), np.column_stack([ring, np.full(4, z1)]),
                            caps=(bottom, True))


def tuft_faces(x: np.ndarray, y: np.ndarray, radius: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Grass tufts, vectorised: per tuft two crossed blades, each a triangle wound both ways (4 faces).

    Two-sided faces because a blade has no inside: TinyRenderer culls back faces.
    """
    x, y, r, h = (np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in (x, y, radius, height))
    phase = np.mod(x * 12.9898 + y * 78.233, np.pi)  # a stable pseudo-random orientation per tuft
    lean = 0.35 * r
    faces = []
    for k in range(2):
        angle = phase + k * np.pi / 2
        d = np.stack([np.cos(angle), np.sin(angle)], 1) * r[:, None]
        base_a = np.column_stack([x - d[:, 0], y - d[:, 1], np.zeros_like(x)])
        base_b = np.column_stack([x + d[:, 0], y + d[:, 1], np.zeros_like(x)])
        apex = np.column_stack([x - d[:, 1] / r * lean, y + d[:, 0] / r * lean, h])
        faces += [np.stack([base_a, base_b, apex], 1), np.stack([base_b, base_a, apex], 1)]
    return np.concatenate(faces)
