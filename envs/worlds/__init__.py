"""Procedural worlds by domain. Each generator maps (seed, size in metres) to a `World`."""

from __future__ import annotations

from collections.abc import Callable

from envs.worlds.base import Lighting, Primitives, World
from envs.worlds.forest import make_forest
from envs.worlds.plain import make_plain
from envs.worlds.savanna import make_savanna

WORLD_BUILDERS: dict[str, Callable[[int, int], World]] = {"forest": make_forest, "plain": make_plain,
                                                          "savanna": make_savanna}
DOMAINS = tuple(WORLD_BUILDERS)


def make_world(domain: str, seed: int, size: int) -> World:
    """Build the world of `domain` from `seed`; `size` is its side in metres (= cells)."""
    if domain not in WORLD_BUILDERS:
        raise ValueError(f"domain must be one of {', '.join(DOMAINS)}; got {domain!r}")
    return WORLD_BUILDERS[domain](seed, size)


__all__ = ["DOMAINS", "Lighting", "Primitives", "World", "make_world"]
