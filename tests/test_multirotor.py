"""Multirotor mode: reference legs and mixer by hand, the controller in flight, collisions, sensing, the camera."""

import math

import numpy as np
import pytest

from envs.multirotor import (
    GRAVITY,
    Battery,
    CascadedPID,
    ControllerGains,
    Leg,
    MultirotorConfig,
    QuadrotorParams,
)
from envs.quadrotor_sim import QuadrotorSim
from envs.sim import Camera
from envs.worlds import Lighting, Primitives, World, make_world
from envs.worlds.colliders import tile_colliders

ALT = 1.2
DEFAULT = MultirotorConfig()


def hand_world(prisms=(), size=32) -> World:
    """An empty 32 m plot; `prisms` are trunks (x, y, radius) from the ground to 10 m."""
    rows = np.array([[x, y, r, 0.0, 10.0, 0] for x, y, r in prisms], dtype=float).reshape(-1, 6)
    palette = np.tile(np.array([[90, 70, 50]], dtype=np.uint8), (8, 1))
    return World(domain="forest", seed=0, size=size, primitives=Primitives(prisms=rows),
                 lighting=Lighting((0.3, 0.3, 0.9), (1, 1, 1), 0.6, 0.4, 0.05), palette=palette,
                 ground=np.full((8, 8, 3), 100, dtype=np.uint8))


def flight_leg(start, end, cfg=DEFAULT, yaw0=0.0, yaw1=0.0, speed=None):
    return Leg(start, end, speed or cfg.speed, cfg.acceleration, yaw0, yaw1, math.radians(cfg.yaw_rate))


def airborne(world, x, y, cfg=DEFAULT):
    """A sim whose quadrotor has taken off at (x, y) to the flight altitude."""
    sim = QuadrotorSim(world, Camera(32, 32, 90.0, 0.1, 15.0), cfg)
    sim.spawn(x, y, 0.0)
    battery = Battery(cfg.quadrotor, None)
    flight = sim.fly(flight_leg([x, y, sim.rest_height], [x, y, ALT], speed=cfg.climb_speed), battery)
    assert flight.arrived and flight.contacts == 0
    return sim, battery


def test_leg_profile_by_hand():
    # 1 m at 1 m/s with 2 m/s²: 0.5 s ramp (0.25 m), 0.5 s cruise (0.5 m), 0.5 s ramp down.
    leg = Leg([0, 0, 1], [1, 0, 1], 1.0, 2.0, 0.0, 0.0, math.pi / 2)
    assert leg.duration == pytest.approx(1.5)
    p, v, a, _ = leg.sample(0.25)
    assert p[0] == pytest.approx(0.0625) and v[0] == pytest.approx(0.5) and a[0] == pytest.approx(2.0)
    p, v, a, _ = leg.sample(0.75)
    assert p[0] == pytest.approx(0.5) and v[0] == pytest.approx(1.0) and a[0] == 0.0
    p, v, _, _ = leg.sample(1.25)
    assert p[0] == pytest.approx(1 - 0.0625) and v[0] == pytest.approx(0.5)
    assert leg.sample(9.0)[0].tolist() == [1.0, 0.0, 1.0]
    # 0.25 m is too short to reach 1 m/s: a triangle with sqrt(0.125) s each way.
    short = Leg([0, 0, 0], [0, 0.25, 0], 1.0, 2.0, 0.0, 0.0, 1.0)
    assert short.duration == pytest.approx(2 * math.sqrt(0.125))
    # A quarter turn at 90°/s takes 1 s; yaw goes the shorter way round (3π/2 is -π/2).
    turn = Leg([0, 0, 1], [0, 0, 1], 1.0, 2.0, 0.0, 1.5 * math.pi, math.pi / 2)
    assert turn.duration == pytest.approx(1.0) and turn.sample(0.5)[3] == pytest.approx(-math.pi / 4)


