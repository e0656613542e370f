"""Multirotor mode's maths: quadrotor parameters, rotor model, drag, cascaded PID, reference legs, battery.

Pure numpy, no pybullet: `envs/quadrotor_sim.py` owns the rigid body and steps it at `physics_hz`, calling this
module for the forces. The paper trains in AirSim's computer-vision mode and flies its missions in AirSim's
multirotor mode ("Learning Setting"); the default airframe is AirSim's generic quadrotor (1 kg, X layout, arm
0.2275 m, 4.18 N and 0.0556 N·m per rotor at 6 397 rpm), so the mission flights resemble the paper's.

The controller is a cascade in the manner of gym-pybullet-drones' `DSLPIDControl` (Panerati et al., 2021, after
the Crazyflie's "Mellinger" PID): a position PID with feed-forward of the reference's velocity and acceleration
gives the desired thrust vector; its direction and the commanded yaw give the desired attitude; an attitude PID on
the SO(3) error (Lee, Leok and McClamroch, 2010) gives body torques; a mixer turns thrust and torques into four
rotor thrusts. Unlike DSLPIDControl, which outputs Crazyflie PWM, everything is in SI units and the PID gains
are derived from natural frequencies and damping ratios, so they stay sensible when mass or inertia change.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from envs.checks import check_int, check_number, is_number

GRAVITY = 9.81
AIR_DENSITY = 1.225


@dataclass(frozen=True)
class QuadrotorParams:
    """The airframe: a rigid body with four rotors in X layout (rotor k at angle 45° + 90° k from body +x)."""

    mass: float = 1.0  # kg
    inertia: tuple[float, float, float] = (0.0066, 0.0079, 0.0143)  # kg m², principal, body frame
    arm: float = 0.2275  # m, body centre to rotor hub
    max_thrust: float = 4.179  # N per rotor
    yaw_moment: float = 0.0133  # m: reaction torque per newton of thrust (k_m / k_f)
    motor_time_constant: float = 0.005  # s, first-order lag from commanded to delivered thrust
    linear_drag: float = 0.1  # N per m/s (rotor-induced drag)
    quadratic_drag: float = 0.03  # N per (m/s)² (body drag: ½ ρ C_d A)
    angular_drag: float = 2e-3  # N m per rad/s
    rotor_radius: float = 0.1143  # m (9 in propellers), for induced power
    figure_of_merit: float = 0.65  # rotor efficiency against ideal momentum theory
    avionics_power: float = 5.0  # W drawn besides the rotors
    half_extents: tuple[float, float, float] = (0.28, 0.28, 0.05)  # m, collision box (covers the rotor discs)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(_positive_number(v) for v in values):
                raise ValueError(f"quadrotor {f.name} must be positive; got {value!r}")
        if 4 * self.max_thrust <= self.mass * GRAVITY * 1.2:
            raise ValueError(f"quadrotor max_thrust {self.max_thrust} N per rotor cannot lift {self.mass} kg "
                             "with a 20% margin")

    @property
    def hover_thrust(self) -> float:
        return self.mass * GRAVITY / 4

    def rotor_positions(self) -> np.ndarray:
        """(4, 2) rotor hubs (x, y) in the body frame."""
        angle = np.radians(45.0 + 90.0 * np.arange(4))
        return self.arm * np.stack([np.cos(angle), np.sin(angle)], 1)

    def allocation(self) -> np.ndarray:
        """A (4 × 4): [total thrust, roll, pitch, yaw torque] = A @ rotor thrusts.

        Diagonal rotors spin the same way; rotor 0 (front left) spins clockwise seen from above, so its reaction
        torque on the body is +z.
        """
        xy = self.rotor_positions()
        spin = np.array([1.0, -1.0, 1.0, -1.0])
        return np.stack([np.ones(4), xy[:, 1], -xy[:, 0], spin * self.yaw_moment])

    def hover_power(self) -> float:
        """Electrical power (W) to hover: ideal induced power T^1.5 / sqrt(2 ρ A) per rotor over the figure of
        merit, plus the avionics."""
        return float(4 * rotor_power(self.hover_thrust, self) + self.avionics_power)


def rotor_power(thrust: float | np.ndarray, params: QuadrotorParams) -> float | np.ndarray:
    disc = math.pi * params.rotor_radius ** 2
    return np.maximum(thrust, 0.0) ** 1.5 / math.sqrt(2 * AIR_DENSITY * disc) / params.figure_of_merit



@dataclass(frozen=True)
class ControllerGains:
    """The cascade's bandwidths. PID gains follow as K_p = m ω², K_d = 2 ζ m ω (position, per axis) and
    K_p = J ω², K_d = 2 ζ J ω (attitude, per body axis); integral gains are K_p / `*_integral_time`."""

    position_frequency: tuple[float, float, float] = (2.5, 2.5, 4.0)  # rad/s, x, y, z
    position_damping: float = 1.0
    position_integral_time: float = 4.0  # s
    attitude_frequency: tuple[float, float, float] = (25.0, 25.0, 6.0)  # rad/s, roll, pitch, yaw
    attitude_damping: float = 0.9
    attitude_integral_time: float = 2.0  # s
    max_tilt: float = 30.0  # degrees: the position loop never asks for more

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(_positive_number(v) for v in values):
                raise ValueError(f"controller {f.name} must be positive; got {value!r}")
        if not self.max_tilt < 80:
            raise ValueError(f"controller max_tilt must be below 80 degrees; got {self.max_tilt!r}")


@dataclass(frozen=True)
class MultirotorConfig:
    """Everything multirotor mode adds to `EnvConfig` (`EnvConfig.multirotor`)."""

    physics_hz: int = 240  # fixed physics and control rate
    speed: float = 1.0  # m/s, cruise between cell centres (the paper flies at 1 m/s)
    acceleration: float = 2.0  # m/s², of the reference's trapezoidal speed profile
    climb_speed: float = 1.0  # m/s, take-off
    descent_speed: float = 0.5  # m/s, landing
    yaw_rate: float = 90.0  # degrees/s, turning to a new heading
    arrive_tolerance: float = 0.1  # m: a cell centre is reached within this distance ...
    settle_speed: float = 0.2  # m/s: ... and below this speed
    flight_timeout: float = 10.0  # s after the reference ends: a leg that has not arrived by then ends anyway
    decision_time: float = 0.1  # s of hover simulated for a voided move (the UAV waits for the next action)
    flight_time_budget: float | None = None  # battery capacity as seconds of hover; None: unlimited
    gimbal: bool = True  # the camera held level (roll and pitch stabilised, as on a camera gimbal); false: fixed
    # to the body, so the frame tilts with the airframe (~11.5° at each capture, the end of the leg's braking),
    # which the occupancy head, trained on level frames, misreads (docs/results.md, "Why Test I flew below")
    quadrotor: QuadrotorParams = field(default_factory=QuadrotorParams)
    gains: ControllerGains = field(default_factory=ControllerGains)

    def __post_init__(self) -> None:
        check_int("multirotor physics_hz", self.physics_hz, 50)
        for name in ("speed", "acceleration", "climb_speed", "descent_speed", "yaw_rate", "arrive_tolerance",
                     "settle_speed", "flight_timeout"):
            check_number(f"multirotor {name}", getattr(self, name), positive=True)
        check_number("multirotor decision_time", self.decision_time, 0)
        if self.flight_time_budget is not None and not _positive_number(self.flight_time_budget):
            raise ValueError(f"multirotor flight_time_budget must be a positive number or None; "
                             f"got {self.flight_time_budget!r}")
        if not isinstance(self.quadrotor, QuadrotorParams) or not isinstance(self.gains, ControllerGains):
            raise ValueError("multirotor quadrotor and gains must be QuadrotorParams and ControllerGains")

    @property
    def dt(self) -> float:
        return 1.0 / self.physics_hz

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> MultirotorConfig:
        """From a plain mapping (a hydra node); unknown keys fail with the allowed ones named."""
        values = dict(values)
        for key, kind in (("quadrotor", QuadrotorParams), ("gains", ControllerGains)):
            if isinstance(values.get(key), dict):
                values[key] = _build(kind, values[key], f"multirotor.{key}")
        return _build(cls, values, "multirotor")


def _build(cls, values: dict, where: str):
    allowed = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - allowed)
    if unknown:
        raise ValueError(f"unknown {where} option(s) {', '.join(unknown)}; allowed: {', '.join(sorted(allowed))}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def _positive_number(value) -> bool:
    return is_number(value) and value > 0


# --- reference legs --------------------------------------------------------------------------------------------
def wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Leg:
    """A straight reference from `start` to `end` with a trapezoidal speed profile, and yaw turning at a fixed
    rate from `yaw0` to `yaw1` (the shorter way). `sample(t)` gives position, velocity, acceleration and yaw."""

    def __init__(self, start, end, speed: float, acceleration: float, yaw0: float, yaw1: float,
                 yaw_rate: float, min_duration: float = 0.0) -> None:
        self.start = np.asarray(start, dtype=np.float64)
        self.end = np.asarray(end, dtype=np.float64)
        delta = self.end - self.start
        self.length = float(np.linalg.norm(delta))
        self.direction = delta / self.length if self.length > 0 else np.zeros(3)
        self.acceleration = acceleration
        if self.length * acceleration >= speed * speed:  # reaches cruise speed
            self.ramp = speed / acceleration
            self.cruise = (self.length - speed * self.ramp) / speed
            self.peak = speed
        else:  # triangular profile
            self.ramp = math.sqrt(self.length / acceleration)
            self.cruise = 0.0
            self.peak = acceleration * self.ramp
        self.travel = 2 * self.ramp + self.cruise
        self.yaw0 = yaw0
        self.turn = wrap_angle(yaw1 - yaw0)
        self.yaw_rate = math.copysign(yaw_rate, self.turn) if self.turn else 0.0
        turn_time = abs(self.turn) / yaw_rate
        self.duration = max(self.travel, turn_time, min_duration)
        self.yaw1 = yaw0 + self.turn

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        a, ramp, peak = self.acceleration, self.ramp, self.peak
        if t <= 0:
            s, v, acc = 0.0, 0.0, 0.0
        elif t < ramp:
            s, v, acc = 0.5 * a * t * t, a * t, a
        elif t < ramp + self.cruise:
            s, v, acc = 0.5 * peak * ramp + peak * (t - ramp), peak, 0.0
        elif t < self.travel:
            r = self.travel - t
            s, v, acc = self.length - 0.5 * a * r * r, a * r, -a
        else:
            s, v, acc = self.length, 0.0, 0.0
        yaw = self.yaw1 if self.yaw_rate == 0 or t * self.yaw_rate / self.turn >= 1 else self.yaw0 + self.yaw_rate * t
        d = self.direction
        return self.start + s * d, v * d, acc * d, yaw


# --- controller -------------------------------------------------------------------------------------------------
class CascadedPID:
    """Position PID → desired thrust vector and attitude → attitude PID on SO(3) → mixer → rotor thrusts.

    In the manner of gym-pybullet-drones' DSLPIDControl (`computeControl`: `_dslPIDPositionControl` then
    `_dslPIDAttitudeControl`), with SI outputs (N per rotor) instead of Crazyflie PWM.
    """

    def __init__(self, params: QuadrotorParams, gains: ControllerGains) -> None:
        self.params = params
        m = params.mass
        w = np.asarray(gains.position_frequency)
        self.kp = m * w * w
        self.kd = 2 * gains.position_damping * m * w
        self.ki = self.kp / gains.position_integral_time
        inertia = np.asarray(params.inertia)
        w = np.asarray(gains.attitude_frequency)
        self.kr = inertia * w * w
        self.kw = 2 * gains.attitude_damping * inertia * w
        self.kri = self.kr / gains.attitude_integral_time
        self.tan_tilt = math.tan(math.radians(gains.max_tilt))
        self.weight = np.array([0.0, 0.0, m * GRAVITY])
        self.mix = np.linalg.inv(params.allocation())
        self.inertia = inertia
        self.reset()

    def reset(self) -> None:
        self.position_integral = np.zeros(3)
        self.attitude_integral = np.zeros(3)

    def thrust_vector(self, position, velocity, ref_position, ref_velocity, ref_acceleration,
                      dt: float) -> np.ndarray:
        """The position loop: desired force (world frame, N), tilt-limited."""
        error = ref_position - position
        self.position_integral = np.minimum(np.maximum(self.position_integral + error * dt, -1.0), 1.0)
        force = (self.kp * error + self.ki * self.position_integral + self.kd * (ref_velocity - velocity)
                 + self.params.mass * ref_acceleration + self.weight)
        fx, fy, fz = force.tolist()
        fz = max(fz, 0.1 * self.weight[2])
        horizontal = math.hypot(fx, fy)
        limit = self.tan_tilt * fz
        scale = limit / horizontal if horizontal > limit else 1.0
        return np.array([fx * scale, fy * scale, fz])

    def rotor_thrusts(self, position, rotation, velocity, body_rates, ref_position, ref_velocity,
                      ref_acceleration, ref_yaw: float, dt: float) -> np.ndarray:
        """Four rotor thrusts (N) from the state (world position and velocity, body-to-world `rotation`, body
        angular rates) and the reference."""
        force = self.thrust_vector(position, velocity, ref_position, ref_velocity, ref_acceleration, dt)
        thrust = max(0.0, float(force @ rotation[:, 2]))
        # Desired attitude R_d = [x_d y_d z_d]: z_d along the force, x_d toward the commanded yaw.
        z_axis = force / math.sqrt(float(force @ force))
        y_axis = cross(z_axis, np.array([math.cos(ref_yaw), math.sin(ref_yaw), 0.0]))
        y_axis /= math.sqrt(float(y_axis @ y_axis))
        desired_t = np.array([cross(y_axis, z_axis), y_axis, z_axis])  # R_dᵀ: its rows are R_d's columns
        # Attitude error on SO(3): e_R = ½ vee(R_dᵀ R − Rᵀ R_d); rates are tracked to zero.
        e = desired_t @ rotation
        e_rot = 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
        self.attitude_integral = np.minimum(np.maximum(self.attitude_integral - e_rot * dt, -0.5), 0.5)
        torque = (self.kri * self.attitude_integral - self.kr * e_rot - self.kw * body_rates
                  + cross(body_rates, self.inertia * body_rates))
        wrench = np.array([thrust, *torque.tolist()])
        return np.minimum(np.maximum(self.mix @ wrench, 0.0), self.params.max_thrust)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (`np.cross` costs ten times more on vectors this small)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


# --- rotors, drag, battery ----------------------------------------------------------------------------------------
class RotorThrusts:
    """Delivered rotor thrusts: a first-order lag behind the command, clipped to [0, max_thrust]."""

    def __init__(self, params: QuadrotorParams, dt: float) -> None:
        self.params = params
        self.alpha = 1.0 - math.exp(-dt / params.motor_time_constant)
        self.allocation = params.allocation()
        self.thrusts = np.zeros(4)

    def update(self, command: np.ndarray) -> np.ndarray:
        self.thrusts = self.thrusts + self.alpha * (command - self.thrusts)
        return self.thrusts

    def stop(self) -> None:
        self.thrusts = np.zeros(4)


def body_wrench(rotation: np.ndarray, velocity: np.ndarray, body_rates: np.ndarray, thrusts: np.ndarray,
                params: QuadrotorParams, allocation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque on the body in the world frame (gravity excluded): rotor thrust along body z, rotor
    torques, linear + quadratic translational drag and linear rotational drag."""
    wrench = allocation @ thrusts
    speed = math.sqrt(float(velocity @ velocity))
    force = rotation[:, 2] * wrench[0] - (params.linear_drag + params.quadratic_drag * speed) * velocity
    torque = rotation @ (wrench[1:] - params.angular_drag * body_rates)
    return force, torque


class Battery:
    """A flight-time budget: capacity = hover power × `budget` seconds, drained by the rotors' induced power
    (momentum theory) plus avionics, so hovering empties it in exactly `budget` s and manoeuvring faster.
    `budget=None` never runs out."""

    def __init__(self, params: QuadrotorParams, budget: float | None) -> None:
        self.params = params
        self.capacity = None if budget is None else params.hover_power() * budget  # J
        self._rotor_k = float(rotor_power(1.0, params))  # W per N^1.5
        self.used = 0.0

    def drain(self, thrusts: np.ndarray, dt: float) -> None:
        self.used += (self._rotor_k * float((thrusts ** 1.5).sum()) + self.params.avionics_power) * dt

    @property
    def fraction(self) -> float:
        """Charge left in [0, 1]."""
        return 1.0 if self.capacity is None else max(0.0, 1.0 - self.used / self.capacity)

    @property
    def depleted(self) -> bool:
        return self.capacity is not None and self.used >= self.capacity
