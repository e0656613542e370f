"""The camera's pybullet client: a headless client that streams scenery tiles and renders the camera (the other
pybullet module is envs/quadrotor_sim.py, multirotor mode's body; envs/worlds/ only hands them geometry).

Rendering uses TinyRenderer in a DIRECT client (works everywhere; EGL on llvmpipe crashed on our CI machines).
TinyRenderer's cost is linear in what the scene holds, so only the tiles the camera can see exist as bodies:
the tiles under the view wedge (field of view plus a margin, out to the far plane) around the UAV. A 400 m
world then costs per frame what a 100 m one does. Each tile is one merged, atlas-textured mesh; its visual shape
is built once and kept, so a tile coming back into view costs one `createMultiBody`.

The client is created lazily, inside the process that renders: pybullet clients do not survive pickling, so an
env can be built in one process and used in a worker.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from envs.worlds import World


@dataclass(frozen=True)
class Camera:
    """A pinhole camera; `fov` is the vertical field of view in degrees (pybullet's convention)."""

    width: int = 84
    height: int = 84
    fov: float = 90.0
    near: float = 0.1
    far: float = 25.0

    @property
    def horizontal_fov(self) -> float:
        half = math.radians(self.fov) / 2
        return math.degrees(2 * math.atan(math.tan(half) * self.width / self.height))


class Sim:
    """Camera rendering over a `World`, with scenery streamed around the UAV."""

    def __init__(self, world: World, camera: Camera) -> None:
        self.world = world
        self.camera = camera
        self._client: int | None = None
        self._pb = None
        self._shapes: dict[tuple[int, int], int] = {}  # tile -> visual shape id (kept for the client's life)
        self._bodies: dict[tuple[int, int], int] = {}  # tiles now in the scene -> body id
        self._mover_shapes: dict[tuple[int, int], int] = {}  # (group, mesh) -> visual shape id
        self._movers: dict[tuple[int, int], int] = {}  # (group, body) of moving bodies now in the scene -> body id
        self._texture = -1
        self._projection = None

    # --- client life ----------------------------------------------------------------------------------------
    @property
    def connected(self) -> bool:
        return self._client is not None

    def connect(self) -> None:
        if self._client is not None:
            return
        import pybullet

        self._pb = pybullet
        self._client = pybullet.connect(pybullet.DIRECT)
        # pybullet reads textures from files only; the file can go as soon as the texture is loaded.
        with tempfile.TemporaryDirectory(prefix="canopy-tex-") as tmp:
            path = os.path.join(tmp, "atlas.png")
            _write_png(path, self.world.atlas())
            self._texture = pybullet.loadTexture(path, physicsClientId=self._client)
        cam = self.camera
        self._projection = pybullet.computeProjectionMatrixFOV(cam.fov, cam.width / cam.height, cam.near, cam.far)

    def close(self) -> None:
        if self._client is not None:
            try:
                self._pb.disconnect(physicsClientId=self._client)
            except Exception:  # the server may already be gone at interpreter exit
                pass
        self._client = None
        self._shapes.clear()
        self._bodies.clear()
        self._mover_shapes.clear()
        self._movers.clear()

    def __del__(self) -> None:
        self.close()

    def __getstate__(self) -> dict:
        # A pickled Sim travels without its client; the copy connects on first use.
        state = self.__dict__.copy()
        state.update(_client=None, _pb=None, _shapes={}, _bodies={}, _mover_shapes={}, _movers={}, _texture=-1,
                     _projection=None)
        return state

    # --- scenery streaming ----------------------------------------------------------------------------------
    def visible_tiles(self, x: float, y: float, yaw: float) -> set[tuple[int, int]]:
        """Tiles under the camera's view wedge from (x, y) facing `yaw` (radians), plus the tiles around it."""
        ts = self.world.tile_size
        n = self.world.tiles_per_side
        half = math.radians(self.camera.horizontal_fov) / 2 + math.radians(10)
        angles = yaw + np.linspace(-half, half, max(3, int(math.degrees(2 * half) / 4)))
        dists = np.arange(0.0, self.camera.far + ts / 2, ts / 4)
        px = x + np.outer(np.cos(angles), dists)
        py = y + np.outer(np.sin(angles), dists)
        # The UAV's own neighbourhood: scenery just beside or behind it still casts into a wide lens.
        ox, oy = np.meshgrid(np.arange(-1, 2) * ts / 2, np.arange(-1, 2) * ts / 2)
        px = np.concatenate([px.ravel(), x + ox.ravel()])
        py = np.concatenate([py.ravel(), y + oy.ravel()])
        tx = np.floor(px / ts).astype(int)
        ty = np.floor(py / ts).astype(int)
        ok = (tx >= 0) & (tx < n) & (ty >= 0) & (ty < n)
        return set(zip(tx[ok].tolist(), ty[ok].tolist()))

    def _stream(self, x: float, y: float, yaw: float) -> None:
        pb, cid = self._pb, self._client
        wanted = self.visible_tiles(x, y, yaw)
        for tile in [t for t in self._bodies if t not in wanted]:
            pb.removeBody(self._bodies.pop(tile), physicsClientId=cid)
        for tile in wanted - self._bodies.keys():
            shape = self._shapes.get(tile)
            if shape is None:
                mesh = self.world.tile_mesh(*tile)
                shape = pb.createVisualShape(pb.GEOM_MESH, vertices=mesh.vertices.tolist(),
                                             indices=mesh.indices.tolist(), uvs=mesh.uvs.tolist(),
                                             normals=mesh.normals.tolist(), physicsClientId=cid)
                self._shapes[tile] = shape
            body = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=shape, physicsClientId=cid)
            pb.changeVisualShape(body, -1, textureUniqueId=self._texture, physicsClientId=cid)
            self._bodies[tile] = body

    @property
    def bodies_in_scene(self) -> int:
        return len(self._bodies)

    # --- camera ---------------------------------------------------------------------------------------------
    def view_matrix(self, x: float, y: float, z: float, yaw: float) -> list[float]:
        return self._pb.computeViewMatrix([x, y, z], [x + math.cos(yaw), y + math.sin(yaw), z], [0, 0, 1])

    # --- moving bodies (envs/worlds/movers.py) -------------------------------------------------------------
    def _place_movers(self, x: float, y: float, t: float) -> None:
        """Each moving body within reach of the camera, posed at world time `t`; far ones leave the scene (with
        a few metres' hysteresis, so that a body on the edge of the range is not created and removed each step)."""
        pb, cid = self._pb, self._client
        for g, group in enumerate(self.world.movers):
            if not len(group):
                continue
            pos, quat = group.poses(t)
            gap = np.hypot(pos[:, 0] - x, pos[:, 1] - y) - self.camera.far - group.reach
            for i in range(len(group)):
                body = self._movers.get((g, i))
                if gap[i] > (8.0 if body is not None else 1.0):
                    if body is not None:
                        pb.removeBody(self._movers.pop((g, i)), physicsClientId=cid)
                    continue
                if body is None:
                    key = (g, int(group.shape[i]))
                    if key not in self._mover_shapes:
                        mesh = group.meshes[key[1]]
                        self._mover_shapes[key] = pb.createVisualShape(
                            pb.GEOM_MESH, vertices=mesh.vertices.tolist(), indices=mesh.indices.tolist(),
                            uvs=mesh.uvs.tolist(), normals=mesh.normals.tolist(), physicsClientId=cid)
                    body = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=self._mover_shapes[key],
                                              physicsClientId=cid)
                    pb.changeVisualShape(body, -1, textureUniqueId=self._texture, physicsClientId=cid)
                    self._movers[(g, i)] = body
                pb.resetBasePositionAndOrientation(body, pos[i].tolist(), quat[i].tolist(), physicsClientId=cid)

    def render(self, x: float, y: float, z: float, yaw: float, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and metric depth (H, W) float32 from (x, y, z) facing `yaw`, level, at world
        time `t` (s), which poses the moving bodies."""
        self.connect()
        self._stream(x, y, yaw)
        if self.world.movers:
            self._place_movers(x, y, t)
        return self.capture(self.view_matrix(x, y, z, yaw))

    def capture(self, view: list[float]) -> tuple[np.ndarray, np.ndarray]:
        """A bare `getCameraImage` of the scene as it stands, with the world's lighting."""
        cam, light = self.camera, self.world.lighting
        _, _, rgba, depth, _ = self._pb.getCameraImage(
            cam.width, cam.height, view, self._projection, renderer=self._pb.ER_TINY_RENDERER,
            flags=self._pb.ER_NO_SEGMENTATION_MASK, lightDirection=light.direction, lightColor=light.colour,
            lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse, lightSpecularCoeff=light.specular,
            shadow=0, physicsClientId=self._client)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[..., :3].copy()
        z_buffer = np.asarray(depth, dtype=np.float32).reshape(cam.height, cam.width)
        # OpenGL depth buffer to metres; the empty sky reads as the far plane.
        metric = cam.far * cam.near / (cam.far - (cam.far - cam.near) * z_buffer)
        return rgb, metric.astype(np.float32)


def _write_png(path: str, rgb: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(rgb).save(path)
