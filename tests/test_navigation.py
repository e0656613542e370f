"""The paper's grid method on hand-built layouts: Eq. (1), m̂ encoding, re-centring, T_sa."""

import numpy as np
import pytest

from envs.config import EnvConfig
from envs.metrics import shortest_path
from envs.navigation import MAP_CODE, Action, Navigator, Outcome, RewardTable, SearchArea, search_area_m2

F, B, L, R = Action.FORWARD, Action.BACKWARD, Action.LEFT, Action.RIGHT


def make_nav(obstacles=(), start=(2, 2), goal=(12, 12), max_steps=100):
    blocked = {tuple(c) for c in obstacles}
    return Navigator(start, goal, probe=lambda cell: tuple(int(v) for v in cell) in blocked, max_steps=max_steps)


def test_layout_of_a_decision_map():
    # Bearing (10, 10) ties between +x and +y; the tie goes to +x. Forward = +x, right = -y.
    nav = make_nav()
    assert nav.heading == 0
    assert nav.forward.tolist() == [1, 0] and nav.right.tolist() == [0, -1]
    # m̂ spans x in [2-4, 2+5] and y in [2-5, 2+4]; inside T_sa = [2, 12]²: x in [2, 7], y in [2, 6].
    # The cell of that box closest to ĝ = (12, 12) is (7, 6).
    assert nav.target.tolist() == [7, 6]
    assert nav.map_index(nav.position) == (5, 4)
    assert nav.map_index(np.array([7, 6])) == (0, 0)  # 5 ahead, 4 to the left


def test_reward_for_each_case_of_eq1():
    nav = make_nav(obstacles=[(2, 3)])
    valid = nav.step(F)  # (2, 2) -> (3, 2), a fresh cell
    assert (valid.outcome, valid.reward) == (Outcome.VALID, -0.04) and nav.position.tolist() == [3, 2]
    revisit = nav.step(B)  # back to the start, which is on the route
    assert (revisit.outcome, revisit.reward) == (Outcome.REVISIT, -0.25) and nav.position.tolist() == [2, 2]
    invalid = nav.step(B)  # (1, 2) is outside T_sa: hard constraint, the move is voided
    assert (invalid.outcome, invalid.reward) == (Outcome.INVALID, -0.75) and nav.position.tolist() == [2, 2]
    blocked = nav.step(L)  # left of +x is +y: (2, 3) holds an object within 1 m
    assert (blocked.outcome, blocked.reward) == (Outcome.BLOCKED, -1.5) and nav.position.tolist() == [2, 2]
    assert nav.is_known_obstacle(np.array([2, 3]))
    assert nav.action_mask().tolist() == [True, False, False, False]  # backward leaves T_sa, left is P_o
    again = nav.step(L)  # a known obstacle stays blocked: the agent cannot revisit it
    assert again.outcome == Outcome.BLOCKED and again.reward == -1.5
    assert not any(r.reached_target for r in (valid, revisit, invalid, blocked, again))
    assert nav.steps == 5


def test_reaching_t_cell_pays_one_and_ends_the_decision_map():
    nav = make_nav()
    results = [nav.step(a) for a in [F] * 5 + [L] * 3]  # (2, 2) -> (7, 2) -> (7, 5)
    assert all(r.outcome == Outcome.VALID for r in results)
    last = nav.step(L)  # (7, 6) = T_cell
    assert (last.outcome, last.reward, last.reached_target, last.truncated) == (Outcome.REACHED, 1.0, True, False)
    assert not last.reached_goal


def test_reached_outranks_revisit_and_blocked_t_cell_is_replaced():
    nav = make_nav(obstacles=[(7, 6)])
    for a in [F] * 5 + [L] * 3:
        nav.step(a)
    blocked = nav.step(L)
    assert blocked.outcome == Outcome.BLOCKED
    # (7, 6) is now P_o; the next cell of m̂ closest to ĝ = (12, 12) is (6, 6) or (7, 5), both at sqrt(61);
    # the tie goes to the one closer to the UAV at (7, 5): itself is excluded, so (6, 6).
    assert nav.target.tolist() == [6, 6]
    nav.step(B)  # (6, 5)
    done = nav.step(L)  # (6, 6)
    assert done.outcome == Outcome.REACHED


