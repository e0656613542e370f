"""The paper's evaluation protocol (Tables test_sequence and visibility): Tests I–X flown one after another by a
trained agent that keeps learning online through the sequence, as the paper's models do.

Every test writes a mission directory under `<run dir>/sequence/NN-<test>/`; the tables are built from those
files afterwards (pipeline/reports.py), never from live objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pipeline.agent import Agent
from pipeline.mission import TEST_SEQUENCE, MissionReport, mission_spec
from pipeline.mission_recipe import fly, write_report

ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X")


def run_sequence(agent: Agent, out: Path, *, tests: Sequence[str] = TEST_SEQUENCE, mode: str = "multirotor",
                 seed: int = 0, learn: bool = True, max_decision_maps: int = 400, max_steps: int | None = None,
                 progress=None, bars: bool = False) -> list[MissionReport]:
    """Fly `tests` in order with `agent` (which learns from each mission when `learn`); write each report.

    `progress(name, report)` is called after each test; `bars` draws a progress bar over each test's decision maps.
    """
    specs = [mission_spec(name) for name in tests]  # unknown names fail before the first flight
    reports = []
    for index, spec in enumerate(specs):
        report = fly(agent, spec, mode=mode, seed=seed + index, learn=learn, max_decision_maps=max_decision_maps,
                     max_steps=max_steps, progress=bars)
        last = index == len(specs) - 1
        write_report(report, spec, agent, Path(out) / f"{index + 1:02d}-{spec.name}", frames=None,
                     save_checkpoint=last)
        reports.append(report)
        if progress is not None:
            progress(spec.name, report)
    return reports
