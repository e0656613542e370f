"""Bodies that move: animals walking along paths, wind-turbine rotors turning. Pure numpy, no pybullet.

A group's pose is a pure function of the world clock `t` (seconds, kept by `NavigationCore`): `poses(t)` gives
each body's position and orientation, so one seed and one clock give one picture and one proximity answer, and
nothing needs resetting. The Sim draws each body near the camera as one extra pybullet body, repositioned every
frame; `World.moving_obstacle_near` tests the groups marked `obstacle` ("Policy for obstacle avoidance": an
object closer than 1 m) against their `occupancy(t)` cylinders, so a moving animal blocks a cell only while it
is there.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from envs.worlds import mesh as meshes


class MovingBodies:
    """Interface of a group of moving bodies; subclasses hold the arrays, one row per body.

    - `meshes`: the distinct shapes, each in its body frame (facing +x, feet or hub at the origin);
      `shape[i]` is the mesh of body i.
    - `poses(t)`: positions (N, 3) and orientations (N, 4) as pybullet quaternions (x, y, z, w).
    - `occupancy(t)`: (N, 5) vertical cylinders x, y, radius, z0, z1 for the proximity test.
    """

    obstacle: ClassVar[bool] = False
    meshes: tuple[meshes.Mesh, ...]
    shape: np.ndarray

    def __len__(self) -> int:
        return len(self.shape)

    def poses(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def occupancy(self, t: float) -> np.ndarray:
        return np.zeros((0, 5))

    @cached_property
    def reach(self) -> np.ndarray:
        """(N,) horizontal extent of each body around its pose origin (m): how far it can poke into view."""
        per_shape = np.array([np.hypot(m.vertices[:, 0], m.vertices[:, 1]).max() if len(m.vertices) else 0.0
                              for m in self.meshes])
        return per_shape[self.shape] if len(self.shape) else np.zeros(0)


def yaw_quaternion(yaw: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (x, y, z, w) of rotations by `yaw` about +z."""
    yaw = np.asarray(yaw, dtype=np.float64)
    return np.stack([np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2), np.cos(yaw / 2)], -1)


@dataclass(frozen=True, eq=False)
class PathWalkers(MovingBodies):
    """Kinematic bodies walking at a constant speed along closed paths: the savanna's animals.

    Body i is `offset[i] + speed[i] * t` metres along its closed polyline `paths[i]` (the last waypoint joins the
    first), facing the way it walks. Herds share one path at different offsets.
    """

    obstacle: ClassVar[bool] = True
    meshes: tuple[meshes.Mesh, ...]
    shape: np.ndarray  # (N,) int
    paths: np.ndarray  # (N, K, 2) waypoints
    offset: np.ndarray  # (N,) m along the path at t = 0
    speed: np.ndarray  # (N,) m/s; negative walks the loop the other way
    radius: np.ndarray  # (N,) occupancy radius (m) around the body's centre
    height: np.ndarray  # (N,) occupancy top (m)

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Each path's segment starts, vectors, lengths and cumulative lengths (computed once)."""
        start = self.paths
        delta = np.roll(self.paths, -1, axis=1) - start
        length = np.linalg.norm(delta, axis=2)
        return start, delta, length, np.cumsum(length, axis=1)

    def positions(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) ground positions and (N,) headings (radians) at time `t`."""
        if not len(self.shape):
            return np.zeros((0, 2)), np.zeros(0)
        start, delta, length, cum = self._segments
        s = np.mod(self.offset + self.speed * t, cum[:, -1])
        seg = np.minimum((cum <= s[:, None]).sum(1), length.shape[1] - 1)
        rows = np.arange(len(seg))
        before = cum[rows, seg] - length[rows, seg]
        frac = np.clip((s - before) / np.maximum(length[rows, seg], 1e-9), 0.0, 1.0)
        xy = start[rows, seg] + frac[:, None] * delta[rows, seg]
        d = delta[rows, seg] * np.sign(self.speed)[:, None]
        return xy, np.arctan2(d[:, 1], d[:, 0])

    def near(self, xy: np.ndarray, distance: float, t: float, duration: float) -> PathWalkers:
        """The bodies that can come within `distance` of the point `xy` during [t, t + duration] (each walks at
        most |speed| · duration): what a flight of that long near `xy` has to watch."""
        here, _ = self.positions(t)
        reach = distance + np.abs(self.speed) * duration + self.radius
        index = np.nonzero(np.hypot(here[:, 0] - xy[0], here[:, 1] - xy[1]) < reach)[0]
        return PathWalkers(self.meshes, self.shape[index], self.paths[index], self.offset[index], self.speed[index],
                           self.radius[index], self.height[index])

    def poses(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        xy, heading = self.positions(t)
        return np.column_stack([xy, np.zeros(len(xy))]), yaw_quaternion(heading)

    def occupancy(self, t: float) -> np.ndarray:
        xy, _ = self.positions(t)
        return np.column_stack([xy, self.radius, np.zeros(len(xy)), self.height])


@dataclass(frozen=True, eq=False)
class Rotors(MovingBodies):
    """Turbine rotors turning about their horizontal axis (a visual effect of the clock; never obstacles)."""

    meshes: tuple[meshes.Mesh, ...]
    shape: np.ndarray  # (N,) int
    hubs: np.ndarray  # (N, 3) hub centres
    yaw: np.ndarray  # (N,) direction of the rotor axis (radians about +z)
    omega: np.ndarray  # (N,) rad/s
    phase: np.ndarray  # (N,) blade angle at t = 0

    def poses(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        spin = self.phase + self.omega * t
        # q = q_yaw ⊗ q_spin(about local +x): yaw the axis, then turn the blades about it.
        cy, sy = np.cos(self.yaw / 2), np.sin(self.yaw / 2)
        cs, ss = np.cos(spin / 2), np.sin(spin / 2)
        quat = np.stack([cy * ss, sy * ss, sy * cs, cy * cs], -1)
        return self.hubs.astype(np.float64), quat


# --- meshes in the body frame -----------------------------------------------------------------------------
def transform_faces(faces: np.ndarray, rotation: np.ndarray, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Faces (F, 3, 3) rotated by a proper rotation (winding, hence culling, is kept) then moved by `offset`."""
    if np.linalg.det(rotation) <= 0:
        raise ValueError("rotation must be proper (det +1) to keep faces wound counter-clockwise")
    return np.asarray(faces) @ np.asarray(rotation).T + np.asarray(offset)