def test_step_limit_truncates():
    nav = make_nav(max_steps=3)
    out = [nav.step(a) for a in (F, B, F)]
    assert [o.truncated for o in out] == [False, False, True]
    assert not out[-1].reached_target


def test_moves_outside_the_decision_map_are_invalid():
    # A large T_sa so that only m̂'s border stops the UAV: 4 cells behind, the 5th step back is invalid.
    nav = Navigator((20, 20), (60, 20), probe=lambda c: False, area=SearchArea(0, 0, 60, 40))
    assert nav.heading == 0
    outs = [nav.step(B).outcome for _ in range(5)]
    assert outs == [Outcome.VALID] * 4 + [Outcome.INVALID]
    assert nav.position.tolist() == [16, 20]


def test_decision_map_codes():
    nav = make_nav(obstacles=[(2, 3)])
    nav.step(F)  # route (2, 2), (3, 2)
    nav.step(L)  # (3, 3): valid
    nav.step(B)  # (2, 3): blocked, known
    m = nav.decision_map()
    assert m.dtype == np.float32 and m.shape == (10, 10) and m.min() >= -1 and m.max() <= 1
    codes = {v for v in MAP_CODE.values()}
    assert len(codes) == 6  # distinct codes
    assert m[nav.map_index(np.array([3, 3]))] == MAP_CODE["current"]
    assert m[nav.map_index(np.array([2, 2]))] == MAP_CODE["route"]
    assert m[nav.map_index(np.array([3, 2]))] == MAP_CODE["route"]
    assert m[nav.map_index(np.array([2, 3]))] == MAP_CODE["obstacle"]
    assert m[nav.map_index(np.array([7, 6]))] == MAP_CODE["target"]
    assert m[nav.map_index(np.array([5, 5]))] == MAP_CODE["available"]
    # Row 9 is 4 cells behind the start: x = -2, outside T_sa.
    assert (m[9] == MAP_CODE["outside"]).all()
    assert MAP_CODE["obstacle"] == -1.0 and MAP_CODE["available"] == 1.0


def test_recentring_at_t_cell_keeps_the_global_map():
    nav = make_nav(obstacles=[(4, 3)])
    for a in [F, F, L]:  # (4, 2) then (4, 3) is blocked
        nav.step(a)
    for a in [F] * 3 + [L] * 4:
        nav.step(a)
    assert nav.position.tolist() == [7, 6] and nav.steps == 10
    nav.new_decision_map()
    # The UAV is at m̂'s start cell again; bearing to ĝ (5, 6) now points along +y: forward +y, right +x.
    assert nav.heading == 1 and nav.right.tolist() == [1, 0]
    assert nav.map_index(nav.position) == (5, 4) and nav.steps == 0 and nav.decision_maps == 2
    m = nav.decision_map()
    assert m[nav.map_index(np.array([4, 3]))] == MAP_CODE["obstacle"]  # M survives the re-centring
    assert nav.map_index(np.array([3, 2])) == (9, 0) and m[9, 0] == MAP_CODE["route"]
    # New window: x in [3, 12], y in [2, 11]; closest cell to (12, 12) is (12, 11).
    assert nav.target.tolist() == [12, 11]


def test_target_distance_and_mask():
    nav = make_nav()
    # From (2, 2), T_cell (7, 6): F (3, 2) -> sqrt(16+16); B (1, 2) -> sqrt(36+16); L (2, 3) -> sqrt(25+9);
    # R (2, 1) -> sqrt(25+25).
    expected = np.sqrt([32, 52, 34, 50]).astype(np.float32)
    np.testing.assert_allclose(nav.target_distance(), expected, rtol=1e-6)
    assert nav.action_mask().tolist() == [True, False, True, False]  # B and R leave T_sa