def test_mixer_and_hover_command():
    params = QuadrotorParams()
    ctrl = CascadedPID(params, ControllerGains())
    # Rotor k at 45° + 90° k: the allocation maps equal thrusts to pure lift, no torque.
    wrench = params.allocation() @ np.full(4, 2.0)
    assert wrench.tolist() == pytest.approx([8.0, 0.0, 0.0, 0.0])
    # At rest on the reference, level, the command is m g / 4 on each rotor.
    p = np.array([1.0, 2.0, ALT])
    f = ctrl.rotor_thrusts(p, np.eye(3), np.zeros(3), np.zeros(3), p, np.zeros(3), np.zeros(3), 0.0, 1 / 240)
    assert f == pytest.approx(np.full(4, params.mass * GRAVITY / 4))
    # Gains from bandwidths: K_p = m ω² = 1 · 2.5² on x, K_d = 2 ζ m ω = 5.
    assert ctrl.kp[0] == pytest.approx(6.25) and ctrl.kd[0] == pytest.approx(5.0)


def test_battery_is_a_flight_time_budget():
    params = QuadrotorParams()
    battery = Battery(params, budget=100.0)
    hover = np.full(4, params.hover_thrust)
    for _ in range(99 * 240):
        battery.drain(hover, 1 / 240)
    assert battery.fraction == pytest.approx(0.01, abs=1e-6) and not battery.depleted
    for _ in range(241):
        battery.drain(hover, 1 / 240)
    assert battery.depleted and battery.fraction == 0.0
    assert Battery(params, None).fraction == 1.0


def test_controller_reaches_the_commanded_cell_and_holds_altitude():
    cfg = MultirotorConfig()
    sim, battery = airborne(hand_world(), 4.5, 4.5, cfg)
    trace = []
    # Two cells east, then one north, then a quarter turn to face north: cell centres at the flight altitude.
    # Each leg's reference lasts 2.5 s, 1.5 s (trapezoids at 1 m/s, 2 m/s²) and 1 s (90°/s); settling adds little.
    legs = (([6.5, 4.5, ALT], 0.0, 2.5), ([6.5, 5.5, ALT], 0.0, 1.5), ([6.5, 5.5, ALT], math.pi / 2, 1.0))
    for end, yaw, reference in legs:
        flight = sim.fly(flight_leg(sim.position(), end, cfg, sim.yaw(), yaw), battery, trace=trace)
        assert flight.arrived and flight.contacts == 0
        assert np.linalg.norm(sim.position() - end) < cfg.arrive_tolerance
        assert reference <= flight.duration < reference + 0.5
    assert sim.yaw() == pytest.approx(math.pi / 2, abs=0.05)
    z = np.array(trace)[:, 2]
    assert np.abs(z - ALT).max() < 0.05  # altitude held within 5 cm while flying and turning
    sim.close()


def test_flying_into_a_trunk_counts_one_collision():
    cfg = MultirotorConfig()
    sim, battery = airborne(hand_world(prisms=[(8.5, 4.5, 0.3)]), 6.5, 4.5, cfg)
    assert sim.contacts == 0
    flight = sim.fly(flight_leg(sim.position(), [10.5, 4.5, ALT], cfg), battery)
    assert flight.contacts == 1 and sim.contacts == 1 and not flight.arrived
    assert sim.position()[0] < 8.5 - 0.3  # stopped by the trunk, on its near side
    # Backing off and resting clear of it adds nothing.
    back = sim.fly(flight_leg(sim.position(), [6.5, 4.5, ALT], cfg), battery)
    assert back.arrived and sim.contacts == 1
    sim.close()


def test_flying_into_an_animal_counts_a_collision_where_it_stands_at_the_world_clock():
    from dataclasses import replace

    from envs.worlds.mesh import Mesh
    from envs.worlds.movers import PathWalkers

    # One animal (a 0.3 m cylinder up to 2 m) walking north at 1 m/s along x = 8.5 from y = -10 (and back): at
    # world time 13 + t it is at y = 3 + t. The UAV crosses x = 8.5 - 0.3 - 0.28 (its half-width) ~1.7 s into the
    # leg: at clock 13 the animal is there (y ~ 4.7), at clock 0 it is 13 m south.
    empty = Mesh(np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 3)))
    animal = PathWalkers(meshes=(empty,), shape=np.array([0]), paths=np.array([[[8.5, -10.0], [8.5, 30.0]]]),
                         offset=np.array([0.0]), speed=np.array([1.0]), radius=np.array([0.3]),
                         height=np.array([2.0]))
    world = replace(hand_world(), movers=(animal,))
    cfg = MultirotorConfig()
    for clock, hits in ((13.0, 1), (0.0, 0)):
        sim, battery = airborne(world, 6.5, 4.5, cfg)
        flight = sim.fly(flight_leg(sim.position(), [10.5, 4.5, ALT], cfg), battery, clock=clock)
        assert flight.contacts == hits and flight.arrived == (not hits), clock
        if hits:
            assert sim.position()[0] < 8.5  # stopped on the animal's near side
        sim.close()


