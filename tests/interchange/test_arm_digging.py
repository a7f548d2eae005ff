"""The shipped arm_digging ruleset (facts, an event, a counter, machine bindings) through
each format: refused by name without --strip-runtime; with it, FLL and FCL hold its outputs
exactly, and FIS writes nested rules as one row per conjunct and `not obstacle` with a term
it adds for "neither L nor LT" (docs/interchange.md)."""

from __future__ import annotations

import numpy as np
import pytest

import digfuzz
from digfuzz.compiler import reference as ref
from digfuzz.interchange import export_ruleset, import_text
from digfuzz.interchange.common import InterchangeError
from digfuzz.rulesets import path as ruleset_path


@pytest.fixture(scope="module")
def arm():
    return digfuzz.load(ruleset_path("arm_digging"))


@pytest.mark.parametrize("fmt", ["fll", "fis", "fcl"])
def test_without_strip_runtime_each_runtime_construct_is_named(arm, fmt):
    with pytest.raises(InterchangeError) as e:
        export_ruleset(arm, fmt)
    messages = [d.message for d in e.value.diagnostics]
    for construct in ("machine binding 'machine lab'", "role 'give_up = return_to_start'",
                      "sensor binding 'sensor arm.p_head' of input 'p3'",
                      "channel binding 'drives tip.dz' of output 'Δz'", "fact 'obstacle'",
                      "event 'return_to_start'", "counter 'tries'"):
        assert f"{fmt.upper()} has no {construct}" in messages
    assert all(d.span.line > 0 for d in e.value.diagnostics)


@pytest.mark.parametrize("fmt", ["fll", "fcl"])
def test_the_stripped_export_reimports_to_the_same_outputs(arm, fmt):
    text = export_ruleset(arm, fmt, strip_runtime=True)
    back = import_text(text, f"arm.{fmt}", fmt).ruleset
    assert not back.facts and not back.counters and len(back.rules) == len(arm.rules) - 4  # rules 2, 21, 23 (obstacle), 5 (the event)
    rows = np.random.default_rng(7).random((200, len(arm.inputs)))
    plan_a, plan_b = ref.prepare(arm), ref.prepare(back)
    for row in rows:
        x = {v.name: float(u) for v, u in zip(arm.inputs, row)}
        assert ref.evaluate(plan_a, x)[1] == ref.evaluate(plan_b, x)[1]


ROUNDING = 1e-12  # the closed form over a split rule's extra clip points (test_fis_split.py)


def test_fis_writes_not_obstacle_with_a_term_for_neither_l_nor_lt(arm):
    """Rules 14, 17 and 18 read `not obstacle`, whose disjunctive normal form holds the
    conjunct `p3 is not L and p3 is not LT and p4 is not LT`: 1 - max(mu_L, mu_LT) of p3,
    which no FIS row reads in one column. It is the max of two trapezoids reaching 1, LR
    and a new term rising to 1 at 0 and falling from 0.5 to 0 at 2/3 (fis_terms.py)."""
    notes = []
    text = export_ruleset(arm, "fis", strip_runtime=True, notes=notes)
    assert "MF8='not_L_not_LT':'trapmf',[0 0 0.5 0.6666666666666666]" in text
    assert [(n.code, n.severity, n.span.line) for n in notes] == [("fis-added-term", "warning", 26)]
    assert text.count("'not_L_not_LT'") == 1 and "NumMFs=8" in text  # p3's own 7 and it
    # rows: 3, 4, 13, 15, 16 three each ((p3 L and Δp3 L) or p3 LT or p4 LT); 7, 8, 22 two;
    # 1, 6, 9, 10, 11, 12, 19, 20 one each (11, 12, 20 one 'or' row of distinct inputs);
    # 14 and 17 three (two humps for the conjunct reading p3 twice, one row for the one with
    # Δp3), 18 four (it adds 'p3 is not L': both conjuncts read p3 twice)
    assert int(text.split("NumRules=")[1].split()[0]) == 5 * 3 + 3 * 2 + 8 + 3 + 3 + 4


