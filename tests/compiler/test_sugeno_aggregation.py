"""Sugeno outputs add the strengths of rules that share a term (semantics.md §5.2): a
zero-order 3x3 Takagi-Sugeno table with shared constants against the textbook formula
sum_r w_r z_r / sum_r w_r, in the kernel and in the reference interpreter."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref

# Nine rules, five constants: the anti-diagonals of the table share a consequent.
TABLE = (("z0", "z1", "z2"), ("z1", "z2", "z3"), ("z2", "z3", "z4"))
CONSTANTS = {"z0": 0.0, "z1": 0.2, "z2": 0.45, "z3": 0.8, "z4": 1.0}
LABELS = ("L", "M", "H")
PEAKS = (0.0, 0.5, 1.0)


def tsk_text(operators: str = "") -> str:
    rules = "\n".join(f"  rule: if x is {a} and y is {b} then z is {TABLE[i][j]}"
                      for i, a in enumerate(LABELS) for j, b in enumerate(LABELS))
    consts = "  ".join(f"{k} = constant({v})" for k, v in CONSTANTS.items())
    return (f"ruleset tsk\n{operators}\nterms lmh = uniform L M H\n"
            "input x in [0, 1] uses lmh\ninput y in [0, 1] uses lmh\n"
            f"output z in [0, 1] default 0 {{ {consts} }}\nblock table {{\n{rules}\n}}\n")


def triangle_degrees(v: float) -> list[float]:
    """The three uniform triangles on [0, 1] (semantics.md §2), written out."""
    return [max(0.0, 1.0 - abs(v - p) / 0.5) for p in PEAKS]


def textbook(x: float, y: float) -> float:
    mx, my = triangle_degrees(x), triangle_degrees(y)
    w = [min(mx[i], my[j]) for i in range(3) for j in range(3)]
    z = [CONSTANTS[TABLE[i][j]] for i in range(3) for j in range(3)]
    return sum(wr * zr for wr, zr in zip(w, z)) / sum(w)


GRID = [(float(a), float(b)) for a in np.linspace(0, 1, 41) for b in np.linspace(0, 1, 41)]


def test_the_textbook_weighted_average_by_default_in_the_reference():
    rs = digfuzz.parse(tsk_text())
    plan = ref.prepare(rs)
    got = np.array([ref.evaluate(plan, {"x": a, "y": b})[1]["z"] for a, b in GRID])
    want = np.array([textbook(a, b) for a, b in GRID])
    assert np.max(np.abs(got - want)) < 1e-12


def test_the_textbook_weighted_average_by_default_in_the_kernel():
    kernel = compile_ruleset(digfuzz.parse(tsk_text()), dtype="float64")
    got = np.asarray(kernel({"x": [a for a, _ in GRID], "y": [b for _, b in GRID]})["z"])
    want = np.array([textbook(a, b) for a, b in GRID])
    assert np.max(np.abs(got - want)) < 1e-12


def test_a_written_max_merges_shared_terms_and_draws_a_warning():
    text = tsk_text("operators { aggregation = max }")
    rs = digfuzz.parse(text)
    warnings = [d for d in digfuzz.dsl.check(rs) if d.code == "sugeno-aggregation"]
    assert len(warnings) == 1 and warnings[0].span.line == 2
    assert "'z'" in warnings[0].message and "max" in warnings[0].message
    kernel = compile_ruleset(rs, dtype="float64")
    got = np.asarray(kernel({"x": [a for a, _ in GRID], "y": [b for _, b in GRID]})["z"])
    want = np.array([textbook(a, b) for a, b in GRID])
    plan = ref.prepare(rs)
    refs = np.array([ref.evaluate(plan, {"x": a, "y": b})[1]["z"] for a, b in GRID])
    assert np.max(np.abs(got - refs)) < 1e-12
    # max is what the setting says, and it is not the textbook's value
    assert np.max(np.abs(got - want)) > 1e-2


@pytest.mark.parametrize("operators", ["", "operators { aggregation = unbounded_sum }"])
def test_no_warning_for_the_sum(operators):
    rs = digfuzz.parse(tsk_text(operators))
    assert not [d for d in digfuzz.dsl.check(rs) if d.code == "sugeno-aggregation"]


def test_mamdani_outputs_and_facts_keep_max_by_default():
    text = ("ruleset m\ninput x in [0, 1] { a = right_shoulder(0, 1) }\n"
            "output y in [0, 1] default 0 { k = constant(1) }\n"
            "event e above 0.7\n"
            "block b {\n  rule: if x is a then e\n  rule: if x is a then e\n"
            "  rule: if x is a then y is k\n}\n")
    rs = digfuzz.parse(text)
    kernel = compile_ruleset(rs, dtype="float64")
    _, _, trace = kernel.step_traced(kernel.init_state(1), {"x": [0.5]})
    # two rules at 0.5 each: max gives 0.5 < 0.7 (a sum would raise the event)
    assert not bool(np.asarray(trace.events)[0, 0])
    assert not ref.evaluate(rs, {"x": 0.5})[2]["events"][0]
