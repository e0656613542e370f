"""The dense forest: the paper's training and test domain ("Experimental Setup"), generated from a seed.

Trees stand on a jittered grid whose density follows smooth value noise over the whole plane, so the forest has
thickets and clearings; undergrowth and fallen logs are the low obstacles. Trunks rise to a canopy well above the
flight altitude, so the UAV flies under it, as in the paper. Same seed, same world; another seed is an unseen
region, and so is any part of a larger world beyond the training area (worlds are generated per 32 m chunk).
"""

from __future__ import annotations

import numpy as np

from envs.worlds.base import (
    BARK,
    BUSH,
    LEAVES_DARK,
    LEAVES_LIGHT,
    LEAVES_MID,
    LOG,
    Lighting,
    Primitives,
    World,
)

CHUNK = 32  # m; each chunk draws from its own generator, so a world of any size crops the same forest
SITES_PER_CHUNK = 7  # jittered-grid tree sites per chunk side (~4.6 m apart)
BUSHES_PER_M2 = 1 / 70
LOGS_PER_M2 = 1 / 300


def _hash_uniform(seed: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """A stateless uniform draw in [0, 1) per integer lattice point (a splitmix64-style mix)."""
    with np.errstate(over="ignore"):
        h = (np.asarray(i, dtype=np.int64).astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
             ^ np.asarray(j, dtype=np.int64).astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
             ^ np.uint64(seed & 0xFFFFFFFF) * np.uint64(0x165667B19E3779F9))
        h ^= h >> np.uint64(31)
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(29)
    return (h >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def value_noise(seed: int, x: np.ndarray, y: np.ndarray, scale: float) -> np.ndarray:
    """Smooth noise in [0, 1] at world points, with features about `scale` metres across."""
    u, v = np.asarray(x) / scale, np.asarray(y) / scale
    i, j = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - i, v - j
    fu, fv = fu * fu * (3 - 2 * fu), fv * fv * (3 - 2 * fv)  # smoothstep hides the lattice
    a = _hash_uniform(seed, i, j) * (1 - fu) + _hash_uniform(seed, i + 1, j) * fu
    b = _hash_uniform(seed, i, j + 1) * (1 - fu) + _hash_uniform(seed, i + 1, j + 1) * fu
    return a * (1 - fv) + b * fv


def chunk_rng(seed: int, stream: int, cx: int, cy: int) -> np.random.Generator:
    """The generator of chunk (cx, cy) for one `stream` of draws. Chunks never share a generator, so a world
    of any size holds the same objects wherever it overlaps another of the same seed (crop stability)."""
    return np.random.default_rng([seed & 0xFFFFFFFF, stream, cx + 2**20, cy + 2**20])


def chunks_covering(size: int) -> list[tuple[int, int]]:
    """The chunks (cx, cy) that a world of `size` metres overlaps."""
    n = -(-size // CHUNK)
    return [(cx, cy) for cx in range(n) for cy in range(n)]


def random_lighting(rng: np.random.Generator) -> Lighting:
    """Sun direction and ambient level vary by seed (the paper's forest changes luminosity)."""
    azimuth = rng.uniform(0, 2 * np.pi)
    elevation = rng.uniform(np.radians(25), np.radians(70))
    direction = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation))
    warm = rng.uniform(0.9, 1.0)
    return Lighting(direction=tuple(float(v) for v in direction), colour=(1.0, float(warm), float(warm * 0.95)),
                    ambient=float(rng.uniform(0.45, 0.7)), diffuse=float(rng.uniform(0.3, 0.55)), specular=0.05)


def _forest_chunk(seed: int, cx: int, cy: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Trees, canopies, bushes and logs anchored in chunk (cx, cy)."""
    rng = chunk_rng(seed, 0xF0, cx, cy)
    density = lambda p: value_noise(seed, p[:, 0], p[:, 1], 40.0)  # noqa: E731  thickets and clearings
    spacing = CHUNK / SITES_PER_CHUNK
    site = (np.arange(SITES_PER_CHUNK) + 0.5) * spacing
    sx, sy = np.meshgrid(cx * CHUNK + site, cy * CHUNK + site, indexing="ij")
    xy = np.stack([sx.ravel(), sy.ravel()], 1) + rng.uniform(-0.45, 0.45, (sx.size, 2)) * spacing
    xy = xy[rng.random(len(xy)) < 0.35 + 0.6 * density(xy)]
    n = len(xy)
    trunk_r = np.clip(rng.lognormal(np.log(0.22), 0.35, n), 0.1, 0.5)
    height = rng.uniform(9.0, 17.0, n)
    crown_base = rng.uniform(3.2, 5.5, n)
    crown_r = np.clip(trunk_r * 9 + rng.uniform(0.5, 1.5, n), 1.5, 4.0)
    leaves = rng.choice([LEAVES_DARK, LEAVES_MID, LEAVES_LIGHT], n)
    prisms = np.column_stack([xy, trunk_r, np.zeros(n), height * 0.85, np.full(n, BARK)])
    cones = np.column_stack([xy, crown_r, crown_base, height, leaves])

    # Undergrowth, denser where the forest is thick.
    nb = rng.poisson(CHUNK * CHUNK * BUSHES_PER_M2)
    bxy = rng.uniform(0, CHUNK, (nb, 2)) + np.array([cx, cy]) * CHUNK
    bxy = bxy[rng.random(nb) < 0.4 + 0.6 * density(bxy)]
    nb = len(bxy)
    br = rng.uniform(0.35, 0.9, nb)
    squash = rng.uniform(0.6, 1.0, nb)
    blobs = np.column_stack([bxy, br * squash * 0.8, br, squash, np.full(nb, BUSH)])

    # Fallen logs, 2-6 m long, any orientation.
    nl = rng.poisson(CHUNK * CHUNK * LOGS_PER_M2)
    centre = rng.uniform(0, CHUNK, (nl, 2)) + np.array([cx, cy]) * CHUNK
    angle = rng.uniform(0, np.pi, nl)
    half = rng.uniform(1.0, 3.0, nl)[:, None] * np.stack([np.cos(angle), np.sin(angle)], 1)
    logs = np.column_stack([centre - half, centre + half, rng.uniform(0.15, 0.3, nl), np.full(nl, LOG)])
    return prisms, cones, blobs, logs


def make_forest(seed: int, size: int) -> World:
    """The forest of `seed` cropped to `size` × `size` metres: a larger world contains the smaller one."""
    chunks = [_forest_chunk(seed, cx, cy) for cx, cy in chunks_covering(size)]
    prisms, cones, blobs, logs = (np.concatenate([c[k] for c in chunks]) for k in range(4))

    def inside(xy: np.ndarray) -> np.ndarray:
        return (xy >= 0).all(1) & (xy < size).all(1)

    mid = (logs[:, 0:2] + logs[:, 2:4]) / 2
    keep = inside(prisms[:, :2])
    rng = np.random.default_rng([seed & 0xFFFFFFFF, 0xF1])
    return World(domain="forest", seed=seed, size=size,
                 primitives=Primitives(prisms=prisms[keep], cones=cones[keep], blobs=blobs[inside(blobs[:, :2])],
                                       logs=logs[inside(mid)]),
                 lighting=random_lighting(rng), palette=_palette(rng), ground=_forest_floor(rng))


def jittered_palette(rng: np.random.Generator, colours: list[tuple[int, int, int]], spread: int = 12,
                     ) -> np.ndarray:
    """(len(colours), 3) uint8 material colours, each channel moved by up to `spread` per seed."""
    jitter = lambda c: np.clip(np.array(c) + rng.integers(-spread, spread + 1, 3), 0, 255)  # noqa: E731
    return np.stack([jitter(c) for c in colours]).astype(np.uint8)


def ground_texture(rng: np.random.Generator, low: tuple[int, int, int], high: tuple[int, int, int],
                   speckle: tuple[float, float] = (0.8, 1.15)) -> np.ndarray:
    """(64, 64, 3) uint8 ground: two octaves of value noise between colours `low` and `high`, speckled."""
    gx, gy = np.meshgrid(np.arange(64.0), np.arange(64.0), indexing="ij")
    texture_seed = int(rng.integers(2**31))
    tex = 0.6 * value_noise(texture_seed, gx, gy, 8.0) + 0.4 * value_noise(texture_seed + 1, gx, gy, 2.0)
    rgb = np.array(low)[None, None] * (1 - tex[..., None]) + np.array(high)[None, None] * tex[..., None]
    rgb *= rng.uniform(*speckle, (64, 64, 1))
    return np.clip(rgb, 0, 255).astype(np.uint8)


def _palette(rng: np.random.Generator) -> np.ndarray:
    return jittered_palette(rng, [(78, 58, 40), (34, 66, 30), (52, 92, 38), (88, 124, 56), (60, 98, 44),
                                  (96, 76, 52), (120, 120, 116), (150, 150, 150)])


def _forest_floor(rng: np.random.Generator) -> np.ndarray:
    """Leaf litter and moss: two octaves of noise between a brown and a green."""
    return ground_texture(rng, (92, 74, 50), (70, 88, 48))
