"""The two ways the UAV gets from cell to cell, behind one interface: AirSim's two modes ("Learning Setting").

- `TeleportMover` (computer-vision mode): no physics; the UAV is put at each cell centre, level, at the flight
  altitude, and the proximity probe reads the world's blocked grid. Simulated time is nominal (a fixed time per
  step, `STEP_SECONDS` of envs/core.py).
- `QuadrotorMover` (multirotor mode): a quadrotor body flies every move under the cascaded PID, at a fixed physics
  rate, through solid scenery (`envs/quadrotor_sim.py`). A mission takes off from ŝ to the flight altitude, flies
  cell centre to cell centre, turns in place to each new decision map's heading and lands at ĝ. The probe is
  answered by the simulator's proximity sensing; contacts with scenery are counted; a battery (flight-time budget)
  can end a mission.

`NavigationCore` drives either through the same calls (each returns the simulated seconds it took, which advance
the world clock); the `Navigator` never knows which one answers its probe.
"""

from __future__ import annotations

import math

import numpy as np

from envs.config import EnvConfig
from envs.multirotor import Battery, Leg
from envs.navigation import Navigator, Outcome, StepResult
from envs.quadrotor_sim import Flight, QuadrotorSim
from envs.sim import Camera, Sim
from envs.worlds import World

HEADING_YAW = (0.0, math.pi / 2, math.pi, -math.pi / 2)
MOVED = (Outcome.VALID, Outcome.REVISIT, Outcome.REACHED)  # outcomes after which the UAV is in a new cell


def cell_centre(cell: np.ndarray, z: float) -> np.ndarray:
    return np.array([cell[0] + 0.5, cell[1] + 0.5, z], dtype=np.float64)


class TeleportMover:
    """Computer-vision mode: teleports and a level camera. Its proximity probe is `NavigationCore.probe` (the
    world's blocked grid); each step advances the clock by a fixed `step_seconds`."""

    def __init__(self, config: EnvConfig, world: World, camera: Camera, step_seconds: float = 1.0) -> None:
        self.config = config
        self.sim = Sim(world, camera)
        self.step_seconds = step_seconds
        self.sim_time = 0.0
        self.depleted = False

    def start_mission(self, start: np.ndarray, heading: int) -> float:
        """Begin a mission at ŝ; returns the simulated seconds it took (none: the UAV is put there)."""
        self.sim_time = 0.0
        return 0.0

    def new_decision_map(self, navigator: Navigator) -> float:
        return 0.0

    def after_step(self, navigator: Navigator, result: StepResult) -> float:
        """Simulated seconds of the step just taken by the navigator."""
        self.sim_time += self.step_seconds
        return self.step_seconds

    def render(self, navigator: Navigator, t: float) -> tuple[np.ndarray, np.ndarray]:
        x, y = navigator.position + 0.5
        return self.sim.render(float(x), float(y), self.config.altitude, HEADING_YAW[navigator.heading], t=t)

    def telemetry(self) -> dict[str, np.ndarray]:
        return telemetry(self.sim_time, 0, 1.0)

    def close(self) -> None:
        self.sim.close()


