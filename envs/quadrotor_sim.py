"""Multirotor mode's pybullet side: the quadrotor rigid body, the scenery's collision geometry, contacts, proximity
sensing and the on-board camera. With `envs/sim.py` (which it extends), the only module that talks to pybullet.

Physics runs at a fixed `physics_hz` (240 Hz by default). Each physics step reads the body's state, asks the
cascaded PID of `envs/multirotor.py` for four rotor thrusts, passes them through the rotor lag, and applies the
resulting force and torque (thrust, rotor moments, drag) at the centre of mass in the world frame; pybullet adds
gravity, integrates and resolves contacts. Forces are applied in the world frame on purpose: pybullet's
LINK_FRAME torque on a base is not reliable across versions.

Scenery collisions: one static body per tile holding a compound shape of the tile's solids
(`envs.worlds.colliders`), streamed around the UAV like the visual tiles are streamed around the camera. Collision
bodies carry a dummy visual shape far underground, because TinyRenderer draws the collision geometry of a body that
has no visual shape; the drone carries one too, so the on-board camera never sees its own airframe.

Moving obstacles (the savanna's animals) are kinematic: their pose is a function of the world clock, so they are
not pybullet bodies to collide with. Each physics step also asks whether an animal's occupancy cylinder (the one
proximity sensing reads, `envs.worlds.base.obstacle_near`, over the animals the leg can meet) comes within the
airframe's half-width of the body's centre at that instant; touching one is a contact as touching scenery is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.multirotor import Battery, CascadedPID, Leg, MultirotorConfig, RotorThrusts, body_wrench
from envs.sim import Camera, Sim
from envs.worlds import World
from envs.worlds.base import obstacle_near
from envs.worlds.colliders import BOX, CAPSULE, CYLINDER, SPHERE, TileColliders, max_overhang, tile_colliders

_PROBE_RADIUS = 1e-3  # the sensing query is a point (a 1 mm sphere)
_STREAM_MARGIN = 3.0  # m kept loaded around the UAV beyond the scenery's largest overhang (a leg plus sensing)


@dataclass(frozen=True)
class Flight:
    """What one simulated leg did."""

    duration: float  # simulated seconds
    arrived: bool  # ended within tolerance of the leg's end, slow enough (landed, for a landing)
    contacts: int  # new contacts with scenery or a moving obstacle during the leg
    depleted: bool  # the battery ran out during the leg


class QuadrotorSim(Sim):
    """A `Sim` whose UAV is a quadrotor body flying through solid scenery."""

    def __init__(self, world: World, camera: Camera, config: MultirotorConfig | None = None) -> None:
        super().__init__(world, camera)
        self.config = config or MultirotorConfig()
        self.params = self.config.quadrotor
        self.controller = CascadedPID(self.params, self.config.gains)
        self.rotors = RotorThrusts(self.params, self.config.dt)
        self.contacts = 0  # contact events with scenery and moving obstacles over the client's life
        self.clock = 0.0  # simulated seconds flown over the sim's life
        self.landed = True
        self._reset_ids()
        self._overhang = max_overhang(world.primitives)
        self._colliders: dict[tuple[int, int], TileColliders] = {}

    def _reset_ids(self) -> None:
        self._drone = -1
        self._ground = -1
        self._point = -1
        # tile -> its compound shapes (at most 16 solids each) with their bounds, kept for the client's life
        self._collision_shapes: dict[tuple[int, int], list[tuple[int, TileColliders]]] = {}
        self._solids: dict[tuple[int, int], list[int]] = {}  # tiles whose solids are in the scene -> body ids
        self._solid_bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # body id -> bounds
        self._touching = False

    # --- client life ----------------------------------------------------------------------------------------
    def connect(self) -> None:
        if self._client is not None:
            return
        super().connect()
        pb, cid = self._pb, self._client
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        pb.setTimeStep(self.config.dt, physicsClientId=cid)
        self._hidden = pb.createVisualShape(pb.GEOM_SPHERE, radius=1e-4, visualFramePosition=[0, 0, -100],
                                            physicsClientId=cid)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        self._ground = pb.createMultiBody(0, plane, self._hidden, physicsClientId=cid)
        self._point = pb.createCollisionShape(pb.GEOM_SPHERE, radius=_PROBE_RADIUS, physicsClientId=cid)
        box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(self.params.half_extents), physicsClientId=cid)
        self._drone = pb.createMultiBody(self.params.mass, box, self._hidden, basePosition=[0, 0, 0.5],
                                         physicsClientId=cid)
        pb.changeDynamics(self._drone, -1, localInertiaDiagonal=list(self.params.inertia), linearDamping=0.0,
                          angularDamping=0.0, lateralFriction=0.6, restitution=0.0, physicsClientId=cid)

    def close(self) -> None:
        super().close()
        self._reset_ids()

    def __getstate__(self) -> dict:
        state = super().__getstate__()
        state.update(_drone=-1, _ground=-1, _point=-1, _collision_shapes={}, _solids={}, _solid_bounds={},
                     _touching=False)
        return state

    # --- collision streaming --------------------------------------------------------------------------------
    def _tile_solids(self, tile: tuple[int, int]) -> TileColliders:
        if tile not in self._colliders:
            self._colliders[tile] = tile_colliders(self.world, *tile)
        return self._colliders[tile]

    def _tiles_near(self, x: float, y: float, reach: float) -> list[tuple[int, int]]:
        """Tiles holding a solid whose bounds come within `reach` (horizontally) of (x, y)."""
        ts, n = self.world.tile_size, self.world.tiles_per_side
        grow = reach + self._overhang
        t0x, t1x = max(0, int((x - grow) // ts)), min(n - 1, int((x + grow) // ts))
        t0y, t1y = max(0, int((y - grow) // ts)), min(n - 1, int((y + grow) // ts))
        out = []
        for tx in range(t0x, t1x + 1):
            for ty in range(t0y, t1y + 1):
                solids = self._tile_solids((tx, ty))
                if len(solids) and (solids.lower[0] - reach <= x <= solids.upper[0] + reach
                                    and solids.lower[1] - reach <= y <= solids.upper[1] + reach):
                    out.append((tx, ty))
        return out

    def _stream_solids(self, x: float, y: float, reach: float = _STREAM_MARGIN) -> None:
        """Collision bodies for every tile that could touch the UAV or its sensing within the next leg."""
        pb, cid = self._pb, self._client
        wanted = set(self._tiles_near(x, y, reach))
        for tile in [t for t in self._solids if t not in wanted]:
            for body in self._solids.pop(tile):
                del self._solid_bounds[body]
                pb.removeBody(body, physicsClientId=cid)
        kinds = {SPHERE: pb.GEOM_SPHERE, CYLINDER: pb.GEOM_CYLINDER, CAPSULE: pb.GEOM_CAPSULE, BOX: pb.GEOM_BOX}
        for tile in wanted - self._solids.keys():
            shapes = self._collision_shapes.get(tile)
            if shapes is None:
                shapes = []
                for s in self._tile_solids(tile).groups():
                    shape = pb.createCollisionShapeArray(
                        [kinds[k] for k in s.kinds], radii=s.radii.tolist(), lengths=s.lengths.tolist(),
                        halfExtents=s.half_extents.tolist(), collisionFramePositions=s.positions.tolist(),
                        collisionFrameOrientations=s.orientations.tolist(), physicsClientId=cid)
                    shapes.append((shape, s))
                self._collision_shapes[tile] = shapes
            bodies = []
            for shape, s in shapes:
                body = pb.createMultiBody(0, shape, self._hidden, physicsClientId=cid)
                self._solid_bounds[body] = (s.lower, s.upper)
                bodies.append(body)
            self._solids[tile] = bodies

    # --- sensing --------------------------------------------------------------------------------------------
    def obstacle_within(self, point, radius: float) -> bool:
        """Proximity sensing: does any scenery solid come closer than `radius` to `point` (world, m)?"""
        self.connect()
        x, y, z = (float(v) for v in point)
        pb, cid = self._pb, self._client
        limit = radius - _PROBE_RADIUS
        tiles = self._tiles_near(x, y, radius)
        if any(t not in self._solids for t in tiles):
            self._stream_solids(x, y, max(radius, _STREAM_MARGIN))
        for tile in tiles:
            for body in self._solids[tile]:
                lower, upper = self._solid_bounds[body]
                if not (lower[0] - radius <= x <= upper[0] + radius and lower[1] - radius <= y <= upper[1] + radius
                        and lower[2] - radius <= z <= upper[2] + radius):
                    continue
                hits = pb.getClosestPoints(body, -1, limit, collisionShapeB=self._point,
                                           collisionShapePositionB=[x, y, z], physicsClientId=cid)
                if any(h[8] < limit for h in hits):
                    return True
        return False

    # --- state ----------------------------------------------------------------------------------------------
    def position(self) -> np.ndarray:
        pos, _ = self._pb.getBasePositionAndOrientation(self._drone, physicsClientId=self._client)
        return np.array(pos)

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Position, body-to-world rotation (3 × 3), world velocity, body angular rates."""
        pb, cid = self._pb, self._client
        pos, quat = pb.getBasePositionAndOrientation(self._drone, physicsClientId=cid)
        vel, omega = pb.getBaseVelocity(self._drone, physicsClientId=cid)
        rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(pos), rot, np.array(vel), rot.T @ np.array(omega)

    def yaw(self) -> float:
        _, rot, _, _ = self.state()
        return math.atan2(rot[1, 0], rot[0, 0])

    @property
    def rest_height(self) -> float:
        """Height of the body's centre when it stands on the ground."""
        return self.params.half_extents[2]

    def spawn(self, x: float, y: float, yaw: float) -> None:
        """Put the quadrotor on the ground at (x, y) facing `yaw`, at rest, motors off."""
        self.connect()
        pb, cid = self._pb, self._client
        pb.resetBasePositionAndOrientation(self._drone, [x, y, self.rest_height + 1e-3],
                                           pb.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)
        pb.resetBaseVelocity(self._drone, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        self.controller.reset()
        self.rotors.stop()
        self.landed = True
        self._stream_solids(x, y)
        self._touching = self._obstacle_contact()

    def set_pose(self, position, roll: float = 0.0, pitch: float = 0.0, yaw: float = 0.0) -> None:
        """Teleport the body to `position` with the given attitude (radians), at rest."""
        self.connect()
        pb, cid = self._pb, self._client
        pb.resetBasePositionAndOrientation(self._drone, [float(v) for v in position],
                                           pb.getQuaternionFromEuler([roll, pitch, yaw]), physicsClientId=cid)
        pb.resetBaseVelocity(self._drone, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        self.landed = False
        self._stream_solids(float(position[0]), float(position[1]))

    def _contacts(self) -> tuple[bool, bool]:
        """(touching scenery, touching the ground) now."""
        scenery = ground = False
        for c in self._pb.getContactPoints(bodyA=self._drone, physicsClientId=self._client):
            if c[2] == self._ground:
                ground = True
            elif c[2] in self._solid_bounds:
                scenery = True
        return scenery, ground

    def _obstacle_contact(self) -> bool:
        return self._contacts()[0]

    # --- flight ---------------------------------------------------------------------------------------------
    def fly(self, leg: Leg, battery: Battery, landing: bool = False, stop_on_contact: bool = True,
            trace: list | None = None, clock: float = 0.0) -> Flight:
        """Track `leg` at the physics rate until the UAV settles at its end (lands, if `landing`), the flight
        times out (`flight_timeout` beyond the leg's duration), it touches scenery or an animal
        (`stop_on_contact`) or the battery runs out. `clock` is the world time at the leg's start (where the
        animals stand); `trace`, if given, receives the body's position after every physics step."""
        self.connect()
        cfg, params, ctrl, rotors = self.config, self.params, self.controller, self.rotors
        pb, cid, drone = self._pb, self._client, self._drone
        dt = cfg.dt
        self._stream_solids(*((leg.start[:2] + leg.end[:2]) / 2))
        tol2, settle2 = cfg.arrive_tolerance ** 2, cfg.settle_speed ** 2
        allocation = rotors.allocation
        frame = pb.WORLD_FRAME
        end = leg.end
        limit = leg.duration + cfg.flight_timeout
        t, new_contacts, arrived = 0.0, 0, False
        self.landed = False
        reach = float(max(params.half_extents[0], params.half_extents[1]))  # the airframe's half-width
        centre = (leg.start[:2] + leg.end[:2]) / 2
        span = float(np.linalg.norm(leg.end[:2] - leg.start[:2])) / 2 + reach + 1.0  # the leg, plus overshoot
        animals = [g.near(centre, span, clock, limit) for g in getattr(self.world, "movers", ()) if g.obstacle]
        animals = [g for g in animals if len(g)]
        while True:
            pos, quat = pb.getBasePositionAndOrientation(drone, physicsClientId=cid)
            vel, omega = pb.getBaseVelocity(drone, physicsClientId=cid)
            rot = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
            p, v = np.array(pos), np.array(vel)
            rates = rot.T @ np.array(omega)
            ref_p, ref_v, ref_a, ref_yaw = leg.sample(t)
            command = ctrl.rotor_thrusts(p, rot, v, rates, ref_p, ref_v, ref_a, ref_yaw, dt)
            thrusts = rotors.update(command)
            force, torque = body_wrench(rot, v, rates, thrusts, params, allocation)
            pb.applyExternalForce(drone, -1, force.tolist(), pos, frame, physicsClientId=cid)
            pb.applyExternalTorque(drone, -1, torque.tolist(), frame, physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            t += dt
            battery.drain(thrusts, dt)
            if trace is not None:
                trace.append(pb.getBasePositionAndOrientation(drone, physicsClientId=cid)[0])
            scenery, ground = self._contacts()
            if animals and not scenery:
                scenery = obstacle_near(animals, pb.getBasePositionAndOrientation(drone, physicsClientId=cid)[0],
                                        clock + t, reach)
            if scenery and not self._touching:
                self.contacts += 1
                new_contacts += 1
            self._touching = scenery
            if new_contacts and stop_on_contact:
                break
            if battery.depleted:
                break
            if t >= leg.duration:
                d, s2 = p - end, float(v @ v)
                if landing:
                    if ground and s2 < settle2:
                        arrived = True
                        break
                elif float(d @ d) < tol2 and s2 < settle2 and abs(_angle(self._yaw_of(rot) - leg.yaw1)) < 0.05:
                    arrived = True
                    break
            if t >= limit:
                break
        self.clock += t
        if landing and arrived:
            rotors.stop()
            ctrl.reset()
            self.landed = True
        return Flight(duration=t, arrived=arrived, contacts=new_contacts, depleted=battery.depleted)

    @staticmethod
    def _yaw_of(rot: np.ndarray) -> float:
        return math.atan2(rot[1, 0], rot[0, 0])

    # --- on-board camera ------------------------------------------------------------------------------------
    def render_onboard(self, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """RGB and metric depth from the camera on the body, where the body is: on a gimbal
        (`MultirotorConfig.gimbal`) it looks level along the body's heading; fixed to the body it looks along body
        +x with body +z up, so the airframe's attitude tilts the image. Moving bodies stand where they are at world
        time `t`."""
        self.connect()
        pos, rot, _, _ = self.state()
        yaw = self._yaw_of(rot)
        self._stream(float(pos[0]), float(pos[1]), yaw)
        if getattr(self.world, "movers", ()):
            self._place_movers(float(pos[0]), float(pos[1]), t)
        if self.config.gimbal:
            return self.capture(self.view_matrix(float(pos[0]), float(pos[1]), float(pos[2]), yaw))
        view = self._pb.computeViewMatrix(pos.tolist(), (pos + rot[:, 0]).tolist(), rot[:, 2].tolist())
        return self.capture(view)


def _angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
