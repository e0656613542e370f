"""The README's headline table, computed from the archived records rather than typed: the main job's three seeds
(docs/protocol/planning/, issue 44's measurements), the standard protocol's records with the flight budget
(`PROTOCOL_RECORDS`: docs/protocol/standard-v5/, the defaults before the camera trained across weathers, back to
the distance plane's, standard-v2/), and
its earlier record (docs/protocol/standard/).

    python -m pipeline.evaluation.headline     # prints the table; tests/test_headline.py holds the README to it

Every cell names the file it comes from. The paper's SPL is what its Table test_sizes' moves give against the
shortest 4-connected path, 141 moves at 100 m and 566 at 400 m (docs/results.md, "What F100 SPL measures").
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from pipeline.evaluation import paper_numbers as paper
from pipeline.evaluation.reports import METHOD_NAMES, METHOD_ORDER, TEST_ROMAN

ARCHIVE = Path(__file__).resolve().parents[2] / "docs" / "protocol"
MAIN_JOB = "F"  # the main job at today's defaults, trained at 54a9817 (sensed_free, the camera trained across weathers)
MAIN_JOB_SEEDS = (0, 1, 2)
MAIN_JOB_RUNS = tuple(f"img-{MAIN_JOB}-{s}" for s in MAIN_JOB_SEEDS)  # `python recipes/eddqn_forest.py seed=<s>`
MAIN_JOB_FLIGHTS = tuple(f"{MAIN_JOB}-{s}.json" for s in MAIN_JOB_SEEDS)  # benchmarks/planning_gap.py on each run
MAIN_JOB_CPU = "AMD EPYC 2.6 GHz"
MAIN_JOB_LOAD = "three trainings side by side with one or two flight jobs, on two cores"  # what its minutes ran beside
PROTOCOL_CPU = "AMD EPYC 2.0 GHz"
PAPER_SHORTEST = {"F100": 141, "F400": 566}
BEGIN, END = "<!-- headline: python -m pipeline.evaluation.headline -->", "<!-- /headline -->"
COMPLETED, MEAN_SPL = "tests completed per seed (ours / paper, of 10)", "SPL (mean of the tests flown)"  # summary.csv


def paper_spl(test: str, method: str) -> float:
    """The paper's flight as SPL: the shortest path over its moves (Predictions + Random)."""
    _, _, predictions, _, random = paper.MISSIONS[test][method]
    return PAPER_SHORTEST[test] / (predictions + random)


def _paper_band(test: str) -> str:
    spls = {m: paper_spl(test, m) for m in METHOD_ORDER}
    low, high = min(spls, key=spls.get), max(spls, key=spls.get)
    return (f"{spls[low]:.2f}–{spls[high]:.2f} over its five approaches ({METHOD_NAMES[high]} {spls[high]:.2f}, "
            f"{METHOD_NAMES[low]} {spls[low]:.2f})")


def _table(name: str, record: str = "standard") -> list[dict]:
    with open(ARCHIVE / record / "tables" / f"{name}.csv") as f:
        return list(csv.DictReader(f))


def _cell(name: str, column: str, record: str = "standard", **match: str) -> str:
    [row] = [r for r in _table(name, record) if all(r[k] == v for k, v in match.items())]
    return row[column]


def _main_job() -> tuple[list[dict], dict[str, dict[str, list[float]]]]:
    runs = [json.loads((ARCHIVE / "planning" / "runs" / r / "summary.json").read_text()) for r in MAIN_JOB_RUNS]
    spl: dict[str, dict[str, list[float]]] = {}
    for name in MAIN_JOB_FLIGHTS:
        [rows] = [rows for run, rows in json.loads((ARCHIVE / "planning" / name).read_text()).items()
                  if Path(run).name in MAIN_JOB_RUNS]
        for arm, missions in rows.items():
            for mission, flights in missions.items():
                spl.setdefault(arm, {}).setdefault(mission, []).append(float(np.mean([f["spl"] for f in flights])))
    return runs, spl


def _thousands(n: int) -> str:
    return f"{n:,}".replace(",", " ")


def _span(values, digits: int = 3, scale: float = 1.0) -> str:
    low, high = min(values) * scale, max(values) * scale
    return f"{low:.{digits}f}" if f"{low:.{digits}f}" == f"{high:.{digits}f}" else f"{low:.{digits}f}–{high:.{digits}f}"


PROTOCOL_RECORDS = (("standard-v5", "the defaults of 5426716 (the camera trained in clear weather, no `sensed_free`)"),
                    ("standard-v4", "the same defaults, the multirotor camera fixed to the body"),
                    ("standard-v2", "the distance plane's defaults"))
"""The standard protocol's records with the flight budget, newest first: (docs/protocol/<record>, what it flew)."""


