"""The simulation core both env faces share: world + sim + navigator, in numpy.

`ForestEnv` (TorchRL) and `UAVForestGymEnv` (gymnasium) are thin adapters over `NavigationCore`; neither holds
any logic of its own beyond converting types.

Episodes are decision maps (section "Mapping and Navigation"). A mission is a sequence of them from ŝ to ĝ: after
an episode ends, `reset()` generates the next m̂ around the UAV and keeps the global map M, until ĝ is reached,
when the next `reset()` starts a new mission. With `random_start` (computer-vision training, "Learning Setting")
every `reset()` teleports the UAV to a random free cell and starts a fresh mission.

How the UAV gets from cell to cell is the mode's mover (envs/modes.py): teleports in computer-vision mode,
quadrotor flights in multirotor mode; both advance the world clock `time` by the simulated seconds they took.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from envs.config import EnvConfig
from envs.modes import make_mover
from envs.navigation import (
    AHEAD,
    LEFT_SPAN,
    WEDGE_RIGHT,
    WEDGE_SHAPE,
    Navigator,
    Outcome,
    SearchArea,
    wedge_hidden,
)
from envs.sim import Camera
from envs.worlds import World, make_world

STEP_SECONDS = 1.0  # world-clock time of one computer-vision step (a 1 m move): animals walk, rotors turn

# A start at most this many cells from ĝ on both axes has ĝ in its first m̂: the heading points at ĝ, so ĝ lies
# ahead (m̂ reaches AHEAD cells) and to one side (m̂ reaches LEFT_SPAN cells left, one more to the right).
NEAR_GOAL_CELLS = min(AHEAD, LEFT_SPAN)
# The `clutter` observation: the nearest depth in each of this many vertical strips of the frame, over the rows
# just above the horizon (the flight level: rows below it see the ground ~4 m ahead, rows far above it the
# canopy), as a share of the view distance (1: free as far as the camera sees).
CLUTTER_STRIPS = 10
CLUTTER_ROWS = (0.4, 0.5)


def clutter(depth: np.ndarray, view_distance: float) -> np.ndarray:
    """(H, W) metric depth → (CLUTTER_STRIPS,) float32 in [0, 1]: how far each strip is free at flight level."""
    h, w = depth.shape
    band = depth[int(h * CLUTTER_ROWS[0]):int(np.ceil(h * CLUTTER_ROWS[1]))]
    starts = np.linspace(0, w, CLUTTER_STRIPS + 1)[:-1].round().astype(int)
    nearest = np.minimum.reduceat(band.min(axis=0), starts)  # each strip's nearest column
    return np.clip(nearest / view_distance, 0.0, 1.0).astype(np.float32)


# A detour map (env.detour_starts): its shortest path to T_cell exceeds the Manhattan distance by this many steps.
DETOUR_STEPS = 4


@dataclass(frozen=True)
class StepInfo:
    """What a step reports beyond the observation (gymnasium's `info`)."""

    outcome: Outcome
    reached_goal: bool  # ĝ reached: the mission is complete
    decision_map: int  # decision maps generated in this mission
    battery_depleted: bool = False  # the flight-time budget ran out: the mission has failed (multirotor mode)


class NavigationCore:
    """One UAV in one world; `reset()` and `step()` return plain numpy observations."""

    def __init__(self, config: EnvConfig | None = None) -> None:
        self.config = config or EnvConfig()
        cfg = self.config
        self.world: World = make_world(cfg.domain, cfg.seed, cfg.size)
        self.blocked = self.world.blocked_cells(cfg.altitude, cfg.proximity)
        # The mode's mover (envs/modes.py): teleports (computer vision) or quadrotor physics (multirotor).
        self.mover = make_mover(cfg, self.world, Camera(cfg.width, cfg.height, cfg.fov, 0.1, cfg.view_distance),
                                step_seconds=STEP_SECONDS)
        self.sim = self.mover.sim
        self._free = self._reachable_free_cells()
        # Grid-only mode (render=False): a constant black frame at the far plane instead of a pybullet render.
        self._blank = (np.zeros((cfg.height, cfg.width, 3), dtype=np.uint8),
                       np.full((cfg.height, cfg.width), cfg.view_distance, dtype=np.float32))
        self.rng = np.random.default_rng(cfg.seed)
        self.navigator: Navigator | None = None
        self.missions = 0
        self._mission_over = True
        self.time = 0.0  # world clock (s); moving bodies' poses are functions of it (envs/worlds/movers.py)

    def seed(self, seed: int) -> None:
        """Seed the episode generator (starts and goals) and start over with a new mission on the next reset.

        The world itself is fixed by `config.seed`.
        """
        self.rng = np.random.default_rng(seed)
        self._mission_over = True
        self.time = 0.0

    def close(self) -> None:
        self.sim.close()

    # --- world queries --------------------------------------------------------------------------------------
    def _reachable_free_cells(self) -> np.ndarray:
        """Bool grid of the largest 4-connected free region: starts and goals come from it, so a path exists."""
        labels, count = ndimage.label(~self.blocked)
        if count == 0:
            raise ValueError(f"world {self.config.domain!r} seed {self.config.seed} has no free cell")
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        return labels == int(np.argmax(sizes))

    def probe(self, cell: np.ndarray) -> bool:
        """Computer-vision mode's proximity sensor: an object within `proximity` of the cell centre."""
        if self.config.mode == "multirotor":  # the simulator's proximity sensing answers instead
            return self.mover.probe(cell, self.time)
        x, y = int(cell[0]), int(cell[1])
        size = self.world.size
        if not (0 <= x < size and 0 <= y < size) or bool(self.blocked[x, y]):
            return True
        # Moving obstacles (animals) where they stand now, in the frame the agent acted on.
        return bool(self.world.movers) and self.world.moving_obstacle_near(
            np.array([x + 0.5, y + 0.5, self.config.altitude]), self.time, self.config.proximity)

    def ahead_occupancy(self) -> np.ndarray:
        """The `ahead_occupancy` labels: for each cell of the camera's view wedge (`WEDGE_SHAPE`, 1-5 cells ahead),
        1 where the world holds an obstacle within `proximity` of its centre now, 0 where it is free, -1 where
        there is nothing to predict: outside the 90° field of view or T_sa, or hidden behind a blocked cell of the
        scenery on the line of sight (`wedge_hidden`; a camera cannot tell what stands behind a trunk). What
        `env.sense_ahead` would record where the camera can see: the free labels of the camera's occupancy head
        (modules/q_network.py). Read from the world's own geometry in both modes (the grid multirotor mode's sensing
        agrees with cell for cell, and the animals where they stand at the world clock), without asking the
        simulator 35 times a step."""
        cells, seen = self.navigator.wedge_cells()
        out = np.full(WEDGE_SHAPE, -1.0, dtype=np.float32)
        beside = self.navigator.position + WEDGE_RIGHT[0][:, None] * self.navigator.right  # row 0 of the sight lines
        size = self.world.size

        def scenery(c: np.ndarray) -> np.ndarray:
            x, y = c[..., 0], c[..., 1]
            on_world = (x >= 0) & (y >= 0) & (x < size) & (y < size)
            return ~on_world | self.blocked[np.clip(x, 0, size - 1), np.clip(y, 0, size - 1)]

        blocked = scenery(cells)
        seen = seen & ~wedge_hidden(np.vstack([scenery(beside)[None], blocked]))
        x, y = cells[..., 0], cells[..., 1]
        if self.world.movers:
            for i, j in zip(*np.nonzero(seen & ~blocked)):
                point = np.array([x[i, j] + 0.5, y[i, j] + 0.5, self.config.altitude])
                blocked[i, j] = self.world.moving_obstacle_near(point, self.time, self.config.proximity)
        out[seen] = blocked[seen]
        return out

    def _nearest_free(self, cell: np.ndarray, area: SearchArea) -> np.ndarray:
        sub = self._free[area.x0:area.x1 + 1, area.y0:area.y1 + 1]
        xs, ys = np.nonzero(sub)
        if not len(xs):
            raise ValueError(f"search area {area} holds no free cell in world seed {self.config.seed}")
        d = (xs + area.x0 - cell[0]) ** 2 + (ys + area.y0 - cell[1]) ** 2
        k = int(np.argmin(d))
        return np.array([xs[k] + area.x0, ys[k] + area.y0], dtype=np.int64)

    # --- missions -------------------------------------------------------------------------------------------
    def _navigator(self, start: np.ndarray, goal: np.ndarray, area: SearchArea) -> Navigator:
        """A navigator for one mission; with `reachable_target` it is told the true occupancy (for T_cell only)."""
        cfg = self.config
        return Navigator(tuple(start), tuple(goal), self.probe, cfg.rewards, cfg.max_steps, area,
                         free=~self.blocked if cfg.reachable_target else None,
                         sense_neighbours=cfg.sense_neighbours, sense_ahead=cfg.sense_ahead,
                         sense_ahead_in_sight=cfg.sense_ahead_in_sight, sense_ahead_noise=cfg.sense_ahead_noise,
                         rng=self.rng,
                         loop_limit=cfg.loop_limit,
                         retarget_failed=cfg.retarget_failed, retarget_stalled=cfg.retarget_stalled,
                         route_memory=cfg.route_memory)

    def _random_mission(self) -> Navigator:
        """A mission in a random square, from a random free cell of it (random_start)."""
        cfg, size = self.config, self.world.size
        side = cfg.square_side - 1  # cells from ŝ to ĝ along each axis
        # A random mission square, and the UAV teleported to a random free cell inside it, so that training
        # sees decision maps from anywhere in a mission, not only from its corner.
        xs, ys = np.nonzero(self._free)
        while True:
            k = int(self.rng.integers(len(xs)))
            corner0 = np.array([xs[k], ys[k]], dtype=np.int64)
            signs = [s for s in ((1, 1), (1, -1), (-1, 1), (-1, -1))
                     if all(0 <= corner0[i] + side * s[i] < size for i in range(2))]
            if signs:
                corner = corner0 + side * np.array(signs[int(self.rng.integers(len(signs)))])
                break
        area = SearchArea.from_diagonal(tuple(corner0), tuple(corner))
        inner = self._free[area.x0:area.x1 + 1, area.y0:area.y1 + 1]
        ix, iy = np.nonzero(inner)
        goal = self._nearest_free(corner, area)
        if cfg.near_goal_starts and self.rng.random() < cfg.near_goal_starts:  # no draw at 0: same missions
            near = ((np.abs(ix + area.x0 - goal[0]) <= NEAR_GOAL_CELLS)
                    & (np.abs(iy + area.y0 - goal[1]) <= NEAR_GOAL_CELLS))
            if near.sum() > 1:  # some free cell besides ĝ itself
                ix, iy = ix[near], iy[near]
        for _ in range(100):  # a start from which some T_cell can be reached (almost every free cell)
            k = int(self.rng.integers(len(ix)))
            start = np.array([ix[k] + area.x0, iy[k] + area.y0], dtype=np.int64)
            if (start == goal).all():
                continue
            navigator = self._navigator(start, goal, area)
            if not cfg.reachable_target or not (navigator.target == navigator.position).all():
                break
        else:
            raise ValueError(f"no start with a reachable T_cell in search area {area} of world seed {cfg.seed}")
        return navigator

    def detour(self, navigator: Navigator | None = None) -> int:
        """Steps the BFS optimum to T_cell (true grid inside m̂ ∩ T_sa) takes beyond the Manhattan distance, for
        `navigator` (default: the current one): walls in the way; -1 when no path reaches T_cell."""
        navigator = self.navigator if navigator is None else navigator
        best = navigator.steps_to(navigator.target, ~self.blocked)
        return -1 if best is None else best - int(np.abs(navigator.target - navigator.position).sum())

    def _new_mission(self) -> None:
        cfg, size = self.config, self.world.size
        side = cfg.square_side - 1  # cells from ŝ to ĝ along each axis
        if cfg.random_start:
            # With detour_starts, a fraction of missions is drawn again until its first m̂ needs a detour (no draw
            # at 0: the same missions as before the option; a world with no detour in 1 000 draws keeps the last).
            detour = bool(cfg.detour_starts) and self.rng.random() < cfg.detour_starts
            for _ in range(1000 if detour else 1):
                navigator = self._random_mission()
                if not detour or self.detour(navigator) >= DETOUR_STEPS:
                    break
        else:
            start = np.array(cfg.start if cfg.start is not None else (cfg.margin, cfg.margin), dtype=np.int64)
            corner = np.array(cfg.goal if cfg.goal is not None else start + side, dtype=np.int64)
            if not (0 <= corner[0] < size and 0 <= corner[1] < size):
                raise ValueError(f"goal {tuple(corner)} lies outside the world [0, {size}) x [0, {size})")
            area = SearchArea.from_diagonal(tuple(start), tuple(corner))
            start, goal = self._nearest_free(start, area), self._nearest_free(corner, area)
            navigator = self._navigator(start, goal, area)
        self.navigator = navigator
        self.missions += 1
        self._mission_over = False
        self.time += self.mover.start_mission(self.navigator.position, self.navigator.heading)  # take-off

    def reset(self) -> dict[str, np.ndarray]:
        chained_out = self.navigator is not None and self.navigator.decision_maps >= self.config.maps_per_mission
        if self._mission_over or self.navigator is None or (self.config.random_start and chained_out):
            self._new_mission()
        else:
            self.navigator.new_decision_map()
            self.time += self.mover.new_decision_map(self.navigator)  # turn to the new heading
        return self.observe(Outcome.RESET)

    def step(self, action: int) -> tuple[dict[str, np.ndarray], float, bool, bool, StepInfo]:
        """One move. Returns (observation, reward, terminated, truncated, info)."""
        if self.navigator is None:
            raise RuntimeError("call reset() before step()")
        result = self.navigator.step(action)
        self.time += self.mover.after_step(self.navigator, result)  # the move flown (or teleported)
        depleted = self.mover.depleted
        if result.reached_goal or depleted:
            self._mission_over = True
        obs = self.observe(result.outcome)
        info = StepInfo(result.outcome, result.reached_goal, self.navigator.decision_maps, depleted)
        truncated = result.truncated or (depleted and not result.reached_target)
        return obs, result.reward, result.reached_target, truncated, info

    # --- observation ------------------------------------------------------------------------------------------
    def observe(self, outcome: Outcome) -> dict[str, np.ndarray]:
        nav = self.navigator
        pixels, depth = self.mover.render(nav, self.time) if self.config.render else self._blank
        return {
            "pixels": pixels,
            "depth": depth,
            "clutter": clutter(depth, self.config.view_distance),
            "decision_map": nav.decision_map(),
            "visits": nav.visit_map(),
            "ahead_occupancy": (self.ahead_occupancy() if self.config.occupancy_labels
                                else np.full(WEDGE_SHAPE, -1.0, dtype=np.float32)),
            "action_mask": nav.action_mask(),
            "target_distance": nav.target_distance(),
            "position": nav.position.copy(),
            "target_cell": nav.target.copy(),
            "goal": nav.goal.copy(),
            "heading": np.array(nav.heading, dtype=np.int64),
            "outcome": np.array(int(outcome), dtype=np.int64),
            **self.mover.telemetry(),  # sim_time, collisions, battery
        }
