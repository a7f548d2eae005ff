"""Lowering at scale: a 1500-fact chain compiles, explains and agrees with the reference
(no recursion over facts anywhere), and the exact outputs' static layout is linear in
its size (vectorised, the same as its scalar definition), with a positioned limit where
the crossing candidates would not fit in memory."""

from __future__ import annotations

import contextlib
import importlib
import io
import random

import numpy as np
import pytest

from digfuzz.cli import main
from digfuzz.compiler import compile_ruleset, lower
from digfuzz.compiler.reference import evaluate
from digfuzz.compiler.static import CellLayout
from digfuzz.dsl import load, parse_checked
from digfuzz.errors import CompileError

lowering = importlib.import_module("digfuzz.compiler.lower")  # the module, not the function

ROW = {"x": 0.7}


def chain(n: int) -> str:
    """f0 from x; f_i = f_(i-1) for even i, not f_(i-1) for odd i (so the order matters);
    the rule reading the last fact comes first in the file (the deepest walk)."""
    lines = ["ruleset chain", "input x in [0, 1] { L = triangle(0, 1, 1) }",
             "output y in [0, 1] default 0 { M = triangle(0, 0.2, 1) }"]
    lines += [f"fact f{i}" for i in range(n)]
    lines += ["block b {", f"  rule: if f{n - 1} then y is M"]
    lines += [f"  rule: if {'not ' if i % 2 else ''}f{i - 1} then f{i}" for i in range(n - 1, 0, -1)]
    lines += ["  rule: if x is L then f0", "}"]
    return "\n".join(lines) + "\n"