def test_search_area_sizes():
    assert search_area_m2(100) == 5000 and search_area_m2(400) == 80000
    for d in (100, 400):
        side = EnvConfig(mission_distance=d, random_start=False).square_side
        assert abs(side * side - d * d / 2) / (d * d / 2) < 0.01  # 71² = 5041, 283² = 80089


def test_reward_table_and_actions_are_checked():
    assert RewardTable()(Outcome.REACHED) == 1.0
    with pytest.raises(ValueError, match="reward blocked must be a finite number"):
        RewardTable(blocked=float("nan"))
    with pytest.raises(ValueError, match=r"action must be one of 0 \(forward\).*got 7"):
        make_nav().step(7)


def test_a_boxed_in_uav_is_offered_every_move():
    # Start in T_sa's corner (2, 2): backward and right leave T_sa; forward and left are known obstacles.
    nav = make_nav(obstacles=[(3, 2), (2, 3)])
    assert nav.step(F).outcome == Outcome.BLOCKED and nav.step(L).outcome == Outcome.BLOCKED
    assert nav.action_mask().tolist() == [True, True, True, True]
    assert nav.step(R).outcome == Outcome.INVALID  # offered, and still punished


# --- solvable decision maps, sensing on arrival, visit counts -----------------------------------------------------
def _free_grid(obstacles, size=20):
    free = np.ones((size, size), dtype=bool)
    for c in obstacles:
        free[tuple(c)] = False
    return free


def test_paper_rule_may_pick_an_unreachable_t_cell_the_reachable_rule_does_not():
    # m̂ ∩ T_sa is x in [2, 7], y in [2, 6] (see test_layout_of_a_decision_map); the paper's T_cell is (7, 6).
    # A wall on x = 5 (all of y in [2, 6]) cuts the window: nothing at x >= 5 can be reached from (2, 2).
    wall = [(5, y) for y in range(2, 7)]
    paper = make_nav(obstacles=wall)
    assert paper.target.tolist() == [7, 6]
    blocked = {tuple(c) for c in wall}
    nav = Navigator((2, 2), (12, 12), probe=lambda c: tuple(int(v) for v in c) in blocked, free=_free_grid(wall))
    # Reachable: x in [2, 4], y in [2, 6]; closest to (12, 12) is (4, 6) (distance sqrt(64 + 36) = 10).
    assert nav.target.tolist() == [4, 6]
    assert nav.steps_to(nav.target) == 2 + 4  # 2 along x, 4 along y
    assert nav.steps_to(np.array([7, 6])) is None
    assert paper.steps_to(np.array([7, 6]), _free_grid(wall)) is None  # the paper's T_cell: no path


def test_sensing_on_arrival_records_blocked_neighbours():
    obstacles = [(2, 3), (4, 1), (4, 3)]
    blocked = {tuple(c) for c in obstacles}
    probe = lambda c: tuple(int(v) for v in c) in blocked  # noqa: E731
    bump_only = Navigator((2, 2), (12, 12), probe=probe)
    assert not bump_only.obstacles.any()
    nav = Navigator((2, 2), (12, 12), probe=probe, sense_neighbours=True)
    assert nav.is_known_obstacle(np.array([2, 3]))  # sensed at the start
    assert nav.action_mask().tolist() == [True, False, False, False]  # left is now P_o; backward leaves T_sa
    nav.step(F)
    nav.step(F)  # at (4, 2): (4, 3) is sensed; (4, 1) lies outside T_sa (y < 2) and is not recorded
    assert nav.is_known_obstacle(np.array([4, 3]))
    assert int(nav.obstacles.sum()) == 2


