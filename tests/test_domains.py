"""Unseen domains: each builds, renders, passes TorchRL's checker, crops stably and is navigable; animals move,
are seen, and block a cell only while they are within 1 m of it; rotors turn; meshes wind outward."""

import numpy as np
import pytest
from scipy import ndimage
from torchrl.envs.utils import check_env_specs

import envs
from envs import EnvConfig, ForestEnv, NavigationCore, Navigator, SearchArea
from envs.core import STEP_SECONDS
from envs.worlds import mesh as meshes
from envs.worlds.movers import PathWalkers, Rotors, rotor_mesh, transform_faces

SMALL = dict(mission_distance=30.0, view_distance=15.0)


@pytest.mark.parametrize("domain", ["plain", "savanna"])
def test_domain_builds_renders_and_passes_check_env_specs(domain):
    env = ForestEnv(domain=domain, **SMALL)
    check_env_specs(env, seed=0)
    td = env.reset()
    pixels = td["pixels"].numpy().reshape(-1, 3)
    assert env.core.world.domain == domain
    assert pixels.std(0).min() > 10, "a flat picture"
    assert len(np.unique(pixels, axis=0)) > 50, "too few colours for a rendered scene"
    assert (td["depth"].numpy() < 15.0 - 1e-3).mean() > 0.3  # ground and scenery, not only sky
    env.close()


@pytest.mark.parametrize("domain", envs.DOMAINS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_missions_start_and_goal_are_joined_by_free_cells(domain, seed):
    core = NavigationCore(EnvConfig(domain=domain, seed=seed, random_start=False))  # the 100 m mission
    core._new_mission()
    nav = core.navigator
    a = nav.area
    free = ~core.blocked[a.x0:a.x1 + 1, a.y0:a.y1 + 1]  # moves must stay inside T_sa
    labels, _ = ndimage.label(free)  # 4-connected by default
    start, goal = nav.start - (a.x0, a.y0), nav.goal - (a.x0, a.y0)
    assert labels[tuple(start)] > 0 and labels[tuple(start)] == labels[tuple(goal)]
    assert 0.5 * nav.area.area < free.sum()  # and most of T_sa is open


@pytest.mark.parametrize("domain", ["plain", "savanna"])
def test_domains_are_deterministic_and_crop_stable(domain):
    small, again = envs.make_world(domain, 3, 80), envs.make_world(domain, 3, 80)
    large = envs.make_world(domain, 3, 200)
    assert np.array_equal(small.blocked_cells(1.2, 1.0), again.blocked_cells(1.2, 1.0))
    np.testing.assert_array_equal(small.tile_mesh(1, 2).vertices, again.tile_mesh(1, 2).vertices)
    assert np.array_equal(small.blocked_cells(1.2, 1.0)[:60, :60], large.blocked_cells(1.2, 1.0)[:60, :60])
    assert small.primitives.count() > 0 and small.decor.count() > 0

    def decor_in(world, kind):
        arr = getattr(world.decor, kind)
        xy = world.decor.anchors(kind)
        return arr[(xy < 60).all(1)]

    for kind in ("walls", "tufts"):
        np.testing.assert_array_equal(decor_in(small, kind), decor_in(large, kind))

    # Moving bodies seen inside [0, 64)² (loops reach < 13 m from their centre, which lies in the small world)
    # are the same bodies in the same places in both worlds.
    def movers_in(world, t):
        rows = []
        for group in world.movers:
            pos, quat = group.poses(t)
            inside = (pos[:, :2] < 64).all(1)
            rows.append(np.column_stack([pos, quat])[inside])
        out = np.concatenate(rows)
        return out[np.lexsort(out.T[::-1])]

    seen = 0
    for t in (0.0, 17.0, 60.0, 123.0):
        np.testing.assert_allclose(movers_in(small, t), movers_in(large, t))
        seen += len(movers_in(small, t))
    assert seen > 0


def _walkers(world) -> PathWalkers:
    (group,) = [g for g in world.movers if isinstance(g, PathWalkers)]
    return group


def test_animals_walk_along_their_paths():
    walkers = _walkers(envs.make_world("savanna", 0, 111))
    assert len(walkers) > 5 and walkers.obstacle
    xy0, _ = walkers.positions(10.0)
    xy1, heading = walkers.positions(11.0)
    step = np.linalg.norm(xy1 - xy0, axis=1)
    # One second at walking pace moves each animal about its speed (a little less across a path's corner).
    assert (step > 0.8 * np.abs(walkers.speed)).all() and (step <= np.abs(walkers.speed) + 1e-9).all()
    pos, quat = walkers.poses(11.0)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0)
    np.testing.assert_allclose(2 * np.arctan2(quat[:, 2], quat[:, 3]), heading, atol=1e-9)
    assert (pos[:, 2] == 0).all()