def _protocol_rows(record: str, defaults: str) -> list[tuple[str, str, str, str]]:
    """Each finished approach's tests completed and mean SPL, then DDQN*'s F100, F400 and S400, from `record`."""
    tables = f"docs/protocol/{record}/tables/"

    def ddqn(table: str, column: str, test: str) -> str:  # DDQN*'s row of `test`
        return _cell(table, column, record=record, Method="DDQN*", Test=f"{TEST_ROMAN[test]} {test}")

    rows = []
    for row in _table("summary", record):  # each approach whose jobs have finished, in the table's order
        approach, completed = row["Approach"], row[COMPLETED].split(" / ")
        seeds = f"{row['seeds']} seed{'' if row['seeds'] == '1' else 's'}"
        rows.append((f"Tests I–X, {defaults} ({approach}, {seeds}, the 50-minute flight budget): tests completed "
                     "per seed, of 10; SPL, mean of the ten", f"{completed[0]}; {row[MEAN_SPL]}",
                     f"{tables}summary.csv ({MAIN_JOB_CPU})", f"{approach} {completed[1]}"))
    for test, table in (("F100", "test_sizes"), ("F400", "test_sizes"), ("S400", "test_domains")):
        cell = ddqn(table, "SPL", test)
        if test == "S400":
            cell += (f"; by path {ddqn(table, 'SPL by path', test)}, {ddqn(table, 'collisions', test)} collisions "
                     "with the animals")
        rows.append((f"Test {TEST_ROMAN[test]} ({test}), {defaults}, DDQN*: SPL", cell, f"{tables}{table}.csv",
                     f"DDQN* {paper_spl(test, 'ddqn'):.2f}" if test in PAPER_SHORTEST else "–"))
    return rows


def headline_rows() -> list[tuple[str, str, str, str]]:
    """(measure, canopy, from, the paper) rows."""
    runs, spl = _main_job()
    seeds = ",".join(map(str, MAIN_JOB_SEEDS))
    summaries = f"docs/protocol/planning/runs/img-{MAIN_JOB}-{{{seeds}}}/summary.json"
    flights = f"docs/protocol/planning/{MAIN_JOB}-{{{seeds}}}.json"
    steps = [r["env_steps_to_criterion"] for r in runs]
    minutes = [r["time_s"] / 60 for r in runs]
    rows = [
        ("main job (`python recipes/eddqn_forest.py seed=<0,1,2>`, DDQN*): the criterion, 50 decision maps in a "
         "row", f"{sum(r['reached_criterion'] for r in runs)} of {len(runs)} seeds, after {_thousands(min(steps))}–"
         f"{_thousands(max(steps))} env steps; the whole job {_span(minutes, 0)} min",
         f"{summaries} ({MAIN_JOB_CPU}, {MAIN_JOB_LOAD})",
         "its stop rule; Table training_forest gives times, not steps"),
        ("main job: greedy success on an unseen forest (200 decision maps, ε = 0), path ratio",
         f"{_span([r['evaluation']['success_rate'] for r in runs], 1, 100)} %, "
         f"{_span([r['evaluation']['path_ratio'] for r in runs], 2)}", summaries, "not measured"),
    ]
    for test in ("F100", "F400"):
        model = spl["model"][test]
        rows.append((f"main job: {test} SPL (computer-vision mode, frozen, ε 0.05, 5 draws per seed)",
                     f"{np.mean(model):.3f} (seeds " + " / ".join(f"{v:.3f}" for v in model) + ")", flights,
                     _paper_band(test)))
    rows.append(("the same flights: a grey frame in place of the camera; the free-space planner (BFS over m̂)",
                 " · ".join(f"{t} {np.mean(spl['grey frame'][t]):.3f}; {np.mean(spl['planner, sense_ahead=0'][t]):.3f}"
                            for t in ("F100", "F400")), flights, "–"))
    for record, defaults in PROTOCOL_RECORDS:
        rows += _protocol_rows(record, defaults)
    protocol = "docs/protocol/standard/tables/"
    rows.append(("Tests I–X, the earlier record (`recipes/paper_tables.py preset=standard`: multirotor, learning "
                 "online; models trained before issue 44's defaults, no flight budget): tests completed per seed, "
                 "of 10",
                 ", ".join(f"{METHOD_NAMES[m]} {_cell('summary', COMPLETED, Approach=METHOD_NAMES[m]).split(' / ')[0]}"
                           for m in METHOD_ORDER),
                 f"{protocol}summary.csv ({PROTOCOL_CPU})",
                 ", ".join(f"{METHOD_NAMES[m]} {_cell('summary', COMPLETED, Approach=METHOD_NAMES[m]).split(' / ')[1]}"
                           for m in METHOD_ORDER)))
    rows.append(("the earlier record: SPL, mean of the ten tests (by the moves flown)",
                 ", ".join(f"{METHOD_NAMES[m]} {_cell('summary', MEAN_SPL, Approach=METHOD_NAMES[m])}"
                           for m in METHOD_ORDER), f"{protocol}summary.csv", "–"))
    for test, roman in (("F100", "I"), ("F400", "II")):
        rows.append((f"the earlier record: Test {roman} ({test}), DDQN*: SPL over 3 seeds",
                     _cell("test_sizes", "SPL", Method="DDQN*", Test=f"{roman} {test}"),
                     f"{protocol}test_sizes.csv", f"DDQN* {paper_spl(test, 'ddqn'):.2f}"))
    rows.append(("the earlier record: EDDQN as written (`algo=eddqn`), the criterion in training",
                 "reached by " + _cell("training_forest", "criterion reached", Approach="EDDQN"),
                 f"{protocol}training_forest.csv", "the paper's proposed method"))
    return rows


def headline_markdown() -> str:
    lines = [BEGIN, "| measure | canopy | from | the paper |", "|---|---|---|---|"]
    lines += [f"| {' | '.join(row)} |" for row in headline_rows()]
    return "\n".join([*lines, END])


def readme_block(text: str) -> str:
    """The headline block of a README's text, markers included ('' when it has none)."""
    if BEGIN not in text or END not in text:
        return ""
    return text[text.index(BEGIN):text.index(END) + len(END)]


if __name__ == "__main__":
    print(headline_markdown())
