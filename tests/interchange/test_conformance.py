"""fuzzylite's 61 example engines and their recorded outputs against digfuzz's import:
every example matches within the bounds of tests/interchange/conformance.py or is refused
naming what digfuzz lacks, and docs/interchange.md holds the table. Needs pyfuzzylite
(`make conformance` installs it); about 40 s, so it runs with -m slow."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.interchange import conformance

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(conformance.examples_dir() is None, reason="pyfuzzylite is not installed"),
]

DOC = Path(__file__).resolve().parents[2] / "docs" / "interchange.md"
BEGIN, END = "<!-- conformance:begin -->", "<!-- conformance:end -->"


@pytest.fixture(scope="module")
def outcomes():
    return conformance.outcomes()


def test_there_are_the_61_examples(outcomes):
    assert len(outcomes) == 61


def test_every_example_matches_or_names_what_digfuzz_lacks(outcomes):
    assert [o for o in outcomes if o.verdict.startswith("mismatch")] == []
    assert all(o.verdict == "match" or o.verdict.startswith("unsupported: ") for o in outcomes)
    assert sum(o.verdict == "match" for o in outcomes) == 61


def test_the_documented_table_is_the_measured_one(outcomes):
    text = DOC.read_text(encoding="utf-8")
    table = text.split(BEGIN)[1].split(END)[0].strip()
    assert table == conformance.markdown(outcomes)


def test_fuzzylite_runs_the_exported_arm_digging_like_digfuzz():
    import fuzzylite as fl

    import digfuzz
    from digfuzz.compiler import compile_ruleset
    from digfuzz.interchange import export_ruleset
    from digfuzz.rulesets import path

    rs = digfuzz.load(path("arm_digging"))
    engine = fl.FllImporter().from_string(export_ruleset(rs, "fll", strip_runtime=True))
    x = np.random.default_rng(3).random((500, len(rs.inputs)))
    for var, column in zip(engine.input_variables, x.T):
        var.value = column
    engine.process()
    want = np.stack([np.asarray(v.value) for v in engine.output_variables], axis=1)
    y = compile_ruleset(rs, dtype="float64")(x)
    got = np.stack([np.asarray(y[v.name]) for v in rs.outputs], axis=1)
    width = np.array([v.universe.hi - v.universe.lo for v in rs.outputs])
    assert np.all(np.abs(got - want) <= conformance.MAMDANI_BOUND * width)