def _animal_on_a_free_cell(core) -> tuple[float, np.ndarray]:
    """A time and a statically free cell on which an animal taller than the flight altitude stands."""
    walkers = _walkers(core.world)
    for t in np.arange(0.0, 60.0, 1.0):
        xy, _ = walkers.positions(t)
        for i, p in enumerate(xy):
            cell = np.floor(p).astype(np.int64)
            if ((1 <= cell).all() and (cell < core.world.size - 12).all() and walkers.height[i] > core.config.altitude
                    and not core.blocked[tuple(cell)] and not core.blocked[tuple(cell - (1, 0))]):
                return float(t), cell
    pytest.fail("no animal stood on a statically free cell in the first minute")


def test_an_animal_blocks_a_cell_while_within_one_metre_and_frees_it_after():
    core = NavigationCore(EnvConfig(domain="savanna", seed=0, random_start=False))
    walkers = _walkers(core.world)
    t, cell = _animal_on_a_free_cell(core)
    core.time = t
    assert core.probe(cell), "an animal on the cell must block it"
    # Later, once every animal is more than 1 m + its radius away, the same cell is free again.
    for later in np.arange(t + 1.0, t + 120.0, 1.0):
        xy, _ = walkers.positions(later)
        gap = np.hypot(*(xy - (cell + 0.5)).T) - walkers.radius
        if gap.min() > core.config.proximity + 0.1:
            core.time = later
            assert not core.probe(cell)
            break
    else:
        pytest.fail("the animal never left")
    assert not core.blocked[tuple(cell)]  # the static grid never knew: the answer came from the moving bodies


def test_a_move_into_an_animal_is_blocked_by_the_env():
    """End to end: the navigator's probe sees the animal at the step's time (Eq. 1's blocked case)."""
    core = NavigationCore(EnvConfig(domain="savanna", seed=0, random_start=False))
    t, cell = _animal_on_a_free_cell(core)
    start = tuple(int(c) for c in cell - (1, 0))
    goal = (start[0] + 10, start[1])
    core.navigator = Navigator(start, goal, core.probe, area=SearchArea(start[0], start[1] - 5, goal[0],
                                                                          start[1] + 5))
    core._mission_over = False
    assert core.navigator.forward.tolist() == [1, 0]
    core.time = t
    _, reward, _, _, info = core.step(int(envs.Action.FORWARD))
    assert info.outcome == envs.Outcome.BLOCKED and reward == pytest.approx(-1.5)
    assert core.navigator.position.tolist() == list(start) and core.time == t + STEP_SECONDS


def _look_at(core, xy, distance=6.0):
    """A camera pose `distance` m from `xy`, facing it."""
    cam = np.asarray(xy) - np.array([distance, 0.0])
    return float(cam[0]), float(cam[1]), float(core.config.altitude), 0.0


