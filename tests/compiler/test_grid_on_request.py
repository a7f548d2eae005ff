"""`defuzzifier centroid N` (semantics.md §5.1): a piecewise-linear output integrated on N
midpoints on request, kernel and reference alike, within the grid's bound of the exact
closed form; the checker's refusals."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.compiler import compile_ruleset
from digfuzz.compiler import reference as ref
from digfuzz.dsl import check, format_ruleset, parse, parse_checked
from digfuzz.interchange import export_ruleset

TEXT = """ruleset r
input x in [0, 1] { lo = triangle(0, 0, 0.7) }
output y in [0, 2] default 0 defuzzifier DEFUZZ { a = triangle(0, 1, 2)  b = trapezoid(0.4, 0.8, 1.2, 1.8) }
output z in [0, 2] default 0 defuzzifier DEFUZZ_EXACT { a = triangle(0, 1, 2)  b = trapezoid(0.4, 0.8, 1.2, 1.8) }
block b {
  rule: if x is lo then y is a and z is a
  rule: if x is not lo then y is b and z is b
}
"""


def test_the_grid_on_request_matches_the_reference_and_nears_the_exact_form():
    rs = parse_checked(TEXT.replace("DEFUZZ_EXACT", "centroid").replace("DEFUZZ", "centroid 200"))
    assert parse(format_ruleset(rs)) == rs and rs.outputs[0].grid == 200
    kernel = compile_ruleset(rs, dtype="float64")
    assert [o.kind for o in kernel.static.outputs] == ["grid", "exact"]
    xs = np.linspace(0, 1, 9)
    _, y, _ = kernel.step_traced(kernel.init_state(len(xs)), xs[:, None])
    y = kernel.named(y)
    want = [ref.evaluate(rs, {"x": float(v)})[1]["y"] for v in xs]
    np.testing.assert_allclose(np.asarray(y["y"]), want, atol=1e-12)
    # the midpoint rule's error at the sets' kinks (§5.1): h^2 |slope jump| / 8 per cell
    h, jumps = 2 / 200, 8
    assert 0 < np.max(np.abs(np.asarray(y["y"]) - np.asarray(y["z"]))) <= jumps * h * h / 8
    assert "  defuzzifier: Centroid 200\n" in export_ruleset(rs, "fll")


@pytest.mark.parametrize(("defuzz", "code"), [("centroid 1", "bad-resolution"),
                                               ("tsukamoto 50", "grid-defuzzifier")])
def test_a_grid_needs_a_mamdani_integral_and_a_size(defuzz, code):
    text = TEXT.replace("DEFUZZ_EXACT", "centroid").replace("DEFUZZ", defuzz)
    assert code in {d.code for d in check(parse(text))}
