"""benchmarks/weather_pairs.py's tables: each weather against the clear flight of the same draw, heavier against
lighter, with the numbers worked out by hand."""

import sys

sys.path.insert(0, "benchmarks")
from weather_pairs import mean_ci, tables  # noqa: E402


def _row(draw, weather, steps, route):
    return {"draw": draw, "weather": weather, "steps": steps, "spl": 100 / steps, "success": True,
            "route": [[0, 0], route]}


ROWS = [
    _row(0, "none", 100, [1, 0]), _row(0, "fog15", 110, [2, 0]), _row(0, "fog30", 120, [3, 0]),
    _row(1, "none", 100, [1, 0]), _row(1, "fog15", 100, [1, 0]), _row(1, "fog30", 90, [4, 0]),
    _row(2, "none", 110, [1, 0]), _row(2, "fog15", 130, [5, 0]), _row(2, "fog30", 130, [5, 0]),
    _row(3, "fog15", 999, [9, 9]),  # no clear flight in draw 3: not a pair, left out
]


def test_mean_and_student_t_half_width():
    # [10, 0, 20]: mean 10, sd 10, t(0.975, 2) = 4.3027 -> 4.3027 * 10 / sqrt(3) = 24.84
    mean, half = mean_ci([10, 0, 20])
    assert mean == 10 and abs(half - 24.84) < 0.01


def test_weather_against_clear_and_heavy_against_light_by_draw():
    lines = tables(ROWS, ["none", "fog15", "fog30"]).splitlines()
    # clear: 100, 100, 110 -> 103.3, sd 5.77 -> ± 14.3
    assert lines[2].startswith("| clear | 3 | 103 ± 14 |")
    # fog15 - clear per draw: +10, 0, +20 (mean 10 ± 24.8); 2 of 3 cost more; draw 1 flew the clear route
    assert lines[3].startswith("| fog15 | 3 | 113 ± 38 | +10.0 ± 24.8 | 2/3 | 2/3 |")
    # fog30 - fog15 per draw: +10, -10, 0; heavier costs more in 1 of 3; draw 2 flew one route in both
    assert lines[-1] == "| fog30 − fog15 | 3 | +0.0 ± 24.8 | 1/3 | 1/3 |"
