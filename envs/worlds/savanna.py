"""The savanna: an unseen domain with moving animals ("Generalisation to Unseen Domains", the Savanna).

Sparse flat-topped acacias, bushes, termite mounds and rocks over dry ground; patches of tall grass (scenery:
it sways under the UAV but never stops it, and it stands below the flight altitude); herds of zebra, impala,
giraffe and elephants walking loops across the plain. Animals are kinematic bodies whose position is a pure
function of the world clock (envs/worlds/movers.py) and count as obstacles while within 1 m of a cell.
Generated per 32 m chunk like the forest (herds belong to the chunk their loop is centred in), so worlds crop.
"""

from __future__ import annotations

import numpy as np

from envs.worlds.base import Primitives, World, crop_to_world
from envs.worlds.forest import (
    CHUNK,
    chunk_rng,
    chunks_covering,
    ground_texture,
    jittered_palette,
    random_lighting,
    value_noise,
)
from envs.worlds.movers import Build, PathWalkers, quadruped_mesh

(BARK, ACACIA, BUSH, GRASS, GRASS_DRY, EARTH, ROCK, ZEBRA, IMPALA, ELEPHANT, GIRAFFE, HOOF) = range(12)
COLOURS = [(92, 72, 52), (88, 112, 48), (104, 118, 58), (176, 156, 84), (196, 176, 104), (150, 92, 60),
           (132, 126, 116), (214, 212, 206), (172, 118, 66), (118, 112, 108), (196, 146, 72), (46, 40, 36)]

# Species: (build, body material, leg material, occupancy radius, occupancy top, walking speed m/s, herd size).
SPECIES = {
    "zebra": (Build(1.5, 0.55, 0.5, 0.75, 1.7, 0.35, 0.45), ZEBRA, HOOF, 0.9, 1.7, 1.0, (2, 4)),
    "impala": (Build(1.1, 0.4, 0.35, 0.6, 1.2, 0.25, 0.3), IMPALA, IMPALA, 0.7, 1.2, 1.3, (2, 5)),
    "giraffe": (Build(1.6, 0.7, 0.6, 1.6, 4.6, 0.7, 0.5), GIRAFFE, GIRAFFE, 1.0, 4.6, 0.8, (1, 2)),
    "elephant": (Build(2.8, 1.5, 1.5, 1.1, 2.9, 0.35, 0.8, trunk=True), ELEPHANT, ELEPHANT, 1.8, 3.2, 0.6, (1, 3)),
}
SPECIES_NAMES = tuple(SPECIES)
HERDS_PER_CHUNK = 1.0
PATH_POINTS = 32


def _loop(rng: np.random.Generator, centre: np.ndarray) -> np.ndarray:
    """A closed, wobbly elliptical trail (PATH_POINTS, 2) of 5-11 m radius around `centre`."""
    angle = 2 * np.pi * np.arange(PATH_POINTS) / PATH_POINTS
    a, b = rng.uniform(5.0, 11.0), rng.uniform(4.0, 9.0)
    wobble = 1.0 + 0.15 * np.sin(3 * angle + rng.uniform(0, 2 * np.pi))
    tilt = rng.uniform(0, np.pi)
    x, y = a * np.cos(angle) * wobble, b * np.sin(angle) * wobble
    return centre + np.stack([x * np.cos(tilt) - y * np.sin(tilt), x * np.sin(tilt) + y * np.cos(tilt)], 1)


