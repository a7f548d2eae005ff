"""The shipped arm_digging ruleset (facts, an event, a counter, machine bindings) through
each format: refused by name without --strip-runtime; with it, FLL and FCL hold its outputs
exactly, FIS writes nested rules as one row per conjunct and refuses by name the three rules
no FIS row can say (docs/interchange.md)."""

from __future__ import annotations

from dataclasses import replace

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


# The rules reading `not obstacle`: its DNF has the conjunct `p3 is not L and p3 is not LT
# and p4 is not LT`, 1 - max(mu_L, mu_LT) of one input, which no FIS row (one column per
# input) and no MATLAB shape can say.
FIS_REFUSED = {14, 17, 18}
ROUNDING = 1e-12  # the closed form over a split rule's extra clip points (test_fis_split.py)


def test_fis_names_every_rule_it_cannot_write(arm):
    with pytest.raises(InterchangeError) as e:
        export_ruleset(arm, "fis", strip_runtime=True)
    refused = {int(d.message.split(":")[0].split()[1]) for d in e.value.diagnostics}
    assert refused == FIS_REFUSED
    assert all("reads 'p3' twice ('p3 is not L', 'p3 is not LT')" in d.message
               and d.span.line > 0 for d in e.value.diagnostics)


def without(rs, numbers):
    blocks = tuple(replace(b, rules=tuple(r for r in b.rules if r.number not in numbers))
                   for b in rs.blocks)
    return replace(rs, blocks=blocks)


def test_the_rest_exports_to_fis_as_split_rows_with_the_fll_paths_outputs(arm):
    """Nested rules and rules reading an input twice (3, 4, 7, 8, 13, 15, 16, 22) go out
    as one FIS row per conjunct; the FIS and FLL round trips agree."""
    rest = without(arm, FIS_REFUSED)
    text = export_ruleset(rest, "fis", strip_runtime=True)
    # rows: 3, 4, 13, 15, 16 three each ((p3 L and Δp3 L) or p3 LT or p4 LT); 7, 8, 22 two;
    # 1, 6, 9, 10, 11, 12, 19, 20 one each (11, 12, 20 one 'or' row of distinct inputs)
    assert int(text.split("NumRules=")[1].split()[0]) == 5 * 3 + 3 * 2 + 8
    via_fis = ref.prepare(import_text(text, "arm.fis", "fis").ruleset)
    via_fll = ref.prepare(import_text(export_ruleset(rest, "fll", strip_runtime=True), "arm.fll",
                                      "fll").ruleset)
    for row in np.random.default_rng(7).random((200, len(arm.inputs))):
        x = {v.name: float(u) for v, u in zip(arm.inputs, row)}
        want, got = ref.evaluate(via_fll, x)[1], ref.evaluate(via_fis, x)[1]
        assert got.keys() == want.keys()
        assert all(abs(got[k] - want[k]) <= ROUNDING for k in want), (x, got, want)
