"""The shipped arm_digging ruleset (facts, an event, a counter, machine bindings) through
each format: refused by name without --strip-runtime; with it, FLL and FCL hold its outputs
exactly and FIS refuses the rules it cannot write (docs/interchange.md)."""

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


def test_fis_names_every_rule_it_cannot_write(arm):
    with pytest.raises(InterchangeError) as e:
        export_ruleset(arm, "fis", strip_runtime=True)
    refused = {d.message.split(":")[0].split(" reads")[0] for d in e.value.diagnostics}
    assert {"rule 3 over", "rule 7", "rule 18", "rule 22 scoop"} <= refused
