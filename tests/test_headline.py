"""The README's headline table is the archive's: recomputed from docs/protocol/ and compared cell for cell."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline.evaluation.headline import headline_markdown, headline_rows, paper_spl, readme_block

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_readme_headline_is_the_archived_records():
    block = readme_block(README.read_text())
    assert block, "README.md lost its headline block (python -m pipeline.evaluation.headline prints it)"
    assert block == headline_markdown(), "README.md's headline differs from the archive: paste the module's output"


def test_the_headline_names_a_file_for_every_figure_and_reads_the_archive():
    rows = {measure: (canopy, source) for measure, canopy, source, _ in headline_rows()}
    assert all(source.startswith("docs/protocol/") for _, source in rows.values())
    # docs/protocol/standard/tables/test_sizes.csv, DDQN* I F100: three seeds' SPL by the moves flown
    assert rows["the earlier record: Test I (F100), DDQN*: SPL over 3 seeds"][0] == "0.567 ± 0.387"


def test_the_papers_flights_as_spl_by_hand():
    # Table test_sizes, DDQN F100: 221 predictions + 11 random moves against 141; F400: 749 + 37 against 566
    assert paper_spl("F100", "ddqn") == pytest.approx(141 / 232)
    assert paper_spl("F400", "ddqn") == pytest.approx(566 / 786)