def test_sense_ahead_records_the_obstacles_of_the_cameras_wedge():
    # From (2, 2) towards (12, 12) the heading is +x and right is -y; the wedge two cells ahead holds forward
    # offsets 1 and 2 with |right offset| <= forward offset.
    blocked = {(3, 2), (4, 2), (4, 4), (3, 4), (5, 2)}
    probe = lambda c: tuple(int(v) for v in c) in blocked  # noqa: E731
    nav = Navigator((2, 2), (12, 12), probe=probe, sense_ahead=2)
    known = {c for c in blocked if nav.is_known_obstacle(np.array(c))}
    assert known == {(3, 2), (4, 2), (4, 4)}  # (3, 4) lies outside the 90° wedge, (5, 2) three cells ahead
    nav.step(L)  # to (2, 3): (3, 4) is now one ahead and one to the left
    assert nav.is_known_obstacle(np.array([3, 4])) and not nav.is_known_obstacle(np.array([5, 2]))
    with pytest.raises(ValueError, match=r"sense_ahead must be an int in \[0, 5\]; got 6"):
        Navigator((2, 2), (12, 12), probe=probe, sense_ahead=6)


def test_sense_ahead_in_sight_records_only_what_no_trunk_hides():
    # Heading +x from (2, 2), right is -y: (3, 3), one ahead and one to the left, hides (4, 4) on the same diagonal;
    # (4, 2), two straight ahead, is in sight. Through trunks all three are recorded; in the line of sight two.
    blocked = {(3, 3), (4, 4), (4, 2)}
    probe = lambda c: tuple(int(v) for v in c) in blocked  # noqa: E731
    through = Navigator((2, 2), (12, 12), probe=probe, sense_ahead=2)
    in_sight = Navigator((2, 2), (12, 12), probe=probe, sense_ahead=2, sense_ahead_in_sight=True)
    assert {c for c in blocked if through.is_known_obstacle(np.array(c))} == blocked
    assert {c for c in blocked if in_sight.is_known_obstacle(np.array(c))} == {(3, 3), (4, 2)}


class _EveryDraw:
    """A generator whose every draw is `value`: a noisy camera's reports worked out by hand."""

    def __init__(self, value: float) -> None:
        self.value = value

    def random(self) -> float:
        return self.value


def test_a_camera_of_chosen_quality_writes_m_by_the_evidence_of_its_looks():
    # The wedge of the test above, in sight: (3, 3), (3, 2) and (4, 2) are seen ((4, 4) and (4, 3) lie behind (3, 3),
    # the rest outside T_sa). Every draw 0.5: a camera at recall 0.6 and false positives 0.55 reports all three
    # blocked, and a blocked report is evidence for blocked (log(0.6 / 0.55) > 0): the free (3, 2) is written in as
    # a false positive. At recall 0.4 and false positives 0.3 it reports all three free (log(0.6 / 0.7) < 0): the
    # obstacles are missed. A neighbour the proximity sensor answered keeps its answer: (3, 2) stays free.
    blocked = {(3, 3), (4, 4), (4, 2)}
    probe = lambda c: tuple(int(v) for v in c) in blocked  # noqa: E731

    def known(noise, sense_neighbours=False):
        nav = Navigator((2, 2), (12, 12), probe=probe, sense_ahead=2, sense_ahead_in_sight=True,
                        sense_ahead_noise=noise, rng=_EveryDraw(0.5), sense_neighbours=sense_neighbours)
        return {(x, y) for x in range(2, 6) for y in range(2, 6) if nav.is_known_obstacle(np.array([x, y]))}

    assert known((0.6, 0.55)) == {(3, 3), (3, 2), (4, 2)}
    assert known((0.4, 0.3)) == set()
    assert known((0.6, 0.55), sense_neighbours=True) == {(3, 3), (4, 2)}
    assert known((1.0, 0.0)) == {(3, 3), (4, 2)}  # the perfect camera: no draws
    with pytest.raises(ValueError, match=r"sense_ahead_noise must be \(recall, false positive rate\) in \[0, 1\]"):
        Navigator((2, 2), (12, 12), probe=probe, sense_ahead=2, sense_ahead_noise=(1.5, 0.0))


