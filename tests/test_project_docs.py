"""The documentation says what the code does."""

from __future__ import annotations

from colcos_experiments import paramdoc
from support import ROOT


def test_parameter_tables_in_docs_match_the_settings_records():
    text = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert paramdoc.tables() in text, "regenerate with: python -m colcos_experiments.paramdoc --write"


def test_readme_shows_the_two_commands_first():
    lines = [line for line in (ROOT / "README.md").read_text().splitlines() if line.startswith("./")]
    assert [line.split()[0] for line in lines[:2]] == ["./run.sh", "./test.sh"]