def rotor_mesh(blade_length: float, material: int, hub_material: int, blades: int = 3) -> meshes.Mesh:
    """Hub and blades in the rotor frame: the axis along +x, blades in the y-z plane, hub at the origin."""
    builder = meshes.MeshBuilder()
    builder.add_faces(meshes.blob_faces(0.0, 0.0, 0.0, 0.35, 1.0), meshes.swatch_uv(hub_material))
    root, chord_root, chord_tip, thick = 0.25, 0.28, 0.1, 0.06
    # A blade built upright (along +z) from its root quad to its tip quad, then turned into place.
    bottom = np.array([[-thick, -chord_root, root], [thick, -chord_root, root], [thick, chord_root, root],
                       [-thick, chord_root, root]])
    top = np.array([[-thick, -chord_tip, blade_length], [thick, -chord_tip, blade_length],
                    [thick, chord_tip, blade_length], [-thick, chord_tip, blade_length]])
    blade = meshes.hexahedron_faces(bottom, top, caps=(False, True))
    for k in range(blades):
        theta = 2 * np.pi * k / blades
        radial = np.array([0.0, np.cos(theta), np.sin(theta)])
        chord = np.array([0.0, np.sin(theta), -np.cos(theta)])  # x × chord = radial: a proper rotation
        rotation = np.column_stack([[1.0, 0.0, 0.0], chord, radial])
        builder.add_faces(transform_faces(blade, rotation), meshes.swatch_uv(material))
    return builder.build()


@dataclass(frozen=True)
class Build:
    """Proportions of a low-poly quadruped (m); the body frame faces +x with the feet at z = 0."""

    body_length: float
    body_depth: float  # belly to back
    body_width: float
    leg_height: float  # ground to belly
    neck_top: float  # height of the head
    neck_reach: float  # how far ahead of the shoulders the head sits
    head_length: float
    trunk: bool = False  # an elephant's trunk hanging from the head


def quadruped_mesh(build: Build, body_material: int, leg_material: int) -> meshes.Mesh:
    """A quadruped from boxes: body, four legs, neck and head (and a trunk), 70-90 faces."""
    b = build
    builder = meshes.MeshBuilder()
    half_l, half_w = b.body_length / 2, b.body_width / 2
    belly, back = b.leg_height, b.leg_height + b.body_depth
    builder.add_faces(meshes.slab_faces(-half_l, 0.0, half_l, 0.0, half_w, belly, back, bottom=True),
                      meshes.swatch_uv(body_material))
    leg = 0.09 * max(b.body_width / 0.5, 1.0) ** 0.5
    for lx in (-half_l + leg, half_l - leg):
        for ly in (-half_w + leg, half_w - leg):
            builder.add_faces(meshes.slab_faces(lx - leg, ly, lx + leg, ly, leg, 0.0, belly + 0.05),
                              meshes.swatch_uv(leg_material))
    # Neck: a tilted box from the shoulders up to the head.
    nw = max(0.6 * half_w, 0.08)
    sx, sz = half_l - 0.5 * nw, back - 0.3 * b.body_depth
    hx, hz = half_l + b.neck_reach, b.neck_top
    quad = lambda cx, cz, w, dz: np.array([[cx - w, -w, cz - dz], [cx + w, -w, cz + dz],  # noqa: E731
                                           [cx + w, w, cz + dz], [cx - w, w, cz - dz]])
    builder.add_faces(meshes.hexahedron_faces(quad(sx, sz, nw, 0.0), quad(hx - 0.3 * nw, hz - 0.1, 0.8 * nw, 0.0)),
                      meshes.swatch_uv(body_material))
    hw = 0.9 * nw
    builder.add_faces(meshes.slab_faces(hx - 0.5 * hw, 0.0, hx + b.head_length, 0.0, hw, hz - 2 * hw, hz,
                                        bottom=True), meshes.swatch_uv(body_material))
    if b.trunk:
        tx, tw = hx + b.head_length - 0.12, 0.12
        builder.add_faces(meshes.hexahedron_faces(quad(tx, 0.25, 0.6 * tw, 0.0), quad(tx, hz - hw, tw, 0.0)),
                          meshes.swatch_uv(body_material))
    return builder.build()