def test_proximity_sensing_matches_the_blocked_grid():
    world = make_world("forest", 3, 40)
    sim = QuadrotorSim(world, Camera(32, 32, 90.0, 0.1, 15.0))
    grid = world.blocked_cells(ALT, 1.0)
    sensed = np.array([[sim.obstacle_within((x + 0.5, y + 0.5, ALT), 1.0) for y in range(40)] for x in range(40)])
    assert grid.any() and (sensed == grid).all()
    sim.close()


def test_colliders_are_the_blocked_grid_occupancy():
    world = hand_world(prisms=[(3.0, 3.0, 0.25), (20.0, 3.0, 0.4)])
    left = tile_colliders(world, 0, 0)
    assert left.kinds == ["cylinder"] and left.radii.tolist() == [0.25] and left.lengths.tolist() == [10.0]
    assert left.positions.tolist() == [[3.0, 3.0, 5.0]]
    assert len(tile_colliders(world, 1, 0)) == 1 and len(tile_colliders(world, 1, 1)) == 0
    # pybullet caps compound shapes at 16 children: larger tiles split into compact groups.
    dense = make_world("forest", 0, 32)
    solids = tile_colliders(dense, 0, 0)
    groups = solids.groups()
    assert sum(len(g) for g in groups) == len(solids) and all(len(g) <= 16 for g in groups)


def test_the_camera_rides_on_the_body_level_on_its_gimbal_and_tilting_without_it():
    world = make_world("forest", 1, 48)
    free = np.argwhere(~world.blocked_cells(ALT, 1.0)[16:32, 16:32])[0] + 16
    x, y = free + 0.5
    frames = {}
    for gimbal in (True, False):
        sim = QuadrotorSim(world, Camera(48, 48, 90.0, 0.1, 15.0), MultirotorConfig(gimbal=gimbal))
        sim.set_pose([x, y, ALT], yaw=math.pi / 2)
        level, _ = sim.render_onboard()
        reference, _ = sim.render(x, y, ALT, math.pi / 2)  # computer-vision mode's level camera
        assert np.array_equal(level, reference)
        sim.set_pose([x, y, ALT], roll=math.radians(20), pitch=math.radians(-10), yaw=math.pi / 2)
        frames[gimbal], _ = sim.render_onboard()
        sim.close()
    # On the gimbal a 20° roll and a 10° pitch leave the frame as the level camera's; fixed to the body they tilt it.
    assert np.array_equal(frames[True], reference)
    assert np.abs(frames[False].astype(int) - reference.astype(int)).mean() > 5


@pytest.mark.parametrize("values, message", [
    ({"speed": 0}, r"multirotor speed must be a positive number; got 0"),
    ({"physics_hz": 240.0}, r"multirotor physics_hz must be an int >= 50; got 240.0"),
    ({"flight_time_budget": -1}, r"multirotor flight_time_budget must be a positive number or None"),
    ({"quadrotor": {"mass": 2.0}}, r"cannot lift 2.0 kg"),
    ({"gains": {"max_tilt": 85}}, r"max_tilt must be below 80 degrees"),
    ({"rotor": 4}, r"unknown multirotor option\(s\) rotor; allowed: "),
])
def test_bad_multirotor_config_fails_with_one_clear_line(values, message):
    with pytest.raises(ValueError, match=message) as err:
        MultirotorConfig.from_dict(values)
    assert "\n" not in str(err.value)
