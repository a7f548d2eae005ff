"""The malformed corpus: each file has one mistake; its .expected holds the exact
first diagnostic: `code line:col message (hint)`. A file whose first line is
`# --machine NAME` is checked against that machine, as `digfuzz check --machine NAME`."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from digfuzz.dsl import load
from digfuzz.errors import DslError

CORPUS = Path(__file__).parent / "malformed"
FILES = sorted(CORPUS.glob("*.fz"))


def test_corpus_is_large_enough():
    assert len(FILES) >= 25


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_malformed_file_gives_its_expected_diagnostic(path):
    expected = path.with_suffix(".expected").read_text(encoding="utf-8").strip()
    machine = re.match(rb"# --machine (\S+)\n", path.read_bytes())
    with pytest.raises(DslError) as info:
        load(path, machine=machine.group(1).decode() if machine else None)
    d = info.value.first
    got = f"{d.code} {d.span.line}:{d.span.col} {d.message}" + (f" ({d.hint})" if d.hint else "")
    assert got == expected
    rendered = info.value.render()
    assert f"{path}:{d.span.line}:{d.span.col}: error:" in rendered
    assert "^" in rendered  # the source line with a caret under the culprit