def test_sense_ahead_sees_a_cell_an_animal_has_left_free_again():
    # An animal stands two cells ahead of (2, 2) (heading +x): the wedge records it. It walks on; from (2, 3) the
    # cell is two ahead and one to the right, inside the wedge again: seen free, M forgets it (only sensing can
    # free a known obstacle, since a masked policy never tries one).
    walking = {(4, 2)}
    nav = Navigator((2, 2), (12, 12), probe=lambda c: tuple(int(v) for v in c) in walking, sense_ahead=2)
    assert nav.is_known_obstacle(np.array([4, 2]))
    walking.clear()
    nav.step(L)
    assert nav.position.tolist() == [2, 3] and not nav.is_known_obstacle(np.array([4, 2]))


def test_visit_counts_in_the_decision_map():
    nav = make_nav()
    for a in (F, B, F, B):  # (2, 2) <-> (3, 2) twice
        nav.step(a)
    visits = nav.visit_map()
    assert visits[nav.map_index(np.array([2, 2]))] == 3  # the start, then two returns
    assert visits[nav.map_index(np.array([3, 2]))] == 2
    assert visits.sum() == 5 and visits.dtype == np.float32


def test_env_config_rejects_non_boolean_switches():
    for name in ("reachable_target", "sense_neighbours", "render"):
        with pytest.raises(ValueError, match=f"{name} must be true or false; got 'maybe'"):
            EnvConfig(**{name: "maybe"})


def test_visit_counts_restart_with_each_decision_map_while_the_route_persists():
    nav = make_nav()
    for a in (F, B, F):  # (2, 2) -> (3, 2) -> (2, 2) -> (3, 2)
        nav.step(a)
    nav.new_decision_map()  # e.g. after T_cell: the next m̂ around (3, 2)
    visits = nav.visit_map()
    assert visits.sum() == 1 and visits[nav.map_index(nav.position)] == 1
    assert nav.is_route(np.array([2, 2])) and nav.is_route(np.array([3, 2]))  # M keeps the route


def test_route_memory_decision_map_shows_only_the_route_flown_since_this_map_began():
    def flown(route_memory):  # (2, 2) -> (3, 2) -> (4, 2) in the first map, then a new m̂ around (4, 2)
        nav = Navigator((2, 2), (12, 12), probe=lambda c: False, route_memory=route_memory)
        nav.step(F)
        nav.step(F)
        nav.new_decision_map()
        return nav

    def move_to(nav, cell):  # the action that leads from the UAV's cell to the neighbour `cell` in m̂'s frame
        return next(a for a in Action if (nav.position + nav.move_vector(a) == cell).all())

    behind, here = np.array([3, 2]), np.array([4, 2])
    mission, local = flown("mission"), flown("decision_map")
    assert mission.position.tolist() == local.position.tolist() == [4, 2] and local.in_window(behind)
    # The whole mission's route (the earlier reading): medium grey, and flying back into it is a revisit (-0.25).
    assert mission.decision_map()[mission.map_index(behind)] == MAP_CODE["route"]
    back = mission.step(move_to(mission, behind))
    assert back.outcome is Outcome.REVISIT and back.reward == pytest.approx(-0.25)
    # This map's route only: the cell behind reads available, as in a training episode of one map, and costs -0.04.
    assert local.decision_map()[local.map_index(behind)] == MAP_CODE["available"]
    back = local.step(move_to(local, behind))
    assert back.outcome is Outcome.VALID and back.reward == pytest.approx(-0.04)
    # A cell flown in this map is route under both: returning to where the map began is a revisit.
    assert local.step(move_to(local, here)).outcome is Outcome.REVISIT
    assert local.is_route(here) and local.is_route(behind)


def test_route_memory_is_checked():
    with pytest.raises(ValueError, match="route_memory must be one of decision_map, mission; got 'global'"):
        EnvConfig(route_memory="global")
    with pytest.raises(ValueError, match="route_memory must be one of decision_map, mission; got 'map'"):
        Navigator((2, 2), (12, 12), probe=lambda c: False, route_memory="map")


