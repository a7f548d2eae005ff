"""docs/language.md, "Machines and bindings": its unit table is the vocabulary, generated
(`python -m digfuzz.contract units`), and its table lists every contract code."""

from __future__ import annotations

from pathlib import Path


LANGUAGE = Path(__file__).resolve().parents[2] / "docs" / "language.md"


def test_the_docs_unit_table_is_the_vocabulary():
    from digfuzz.contract import units

    text = LANGUAGE.read_text(encoding="utf-8")
    begin, end = "<!-- unit-table:begin -->\n", "\n<!-- unit-table:end -->"
    shown = text[text.index(begin) + len(begin):text.index(end)]
    assert shown == units.markdown_table(), "run: python -m digfuzz.contract units"
    assert len(shown.splitlines()) == 2 + len(units.UNITS)


def test_every_contract_code_is_in_the_docs_table():
    from digfuzz.dsl.check_contract import CODES

    section = LANGUAGE.read_text(encoding="utf-8").split("## 8. Machines and bindings")[1]
    assert [c for c in CODES if f"| `{c}`" not in section] == []