def _savanna_chunk(seed: int, cx: int, cy: int) -> tuple[Primitives, Primitives, list]:
    rng = chunk_rng(seed, 0xB0, cx, cy)
    origin = np.array([cx, cy]) * CHUNK
    place = lambda n: origin + rng.uniform(0, CHUNK, (n, 2))  # noqa: E731

    # Acacias: a thin trunk under a wide, flat crown well above the flight altitude.
    xy = place(rng.poisson(2.0))
    n = len(xy)
    base = rng.uniform(2.9, 3.8, n)
    prisms = np.column_stack([xy, rng.uniform(0.12, 0.25, n), np.zeros(n), base + 0.4, np.full(n, BARK)])
    cones = np.column_stack([xy, rng.uniform(2.2, 3.8, n), base, base + rng.uniform(0.7, 1.2, n),
                             np.full(n, ACACIA)])
    # Termite mounds (narrow earth cones) join them as cones reaching the ground.
    mounds = place(rng.poisson(0.4))
    m = len(mounds)
    cones = np.concatenate([cones, np.column_stack([mounds, rng.uniform(0.5, 0.9, m), np.zeros(m),
                                                    rng.uniform(1.5, 2.6, m), np.full(m, EARTH)])])
    # Bushes and rocks.
    bxy = place(rng.poisson(5.0))
    nb = len(bxy)
    br, squash = rng.uniform(0.5, 1.2, nb), rng.uniform(0.5, 0.8, nb)
    blobs = np.column_stack([bxy, br * squash * 0.7, br, squash, np.full(nb, BUSH)])
    rxy = place(rng.poisson(0.6))
    nr = len(rxy)
    rr = rng.uniform(0.4, 1.0, nr)
    blobs = np.concatenate([blobs, np.column_stack([rxy, rr * 0.2, rr, np.full(nr, 0.55), np.full(nr, ROCK)])])

    # Tall grass in patches (value noise over the plane), scenery only.
    gxy = place(rng.poisson(CHUNK * CHUNK / 3))
    gxy = gxy[rng.random(len(gxy)) < value_noise(seed + 17, gxy[:, 0], gxy[:, 1], 12.0) ** 2 * 1.6]
    ng = len(gxy)
    tufts = np.column_stack([gxy, rng.uniform(0.2, 0.4, ng), rng.uniform(0.5, 1.0, ng),
                             rng.choice([GRASS, GRASS_DRY], ng)])

    # Herds: a few animals of one species walking one loop, a body length or two apart.
    herds = []
    for _ in range(rng.poisson(HERDS_PER_CHUNK)):
        species = SPECIES_NAMES[int(rng.integers(len(SPECIES_NAMES)))]
        build, _, _, radius, top, speed, (lo, hi) = SPECIES[species]
        centre = origin + rng.uniform(0, CHUNK, 2)
        path = _loop(rng, centre)
        count = int(rng.integers(lo, hi + 1))
        start = rng.uniform(0, 100.0)
        spacing = build.body_length + rng.uniform(1.0, 2.5, count)
        direction = rng.choice([-1.0, 1.0])
        speed = speed * rng.uniform(0.85, 1.15)
        for k in range(count):
            herds.append((centre, species, path, start - direction * spacing[:k + 1].sum(), direction * speed,
                          radius, top))
    return Primitives(prisms=prisms, cones=cones, blobs=blobs), Primitives(tufts=tufts), herds


def make_savanna(seed: int, size: int) -> World:
    """The savanna of `seed` cropped to `size` × `size` metres: a larger world contains the smaller one."""
    chunks = [_savanna_chunk(seed, cx, cy) for cx, cy in chunks_covering(size)]
    animals = [a for c in chunks for a in c[2] if (a[0] >= 0).all() and (a[0] < size).all()]
    meshes = tuple(quadruped_mesh(SPECIES[s][0], SPECIES[s][1], SPECIES[s][2]) for s in SPECIES_NAMES)
    column = lambda i, dtype=np.float64: np.array([a[i] for a in animals], dtype=dtype)  # noqa: E731
    walkers = PathWalkers(
        meshes=meshes, shape=np.array([SPECIES_NAMES.index(a[1]) for a in animals], dtype=np.int64),
        paths=np.array([a[2] for a in animals]).reshape(-1, PATH_POINTS, 2), offset=column(3), speed=column(4),
        radius=column(5), height=column(6))
    rng = np.random.default_rng([seed & 0xFFFFFFFF, 0xB1])
    return World(domain="savanna", seed=seed, size=size, primitives=crop_to_world([c[0] for c in chunks], size),
                 decor=crop_to_world([c[1] for c in chunks], size), movers=(walkers,) if animals else (),
                 lighting=random_lighting(rng), palette=jittered_palette(rng, COLOURS, spread=8),
                 ground=ground_texture(rng, (168, 142, 88), (142, 128, 74), speckle=(0.85, 1.12)))