# --- a mission's rules for a failed decision map: the loop limit and retargeting -------------------------------
def test_a_two_cell_loop_ends_the_decision_map_once_a_cell_is_entered_past_the_loop_limit():
    blocked = set()
    nav = Navigator((2, 2), (12, 12), probe=lambda c: tuple(int(v) for v in c) in blocked, loop_limit=3)
    # (2, 2) starts at 1 visit; F/B alternate (3, 2) and (2, 2): visits 1, 2, 2, 3, 3, then (2, 2) a 4th time.
    out = [nav.step(a) for a in (F, B, F, B, F, B)]
    assert [o.truncated for o in out] == [False] * 5 + [True]
    assert nav.steps == 6 and not out[-1].reached_target
    paper = make_nav()  # no loop limit: only max_steps (100) ends it
    assert not any(paper.step(a).truncated for a in (F, B) * 10)


def test_voided_moves_do_not_count_as_visits_towards_the_loop_limit():
    nav = Navigator((2, 2), (12, 12), probe=lambda c: False, loop_limit=1)
    out = [nav.step(B) for _ in range(5)]  # (1, 2) lies outside T_sa: invalid, the UAV stays on its 1 visit
    assert [o.outcome for o in out] == [Outcome.INVALID] * 5 and not any(o.truncated for o in out)


def test_a_failed_t_cell_is_not_chosen_again_with_retarget_failed():
    # m̂ ∩ T_sa is x in [2, 7], y in [2, 6]; T_cell (7, 6). The map fails at its step limit back on (2, 2).
    def failed(retarget):
        nav = Navigator((2, 2), (12, 12), probe=lambda c: False, max_steps=2, retarget_failed=retarget)
        assert nav.target.tolist() == [7, 6]
        assert [r.truncated for r in (nav.step(F), nav.step(B))] == [False, True]
        nav.new_decision_map()
        return nav

    assert failed(False).target.tolist() == [7, 6]  # the paper: the same m̂, the same T_cell
    nav = failed(True)
    # Left out (7, 6): (6, 6) and (7, 5) tie at sqrt(85) from ĝ; (6, 6) is closer to the UAV (sqrt(32) < sqrt(34)).
    assert nav.failed_targets == {(7, 6)} and nav.target.tolist() == [6, 6]


def test_retargeting_falls_back_to_a_failed_t_cell_when_no_other_cell_can_be_reached():
    # Walls leave (3, 2) the only cell the UAV at (2, 2) can reach: it stays T_cell after failing.
    walls = [(2, 3), (3, 3), (4, 2)]
    blocked = {tuple(c) for c in walls}
    nav = Navigator((2, 2), (12, 12), probe=lambda c: tuple(int(v) for v in c) in blocked, max_steps=1,
                    free=_free_grid(walls), retarget_failed=True)
    assert nav.target.tolist() == [3, 2]
    assert nav.step(B).truncated  # invalid (outside T_sa), and the step limit of 1
    nav.new_decision_map()
    assert nav.failed_targets == {(3, 2)} and nav.target.tolist() == [3, 2]


def test_loop_limit_and_retarget_failed_are_checked():
    with pytest.raises(ValueError, match="loop_limit must be null or an int >= 1; got 0"):
        EnvConfig(loop_limit=0)
    with pytest.raises(ValueError, match="retarget_failed must be true or false; got 'maybe'"):
        EnvConfig(retarget_failed="maybe")
    with pytest.raises(ValueError, match="loop_limit must be null or a positive int; got 0"):
        Navigator((2, 2), (12, 12), probe=lambda c: False, loop_limit=0)