def test_moving_bodies_are_rendered_where_they_stand():
    core = NavigationCore(EnvConfig(domain="savanna", seed=0, width=64, height=64))
    walkers = _walkers(core.world)
    xy, _ = walkers.positions(0.0)
    pose = _look_at(core, xy[0], 5.0)
    a, _ = core.sim.render(*pose, t=0.0)
    same, _ = core.sim.render(*pose, t=0.0)
    moved, _ = core.sim.render(*pose, t=3.0)
    np.testing.assert_array_equal(a, same)
    assert (a != moved).any(axis=-1).mean() > 0.005  # the animal walked in the picture
    core.close()


def test_turbine_rotors_turn_and_are_not_obstacles():
    world = envs.make_world("plain", 0, 111)
    (rotors,) = [g for g in world.movers if isinstance(g, Rotors)]
    assert len(rotors) > 0 and not rotors.obstacle and not world.moving_obstacle_near(
        np.array([*rotors.hubs[0, :2], 1.2]), 0.0, 1.0)
    _, q0 = rotors.poses(0.0)
    _, q1 = rotors.poses(1.0)
    turned = 2 * np.arccos(np.clip(np.abs((q0 * q1).sum(1)), 0, 1))
    np.testing.assert_allclose(turned, np.abs(rotors.omega), atol=1e-9)
    # Towers are obstacles: the cell under each hub is blocked.
    blocked = world.blocked_cells(1.2, 1.0)
    towers = world.primitives.prisms[world.primitives.prisms[:, 2] > 0.5]
    assert len(towers) == len(rotors)
    assert all(blocked[int(x), int(y)] for x, y in towers[:, :2])


def _outward(faces: np.ndarray, centre: np.ndarray) -> np.ndarray:
    normal = np.cross(faces[:, 1] - faces[:, 0], faces[:, 2] - faces[:, 0])
    return (normal * (faces.mean(1) - centre)).sum(1) > 0


def test_new_meshes_wind_counter_clockwise_from_outside():
    slab = meshes.slab_faces(1.0, 2.0, 4.0, 3.0, 0.5, 0.0, 2.0, bottom=True)
    assert len(slab) == 12 and _outward(slab, np.array([2.5, 2.5, 1.0])).all()
    bottom = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    tilted = meshes.hexahedron_faces(bottom, bottom * 0.5 + [1.0, 0.2, 2.0], caps=(True, True))
    corners = np.concatenate([bottom, bottom * 0.5 + [1.0, 0.2, 2.0]])
    assert _outward(tilted, corners.mean(0)).all()
    # A proper rotation keeps the winding; an improper one is refused.
    turned = transform_faces(slab, np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), (5, 5, 0))
    assert _outward(turned, np.array([2.5, 2.5, 1.0]) @ np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1.0]])
                    + [5, 5, 0]).all()
    with pytest.raises(ValueError, match="rotation must be proper"):
        transform_faces(slab, np.diag([1.0, 1.0, -1.0]))
    # Tufts are two-sided: every blade comes with its mirror winding.
    tufts = meshes.tuft_faces(np.array([0.0, 3.0]), np.array([0.0, 1.0]), np.array([0.3, 0.3]), np.array([1, 1]))
    normals = np.cross(tufts[:, 1] - tufts[:, 0], tufts[:, 2] - tufts[:, 0])
    assert len(tufts) == 8 and np.allclose(normals.sum(0), 0)
    # Each rotor blade's faces point away from the blade's own axis, its tip cap outward along it.
    rotor = rotor_mesh(6.0, 0, 1)
    for blade in rotor.vertices.reshape(-1, 3, 3)[32:].reshape(3, -1, 3, 3):  # after the hub's 32 faces
        axis = blade.reshape(-1, 3).mean(0)
        axis /= np.linalg.norm(axis)
        normal = np.cross(blade[:, 1] - blade[:, 0], blade[:, 2] - blade[:, 0])
        centroid = blade.mean(1)
        radial = centroid - np.outer(centroid @ axis, axis)
        cap = np.abs(normal @ axis) > 0.9 * np.linalg.norm(normal, axis=1)
        assert cap.sum() == 2 and (normal[cap] @ axis > 0).all()
        assert ((normal * radial).sum(1)[~cap] > 0).all()