def test_the_stripped_fis_export_has_the_fll_paths_outputs(arm):
    """Every rule goes out, nested ones as one FIS row per conjunct; the FIS and FLL round
    trips agree within the closed form's rounding over the split rows' clip points, and the
    new term's own formula (a few steps of 1 in its degree)."""
    text = export_ruleset(arm, "fis", strip_runtime=True)
    via_fis = ref.prepare(import_text(text, "arm.fis", "fis").ruleset)
    via_fll = ref.prepare(import_text(export_ruleset(arm, "fll", strip_runtime=True), "arm.fll",
                                      "fll").ruleset)
    rows = np.random.default_rng(7).random((300, len(arm.inputs)))
    p3 = [v.name for v in arm.inputs].index("p3")
    rows[:100, p3] = np.linspace(0, 1, 100)  # through both of not_L_not_LT's edges
    for row in rows:
        x = {v.name: float(u) for v, u in zip(arm.inputs, row)}
        want, got = ref.evaluate(via_fll, x)[1], ref.evaluate(via_fis, x)[1]
        assert got.keys() == want.keys()
        assert all(abs(got[k] - want[k]) <= ROUNDING for k in want), (x, got, want)


def test_the_20t_rulesets_not_obstacle_reads_two_neighbouring_terms_and_is_refused_for_fis():
    """Rule 24 adds `not (p4 is ST or p4 is SR)` to `not obstacle`: the min of the two
    complements dips to 0.5 where ST and SR cross, which no FIS term says. Rule 4 reads
    obstacle, whose rule 23 reads p4 is LT, and excludes the pinned bucket (p4 is LT): the
    same dip on p4's terms. Rule 27 (the try the counter counts) excludes both the arm short
    of relief (read as `p3 is somewhat LT`) and the pinned bucket, and its normal form reads
    p3 twice, once through a hedge no FIS term says."""
    t20 = digfuzz.load(ruleset_path("arm_digging_20t"))
    with pytest.raises(InterchangeError) as e:
        export_ruleset(t20, "fis", strip_runtime=True)
    refused = {int(d.message.split(":")[0].split()[1]) for d in e.value.diagnostics}
    assert refused == {4, 14, 17, 18, 27}
    by_rule = {int(d.message.split(":")[0].split()[1]): d.message for d in e.value.diagnostics}
    assert all("reads 'p4' twice" in by_rule[n] and "turns at 0.5 (x = 0.0833333)" in by_rule[n]
               for n in (14, 17, 18))
    assert "reads 'p4' twice" in by_rule[4] and "turns at 0.5 (x = 0.916667)" in by_rule[4]
    assert "reads 'p3' twice" in by_rule[27] and "'p3 is not somewhat LT' is no FIS term" in by_rule[27]


def test_fcl_refuses_the_20t_try_for_its_hedge_and_fll_writes_it():
    """FCL has no hedges: rule 27's `p3 is not somewhat LT` is refused with its position;
    FLL says it (`not somewhat LT`), as docs/interchange.md tells."""
    t20 = digfuzz.load(ruleset_path("arm_digging_20t"))
    with pytest.raises(InterchangeError) as e:
        export_ruleset(t20, "fcl", strip_runtime=True)
    (refusal,) = e.value.diagnostics
    assert "no hedge" in refusal.message and "'p3 is not somewhat LT'" in refusal.message
    text = ruleset_path("arm_digging_20t").read_text(encoding="utf-8").splitlines()
    line = text[refusal.span.line - 1]
    assert line.lstrip().startswith("rule 27 try:")
    assert line[refusal.span.col - 1:refusal.span.end_col - 1] == "p3 is somewhat LT"
    assert "somewhat" in export_ruleset(t20, "fll", strip_runtime=True)