def test_a_success_puts_the_failed_t_cells_back_so_the_goal_is_only_set_aside_for_a_detour():
    # ĝ = (5, 4) lies inside the first m̂ (forward +x, left +y), so it is T_cell; the map fails at its step limit.
    nav = Navigator((2, 2), (5, 4), probe=lambda c: False, max_steps=2, retarget_failed=True,
                    area=SearchArea(0, 0, 8, 8))
    assert nav.target.tolist() == [5, 4]
    assert [nav.step(F).truncated, nav.step(B).truncated] == [False, True]
    nav.new_decision_map()
    # ĝ left out: (4, 4), (5, 3), (6, 4), (5, 5) are 1 from it; (4, 4) is closest to the UAV (sqrt(8)).
    assert nav.failed_targets == {(5, 4)} and nav.target.tolist() == [4, 4]
    nav.max_steps = 100
    results = [nav.step(a) for a in (F, F, L, L)]  # (2, 2) -> (4, 2) -> (4, 4)
    assert results[-1].reached_target and nav.failed_targets == set()
    nav.new_decision_map()
    assert nav.target.tolist() == [5, 4]  # ĝ again, from the detour's end


def test_a_success_that_gets_no_closer_to_the_goal_keeps_the_failed_t_cells_aside():
    # The cycle this rule ends: fail a dead end's T_cells, hop to a cell no closer to ĝ, put them back, fail again.
    nav = Navigator((2, 2), (12, 12), probe=lambda c: False, max_steps=2, retarget_failed=True)
    assert [nav.step(F).truncated, nav.step(B).truncated] == [False, True]  # (3, 2) and back: T_cell (7, 6) failed
    assert nav.closest == pytest.approx(181 ** 0.5)  # (3, 2) is sqrt(9² + 10²) from ĝ
    nav.new_decision_map()
    assert nav.failed_targets == {(7, 6)} and nav.target.tolist() == [6, 6]
    # As when only cells off the way are left: T_cell (2, 3), sqrt(10² + 9²) from ĝ, no closer than (3, 2) was.
    nav.target = np.array([2, 3])
    nav.max_steps = 100
    assert nav.step(L).reached_target  # left of +x is +y
    assert nav.failed_targets == {(7, 6)}  # no progress: (7, 6) stays aside
    nav.new_decision_map()
    assert nav.target.tolist() != [7, 6]


def test_a_cell_an_animal_has_left_is_sensed_again_and_entered():
    # An animal stood on (3, 2) and (2, 3): both were bumped into and recorded. It walks on: the probe finds them
    # free now. Boxed in (the other two moves leave T_sa), the UAV is offered every move; the one it tries is
    # sensed again, entered, and no longer a known obstacle.
    walking = {(3, 2), (2, 3)}
    nav = Navigator((2, 2), (12, 12), probe=lambda cell: tuple(int(v) for v in cell) in walking)
    assert nav.step(F).outcome == Outcome.BLOCKED and nav.step(L).outcome == Outcome.BLOCKED
    assert nav.action_mask().tolist() == [True, True, True, True]
    walking.clear()
    assert nav.step(F).outcome == Outcome.VALID
    assert nav.position.tolist() == [3, 2] and not nav.is_known_obstacle(np.array([3, 2]))
    assert nav.is_known_obstacle(np.array([2, 3]))  # not tried again: still recorded


def test_sensing_on_arrival_clears_a_neighbour_an_animal_has_left():
    # An animal stands on (3, 3) when the UAV arrives beside it, then walks on: the next arrival beside it senses
    # the cell free and M forgets the obstacle (a masked policy never tries a known obstacle, so only this sensing
    # can free it: one S400 ended at the cap beside a ĝ an animal had crossed).
    walking = {(3, 3)}
    nav = Navigator((2, 2), (12, 12), probe=lambda cell: tuple(int(v) for v in cell) in walking,
                    sense_neighbours=True)
    nav.step(F)  # at (3, 2): (3, 3) is sensed and recorded
    assert nav.is_known_obstacle(np.array([3, 3]))
    walking.clear()
    nav.step(F)  # at (4, 2): (3, 3) is not a neighbour; still recorded
    assert nav.is_known_obstacle(np.array([3, 3]))
    nav.step(B)  # back at (3, 2), beside it again: sensed free, cleared
    assert not nav.is_known_obstacle(np.array([3, 3]))
    walking.add((4, 3))
    nav.step(F)  # a static obstacle stays recorded, arrival after arrival
    nav.step(B)
    nav.step(F)
    assert nav.is_known_obstacle(np.array([4, 3]))