class QuadrotorMover:
    """Multirotor mode: every move is a simulated flight of the quadrotor."""

    def __init__(self, config: EnvConfig, world: World, camera: Camera) -> None:
        self.config = config
        self.flight = config.multirotor
        self.sim = QuadrotorSim(world, camera, self.flight)
        self.battery = Battery(self.flight.quadrotor, self.flight.flight_time_budget)
        self.sim_time = 0.0
        self._contacts_at_start = 0
        self.last_flight: Flight | None = None  # the latest leg, for inspection

    @property
    def depleted(self) -> bool:
        """The battery (flight-time budget) ran out in this mission."""
        return self.battery.depleted

    # --- sensing --------------------------------------------------------------------------------------------
    def probe(self, cell: np.ndarray, t: float = 0.0) -> bool:
        """Proximity sensing from the simulator: a scenery solid within `proximity` of the cell centre at the
        UAV's altitude ("Policy for obstacle avoidance"), or a moving obstacle there at world time `t`; off the
        world is blocked."""
        world, cfg = self.sim.world, self.config
        if not (0 <= int(cell[0]) < world.size and 0 <= int(cell[1]) < world.size):
            return True
        z = cfg.altitude if self.sim.landed else float(self.sim.position()[2])
        point = cell_centre(cell, z)
        if self.sim.obstacle_within(point, cfg.proximity):
            return True
        return bool(getattr(world, "movers", ())) and world.moving_obstacle_near(point, t, cfg.proximity)

    # --- flights --------------------------------------------------------------------------------------------
    def _fly(self, end: np.ndarray, yaw: float, speed: float | None = None, min_duration: float = 0.0,
             landing: bool = False) -> float:
        f = self.flight
        leg = Leg(self.sim.position(), end, speed or f.speed, f.acceleration, self.sim.yaw(), yaw,
                  math.radians(f.yaw_rate), min_duration)
        self.last_flight = self.sim.fly(leg, self.battery, landing=landing, clock=self.sim_time)
        self.sim_time += self.last_flight.duration
        return self.last_flight.duration

    def start_mission(self, start: np.ndarray, heading: int) -> float:
        """Spawn on the ground at ŝ facing `heading` and take off to the flight altitude; returns the simulated
        seconds it took."""
        self.sim_time = 0.0
        self.battery = Battery(self.flight.quadrotor, self.flight.flight_time_budget)
        yaw = HEADING_YAW[heading]
        self.sim.spawn(start[0] + 0.5, start[1] + 0.5, yaw)
        self._contacts_at_start = self.sim.contacts
        return self._fly(cell_centre(start, self.config.altitude), yaw, speed=self.flight.climb_speed)

    def new_decision_map(self, navigator: Navigator) -> float:
        """Turn in place to the new m̂'s heading (re-centring on the cell); returns the simulated seconds."""
        if self.depleted:
            return 0.0
        return self._fly(cell_centre(navigator.position, self.config.altitude), HEADING_YAW[navigator.heading])

    def after_step(self, navigator: Navigator, result: StepResult) -> float:
        """Fly the move the navigator accepted, or hover `decision_time` after a voided one, and land at ĝ when
        the mission is complete. Returns the simulated seconds of the step."""
        if self.depleted:
            return 0.0
        yaw = HEADING_YAW[navigator.heading]
        here = cell_centre(navigator.position, self.config.altitude)
        hover = 0.0 if result.outcome in MOVED else self.flight.decision_time
        elapsed = self._fly(here, yaw, min_duration=hover)
        if result.reached_goal and not self.depleted:
            ground = cell_centre(navigator.position, self.sim.rest_height - 0.05)
            elapsed += self._fly(ground, yaw, speed=self.flight.descent_speed, landing=True)
        return elapsed

    def render(self, navigator: Navigator, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.render_onboard(t)

    def telemetry(self) -> dict[str, np.ndarray]:
        return telemetry(self.sim_time, self.sim.contacts - self._contacts_at_start, self.battery.fraction)

    def close(self) -> None:
        self.sim.close()


def telemetry(sim_time: float, collisions: int, battery: float) -> dict[str, np.ndarray]:
    """The keys every observation carries, whatever the mode: mission time (s), scenery contacts, charge left."""
    return {"sim_time": np.array(sim_time, dtype=np.float32), "collisions": np.array(collisions, dtype=np.int64),
            "battery": np.array(battery, dtype=np.float32)}


def make_mover(config: EnvConfig, world: World, camera: Camera,
               step_seconds: float = 1.0) -> TeleportMover | QuadrotorMover:
    """The mover of `config.mode`; `step_seconds` is computer-vision mode's clock step."""
    if config.mode == "multirotor":
        return QuadrotorMover(config, world, camera)
    return TeleportMover(config, world, camera, step_seconds)