def run(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def chain_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("chain") / "chain.fz"
    path.write_text(chain(1500), encoding="utf-8")
    return path


def test_a_1500_fact_chain_compiles_and_explains(chain_file, tmp_path):
    """It was a RecursionError (lower.rule_levels) in both."""
    rc, text, err = run(["explain", str(chain_file), "--stage", "ir"])
    assert rc == 0, err
    assert "L1500 r0 [" in text and "fact 1499 'f1499' <- rules [1]" in text
    rc, text, err = run(["compile", str(chain_file), "-o", str(tmp_path / "chain.py")])
    assert rc == 0 and "internal error" not in err, err
    assert (tmp_path / "chain.py").stat().st_size > 0
    ir = lower(load(chain_file))
    assert len(ir.static.levels) == 1501  # one fact per level
    assert ir.static.order[:2] == (1500, 1499) and ir.static.order[-1] == 0


def test_the_chain_agrees_with_the_reference_on_a_row(chain_file):
    _, outputs, trace = evaluate(load(chain_file), ROW)
    expected = [0.7]
    for i in range(1, 1500):
        expected.append(1 - expected[-1] if i % 2 else expected[-1])
    np.testing.assert_allclose(trace["facts"], expected, atol=1e-12)
    assert expected[1499] == pytest.approx(0.7)  # so y is what `if x is L` gives
    one_rule = parse_checked("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n"
                             "output y in [0, 1] default 0 { M = triangle(0, 0.2, 1) }\n"
                             "block b {\n  rule: if x is L then y is M\n}\n")
    assert outputs["y"] == pytest.approx(evaluate(one_rule, ROW)[1]["y"], abs=1e-12)


def test_a_short_chain_kernel_matches_the_reference():
    ruleset = parse_checked(chain(31), "chain31.fz")
    kernel = compile_ruleset(ruleset, dtype="float64")
    _, outputs, trace = kernel.step_traced(kernel.init_state(1), np.array([[ROW["x"]]]))
    outputs = kernel.named(outputs)
    _, ref, ref_trace = evaluate(ruleset, ROW)
    assert float(outputs["y"][0]) == pytest.approx(ref["y"], abs=1e-9)
    np.testing.assert_allclose(np.asarray(trace.facts)[0], ref_trace["facts"], atol=1e-12)


@pytest.mark.slow
def test_the_1500_fact_chain_kernel_matches_the_reference(chain_file):
    """The kernel's step itself at one row (~20 s of XLA compile; the padded 16-row tile of
    Kernel.step compiles far slower at this depth: see the report in benchmarks/README.md)."""
    import jax

    from digfuzz.compiler import kernel_core

    ruleset = load(chain_file)
    kernel = compile_ruleset(ruleset, dtype="float64")
    step = jax.jit(kernel_core.make_step(kernel.static, False))
    _, outputs, _ = step(kernel.params, kernel.init_state(1), np.array([[ROW["x"]]]))
    assert float(np.asarray(outputs)[0, 0]) == pytest.approx(evaluate(ruleset, ROW)[1]["y"],
                                                             abs=1e-9)


# --- the exact outputs' layout ---------------------------------------------------------------


def scalar_pairs(xs, yl, yr):
    lo = np.where(yl > 0, -np.inf, xs[:, 0])
    hi = np.where(yr > 0, np.inf, xs[:, -1])
    return tuple((a, b) for a in range(len(xs)) for b in range(a + 1, len(xs))
                 if max(lo[a], lo[b]) < min(hi[a], hi[b]))


def scalar_line(xs, ys, yl, yr, mid):
    k = len(xs)
    if mid < xs[0]:
        return 0, yl > 0
    if mid > xs[-1]:
        return k, yr > 0
    for i in range(k - 1):
        if xs[i] <= mid < xs[i + 1]:
            return 1 + i, max(ys[i], ys[i + 1]) > 0
    return k, yr > 0


def scalar_layout(xs, ys, yl, yr, lo, hi):
    """The definition: every cell against every term (quadratic; what lowering did)."""
    n_t, k = xs.shape
    flat = xs.reshape(-1)
    inner = sorted({float(v) for v in flat if lo < v < hi})
    sources = [0] + [2 + int(np.flatnonzero(flat == v)[0]) for v in inner] + [1]
    values = [lo] + inner + [hi]
    terms, lines = [], []
    for i in range(len(values) - 1):
        mid = (values[i] + values[i + 1]) / 2
        active = [(t, t * (k + 1) + j) for t in range(n_t)
                  for j, on in [scalar_line(xs[t], ys[t], yl[t], yr[t], mid)] if on]
        terms.append([t for t, _ in active])
        lines.append([line for _, line in active])
    width = max([len(a) for a in terms] + [1])
    cells = CellLayout(tuple(sources[:-1]), tuple(sources[1:]),
                       tuple(tuple(a + [n_t] * (width - len(a))) for a in terms),
                       tuple(tuple(a + [n_t * (k + 1)] * (width - len(a))) for a in lines))
    return lowering.order_monotone(cells, xs, ys)


@pytest.mark.parametrize("seed", range(100))
def test_the_vectorised_layout_is_its_scalar_definition(seed):
    rnd = random.Random(seed)
    n, k = rnd.randint(1, 7), rnd.randint(2, 5)
    grid = [round(rnd.uniform(-0.5, 1.5), 1) for _ in range(12)]
    xs = np.array([sorted(rnd.choice(grid) for _ in range(k)) for _ in range(n)])
    xs[:, -1] = np.maximum(xs[:, -1], xs[:, 0] + 0.3)  # a support of positive length
    ys = np.array([[rnd.choice([0, 0, 1, 0.5]) for _ in range(k)] for _ in range(n)])
    yl, yr = ys[:, 0].copy(), ys[:, -1].copy()
    assert lowering.overlapping_pairs(xs, yl, yr) == scalar_pairs(xs, yl, yr)
    assert lowering.cell_layout(xs, ys, yl, yr, 0.0, 1.0) == scalar_layout(xs, ys, yl, yr, 0.0, 1.0)


def test_an_output_with_too_many_overlapping_terms_is_a_positioned_error(monkeypatch):
    monkeypatch.setattr(lowering, "MAX_PAIRS", 40)
    terms = "  ".join(f"t{i} = triangle(0, 0.5, 1)" for i in range(10))  # 45 pairs
    ruleset = parse_checked("ruleset r\ninput x in [0, 1] { L = triangle(0, 1, 1) }\n"
                            f"output y in [0, 1] default 0 {{ {terms} }}\nblock b {{\n"
                            + "".join(f"  rule: if x is L then y is t{i}\n" for i in range(10))
                            + "}\n", "wide.fz")
    with pytest.raises(CompileError) as info:
        lower(ruleset)
    d = info.value.first
    assert d.code == "limit-overlap" and (d.span.line, d.span.col) == (3, 1)
    assert "45 pairs" in d.message


def test_twenty_thousand_output_labels_lower_without_quadratic_work():
    labels = " ".join(f"t{i}" for i in range(20_000))
    rules = "".join(f"  rule: if x is t{i} or x is t{i + 1} then y is t{i} and y is t{i + 1}\n"
                    for i in range(0, 20_000, 2))
    ruleset = parse_checked(f"ruleset r\nterms big = uniform {labels}\n"
                            "input x in [0, 1] uses big\noutput y in [0, 1] default 0 uses big\n"
                            "block b {\n" + rules + "}\n", "labels.fz")
    out = lower(ruleset).static.outputs[0]
    assert len(out.pairs) == 19_999 and out.cells.monotone
    assert len(out.cells.lo) == 19_999  # one cell between each two peaks