def test_entering_the_goal_ends_the_mission_where_an_animal_had_moved_t_cell_off_it():
    # An animal stands on ĝ = (5, 4): the UAV bumps into it and T_cell moves beside ĝ, to (4, 4) (closest to ĝ;
    # the UAV's own (5, 3) is excluded). The animal walks on and the UAV enters ĝ: that is the goal reached, a
    # terminated decision map paying 1, not a free move past ĝ (drqn100-1's S400 flew on and began the mission
    # again from ŝ, twice).
    walking = {(5, 4)}
    nav = Navigator((2, 2), (5, 4), probe=lambda cell: tuple(int(v) for v in cell) in walking)
    for a in (F, F, F, L):  # (2, 2) -> (5, 2) -> (5, 3)
        assert nav.step(a).outcome == Outcome.VALID
    assert nav.step(L).outcome == Outcome.BLOCKED
    assert nav.target.tolist() == [4, 4]
    walking.clear()
    entered = nav.step(L)
    assert nav.position.tolist() == [5, 4]
    assert (entered.outcome, entered.reward, entered.reached_target, entered.reached_goal, entered.truncated) == (
        Outcome.REACHED, 1.0, True, True, False)


def _fly_to_targets(nav, free, maps):
    """Fly `maps` decision maps, each along a shortest path inside m̂ to its T_cell; the T_cells in order."""
    xs, ys = np.meshgrid(np.arange(free.shape[0]), np.arange(free.shape[1]), indexing="ij")
    targets = []
    for _ in range(maps):
        targets.append(tuple(int(v) for v in nav.target))
        outside, a = ~nav.in_window(np.stack([xs, ys], -1)), nav.area
        path = shortest_path(~free | outside, nav.position, nav.target, bounds=(a.x0, a.y0, a.x1, a.y1))
        moves = {tuple(nav.move_vector(a)): a for a in Action}
        for here, there in zip(path, path[1:]):
            result = nav.step(moves[(there[0] - here[0], there[1] - here[1])])
        assert result.reached_target
        if result.reached_goal:
            break
        nav.new_decision_map()
    return targets


def test_a_t_cell_reached_without_progress_is_set_aside_with_retarget_stalled():
    # A wall y = 6, x in [6, 12], across T_sa's east edge; ĝ (12, 12) beyond it. From (12, 5) forward is +y and
    # m̂ spans x in [8, 17] ∩ T_sa: no way round inside it, so the reachable cell closest to ĝ, the UAV's own
    # left out, is the neighbour (11, 5) (sqrt(50)); from there it is (12, 5) (7), no closer than the UAV had been.
    walls = [(x, 6) for x in range(6, 13)]
    free = _free_grid(walls)

    def nav(stalled):
        return Navigator((12, 5), (12, 12), probe=lambda c: False, area=SearchArea(0, 0, 12, 12), free=free,
                         retarget_failed=True, retarget_stalled=stalled)

    assert _fly_to_targets(nav(False), free, 6) == [(11, 5), (12, 5)] * 3  # rocks at the wall: every map "reached"
    stalled = nav(True)
    targets = _fly_to_targets(stalled, free, 40)
    # Each T_cell reached no closer is set aside, so the UAV walks west along the wall: (10, 5), sqrt(53), then
    # (9, 5), whose m̂ (x in [5, 14]) shows the gap at x = 5: T_cell (12, 10), 2 from ĝ, past the wall; then ĝ.
    assert targets == [(11, 5), (12, 5), (10, 5), (9, 5), (12, 10), (12, 12)]
    assert stalled.position.tolist() == [12, 12]
    assert stalled.failed_targets == set()  # progress put them back
