"""A*, path length and SPL on hand-built grids, with the numbers worked out by hand."""

import numpy as np
import pytest

from envs.metrics import flight_spl, path_length, shortest_path, shortest_path_length, spl


def wall_grid() -> np.ndarray:
    """5 × 5, indexed [x, y]; a wall at x = 1 for y = 0..3 leaves one gap at the top (y = 4).

        y=4  .  .  .  .  .
        y=3  .  #  .  .  .
        y=2  .  #  .  .  .
        y=1  .  #  .  .  .
        y=0  S  #  G  .  .
    """
    grid = np.zeros((5, 5), dtype=bool)
    grid[1, 0:4] = True
    return grid


def test_astar_goes_round_the_wall():
    path = shortest_path(wall_grid(), (0, 0), (2, 0))
    # Up the left side to the gap, across and down: 4 + 2 + 4 = 10 moves, 11 cells.
    assert path == [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (1, 4), (2, 4), (2, 3), (2, 2), (2, 1), (2, 0)]
    assert shortest_path_length(wall_grid(), (0, 0), (2, 0)) == 10.0
    assert path_length(path) == 10.0
    # Each step is one 4-connected move onto a free cell.
    steps = np.abs(np.diff(np.array(path), axis=0)).sum(1)
    assert (steps == 1).all() and not any(wall_grid()[c] for c in path)


def test_astar_on_an_open_grid_is_the_manhattan_distance():
    assert shortest_path_length(np.zeros((6, 6), bool), (0, 0), (5, 3)) == 8.0
    assert shortest_path(np.zeros((3, 3), bool), (1, 1), (1, 1)) == [(1, 1)]


def test_astar_reports_no_path():
    closed = wall_grid()
    closed[1, 4] = True  # the gap shut
    assert shortest_path(closed, (0, 0), (2, 0)) is None
    assert shortest_path_length(closed, (0, 0), (2, 0)) == float("inf")
    # Bounds that leave out the gap row (y <= 3) cut the only route, as T_sa would.
    assert shortest_path(wall_grid(), (0, 0), (2, 0), bounds=(0, 0, 4, 3)) is None
    assert shortest_path(wall_grid(), (0, 0), (1, 0)) is None  # the goal itself is an obstacle
    with pytest.raises(ValueError, match=r"goal \(9, 0\) lies outside the grid bounds"):
        shortest_path(wall_grid(), (0, 0), (9, 0))


def test_path_length_of_a_route_with_voided_moves():
    # A voided move leaves the UAV in place: the repeated cell adds nothing. 3 moves of 1 m.
    assert path_length([(0, 0), (0, 1), (0, 1), (1, 1), (1, 0)]) == 3.0
    assert path_length([(4, 4)]) == 0.0


def test_spl_by_hand():
    # Mission 1: success, l = 10, flew 12 -> 10/12. Mission 2: success on the shortest path -> 1.
    # Mission 3: failure -> 0, whatever it flew. SPL = (10/12 + 1 + 0) / 3 = 0.6111...
    assert spl([True, True, False], [10, 4, 6], [12, 4, 30]) == pytest.approx((10 / 12 + 1) / 3)
    # p below l cannot beat 1: the denominator is max(p, l).
    assert spl([True], [10], [8]) == 1.0
    # An unreachable goal is fine for a failed mission, not for a successful one.
    assert spl([False, True], [float("inf"), 2], [5, 4]) == pytest.approx(0.25)
    with pytest.raises(ValueError, match="finite shortest path"):
        spl([True], [float("inf")], [3])
    with pytest.raises(ValueError, match="equal-length"):
        spl([True, False], [1], [1])


def test_flight_spl_counts_blocked_moves_and_gives_the_path_figure_beside():
    # 564 m shortest; 935 moves flown, 225 of them blocked (the UAV stays), 710 m moved
    assert flight_spl(True, 564.0, 935, 710.0) == pytest.approx((564 / 935, 564 / 710))
    assert flight_spl(True, 10.0, 8, 8.0) == (1.0, 1.0)  # never above 1
    assert flight_spl(False, 10.0, 12, 12.0) == (0.0, 0.0)
