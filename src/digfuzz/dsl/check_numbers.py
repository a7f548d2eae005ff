"""Numeric checks: numbers that are valid text but that the kernels cannot use as written.

* number literals that underflow: `1e-400` is read as 0 and `1e-310` as a subnormal
  float, so `with 1e-400` would silently switch a rule off (`number-underflow`, an error
  at the number; `literal_underflow` is called by the transformer, which sees the text);
* universes and sensor scales whose width overflows (`[-1e308, 1e308]`: hi - lo is inf;
  `universe-overflow`, `scale-overflow`);
* terms that are 0 everywhere on their variable's universe (`zero-term`, the sibling of
  `term-outside-universe` for terms whose support touches the universe only where they
  are 0), and a warning (`tiny-term`) for those whose value there stays below MIN_PEAK;
* numbers float32 kernels cannot carry (`float32-range`, a warning: |x| > 1e30, a
  non-zero |x| < 1e-30, or a universe too narrow for float32 at its magnitude);
  float64 kernels are exact there.

Pure Python on purpose: the transformer imports this module for every parse.
"""

from __future__ import annotations

import math
import sys

from ..errors import DiagnosticSink
from . import ast, extended_shapes

MIN_RESOLUTION, MAX_RESOLUTION = 2, 100_000  # `resolution`: grid points per output
SMALLEST_NORMAL = sys.float_info.min  # 2.2250738585072014e-308
MIN_PEAK = 1e-130  # a term whose largest value on its universe is below this is as good as 0
FLOAT32_SAFE_MAX = 1e30  # |x| from here on overflows float32 arithmetic (squares, moments)
FLOAT32_SAFE_MIN = 1e-30  # a non-zero |x| up to here is lost to float32 rounding / flushing
FLOAT32_MIN_STEPS = 2**10  # float32 values a universe must span (~24 bits: width/|x| >= 2^-13)
# A Mamdani output is defuzzified from moments ~ width^2 (in y - lo): in float32 they
# overflow past width ~1e19 and lose digits below width ~1e-17 (measured: 1e20 gives the
# upper bound instead of the centroid, 1e-18 is 5 % off); these keep a decade of margin.
FLOAT32_OUTPUT_WIDTH = (1e-16, 1e18)
# The same in float64 (kernels and the reference interpreter alike): past width ~1e154
# the moments overflow (measured: 1e160 gives inf / the upper bound), below ~1e-154 they
# vanish. Outside these no kernel can defuzzify the output: an error.
OUTPUT_WIDTH = (1e-150, 1e150)
FLOAT32_NOTE = "float64 kernels are exact there: compile with --dtype float64, or rescale"


def _nonzero_mantissa(text: str) -> bool:
    mantissa = text.lstrip("+-").split("e")[0].split("E")[0]
    return any(ch in "123456789" for ch in mantissa)


def literal_underflow(text: str) -> tuple[str, str, str] | None:
    """(message, code, hint) when a number literal is not zero but reads as 0 or as a
    subnormal float; None otherwise (also for non-finite ones: check_finite's)."""
    value = float(text)
    if not math.isfinite(value) or abs(value) >= SMALLEST_NORMAL:
        return None
    if value == 0 and not _nonzero_mantissa(text):
        return None  # 0, 0.0, -0e5: a written zero
    what = "0" if value == 0 else f"the subnormal {value!r}, losing digits"
    return (f"number {text} is too small for a float: it would be read as {what}",
            "number-underflow",
            f"the smallest normal number is {SMALLEST_NORMAL!r}; write 0 if you mean 0")


def subnormal(value) -> bool:
    return isinstance(value, float) and value != 0 and abs(value) < SMALLEST_NORMAL


def usable_universe(rng: ast.Range) -> bool:
    """lo < hi, both finite and hi - lo finite: what the term checks can compute on."""
    lo, hi = rng.lo, rng.hi
    return math.isfinite(lo) and math.isfinite(hi) and lo < hi and math.isfinite(hi - lo)


def check_range_width(var, sink: DiagnosticSink) -> None:
    """Universes and scales whose width overflows to inf (positioned at the range)."""
    for rng, what, code in ((var.universe, "universe", "universe-overflow"),
                            (var.scale, "sensor scale", "scale-overflow")):
        if rng is None or not (math.isfinite(rng.lo) and math.isfinite(rng.hi)):
            continue
        if not math.isfinite(rng.hi - rng.lo):
            sink.error(code, f"{what} [{rng.lo!r}, {rng.hi!r}] of '{var.name}' is too wide: "
                       "hi - lo overflows to inf", rng.span,
                       f"keep its width below {sys.float_info.max:.6g}; rescale the variable")


# --- terms that are 0 everywhere on the universe ---------------------------------------------


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _interp(xs, ys, x: float) -> float:
    """Piecewise-linear through (xs, ys), constant beyond the ends (np.interp's rule)."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(len(xs) - 1):
        if xs[i] <= x <= xs[i + 1]:
            width = xs[i + 1] - xs[i]
            t = (x - xs[i]) / width if width > 0 else 1.0
            return ys[i] + t * (ys[i + 1] - ys[i])
    return ys[-1]


def _s(a: float, b: float, x: float) -> float:
    t = _clamp((x - a) / (b - a), 0.0, 1.0)
    return 2 * t * t if t <= 0.5 else 1 - 2 * (1 - t) * (1 - t)


def _sigmoid(slope: float, center: float, x: float) -> float:
    z = -slope * (x - center)
    if z > 700:
        return 1 / (1 + math.exp(700)) if z < 745 else 0.0
    return 1 / (1 + math.exp(z))


def term_peak(term: ast.Term, lo: float, hi: float) -> float | None:
    """The largest value of a membership-function term on [lo, hi] (None: not a membership
    function). Every shape is piecewise linear, monotone or unimodal between its
    parameters, so the largest value is at an end or at a parameter inside [lo, hi]."""
    p, shape = term.params, term.shape
    try:
        if shape in ("triangle", "trapezoid"):
            a, b, c, d = p if shape == "trapezoid" else (p[0], p[1], p[1], p[2])
            if lo <= c and b <= hi:
                return 1.0  # the plateau (or peak) [b, c] meets the universe
            if hi < b:
                return (hi - a) / (b - a) if hi > a else 0.0
            return (d - lo) / (d - c) if lo < d else 0.0
        if shape == "left_shoulder":
            return _interp(p, (1.0, 0.0), lo)
        if shape == "right_shoulder":
            return _interp(p, (0.0, 1.0), hi)
        if shape == "points":
            xs, ys = p[0::2], p[1::2]
            return max(_interp(xs, ys, x) for x in [lo, hi] + [v for v in xs if lo <= v <= hi])
        if shape == "singleton":
            return 1.0 if lo <= p[0] <= hi else 0.0
        if shape == "gaussian":
            d, var2 = _clamp(p[0], lo, hi) - p[0], 2 * p[1] * p[1]  # float products: inf, not
            if var2 == 0:  # an OverflowError
                return 0.0  # sigma squared underflows: 0 everywhere, 0/0 at the centre
            return math.exp(-(d * d) / var2) if d else 1.0
        if shape == "bell":
            z = abs((_clamp(p[2], lo, hi) - p[2]) / p[0])
            return 1.0 if z == 0 else 1 / (1 + z ** (2 * p[1]))
        if shape == "sigmoid":
            return _sigmoid(p[0], p[1], hi if p[0] > 0 else lo)
        if shape == "s_shape":
            return _s(p[0], p[1], hi)
        if shape == "z_shape":
            return 1 - _s(p[0], p[1], lo)
        if shape == "pi_shape":
            x = _clamp(_clamp(lo, p[1], p[2]), lo, hi)
            return _s(p[0], p[1], x) * (1 - _s(p[2], p[3], x))
        if shape in extended_shapes.VALUE:
            return extended_shapes.peak(shape, p, lo, hi)
    except (OverflowError, ZeroDivisionError):
        return 0.0
    return None


def zero_term_problem(term: ast.Term, var) -> tuple[str, str] | None:
    """(code, message) when a valid term is 0 everywhere on its variable's universe
    (`zero-term`, an error) or nowhere above MIN_PEAK there (`tiny-term`, a warning: it
    can fire, at degrees that any product or hedge turns into 0)."""
    u = var.universe
    if not usable_universe(u) or not all(math.isfinite(v) for v in term.params):
        return None
    peak = term_peak(term, u.lo, u.hi)
    if peak is None or peak >= MIN_PEAK:
        return None
    where = f"on the universe [{u.lo}, {u.hi}] of '{var.name}'"
    if term.shape == "gaussian" and 2 * term.params[1] * term.params[1] == 0:
        return "zero-term", (f"term '{term.name}' is 0 everywhere {where} but at its centre: "
                             f"sigma {term.params[1]!r} squared underflows to 0")
    if peak == 0:
        return "zero-term", f"term '{term.name}' is 0 everywhere {where}"
    return "tiny-term", (f"term '{term.name}' is at most {peak:.3g} {where}, below "
                         f"{MIN_PEAK:g}")


# --- float32 -----------------------------------------------------------------------------------


def float32_unsafe(value) -> bool:
    return (isinstance(value, (int, float)) and math.isfinite(value)
            and (abs(value) >= FLOAT32_SAFE_MAX or 0 < abs(value) <= FLOAT32_SAFE_MIN))


def _range_note(rng: ast.Range, what: str, name: str) -> str | None:
    lo, hi = rng.lo, rng.hi
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
        return None
    bad = [v for v in (lo, hi) if float32_unsafe(v)]
    if bad:
        return (f"{what} bound {bad[0]!r} of '{name}' is outside float32's safe range "
                f"({FLOAT32_SAFE_MIN:g} < |x| < {FLOAT32_SAFE_MAX:g}, or 0)")
    width, size = abs(hi - lo), max(abs(lo), abs(hi))
    if math.isfinite(width) and width * 2**23 < FLOAT32_MIN_STEPS * size:
        steps = width / size * 2**23
        return (f"{what} [{lo!r}, {hi!r}] of '{name}' is too narrow for float32 at its "
                f"magnitude: about {max(steps, 0):.0f} float32 values lie across it")
    return None


def _output_note(var, kind: str | None) -> str | None:
    u = var.universe
    if kind != "mamdani" or not usable_universe(u):
        return None
    width, (small, large) = u.hi - u.lo, FLOAT32_OUTPUT_WIDTH
    if small < width < large or not OUTPUT_WIDTH[0] <= width <= OUTPUT_WIDTH[1]:
        return None  # fine, or an output-range error already
    return (f"universe [{u.lo!r}, {u.hi!r}] of output '{var.name}' is too "
            f"{'wide' if width >= large else 'narrow'} for float32 defuzzification: its "
            f"moments (~ width^2 = {width * width:.3g}) leave float32's range")


def check_output_range(var, kind: str | None, sink: DiagnosticSink) -> bool:
    """A Mamdani output whose width even float64 cannot defuzzify (`output-range`)."""
    u = var.universe
    if kind != "mamdani" or not usable_universe(u):
        return True
    width, (small, large) = u.hi - u.lo, OUTPUT_WIDTH
    if small <= width <= large:
        return True
    sink.error("output-range", f"universe [{u.lo!r}, {u.hi!r}] of output '{var.name}' is too "
               f"{'wide' if width > large else 'narrow'} to defuzzify: its moments (~ width^2) "
               "leave even float64's range", u.span,
               f"keep an output's width in [{small:g}, {large:g}]; rescale the output")
    return False


def check_float32(ruleset: ast.RuleSet, sink: DiagnosticSink, kinds=None) -> None:
    """Warnings (`float32-range`) for numbers a float32 kernel cannot carry; each written
    number is reported once, at what holds it. kinds: output -> "mamdani" | "sugeno"."""
    def warn(message, span):
        sink.warning("float32-range", message, span, FLOAT32_NOTE)

    kinds = kinds or {}
    beyond = {v.name for v in ruleset.outputs if kinds.get(v.name) == "mamdani"
              and usable_universe(v.universe)
              and not OUTPUT_WIDTH[0] <= v.universe.hi - v.universe.lo <= OUTPUT_WIDTH[1]}
    variables = [v for v in ruleset.inputs + ruleset.outputs if v.name not in beyond]
    for var in variables:
        for rng, what in ((var.universe, "universe"), (var.scale, "sensor scale")):
            note = _range_note(rng, what, var.name) if rng is not None else None
            if note is None and rng is var.universe and isinstance(var, ast.OutputVar):
                note = _output_note(var, kinds.get(var.name))
            if note:
                warn(note, rng.span)
        if isinstance(var, ast.OutputVar) and float32_unsafe(var.default):
            warn(f"default {var.default!r} of '{var.name}' is outside float32's safe range",
                 var.span)
    terms = [t for ts in ruleset.termsets for t in ts.terms]
    terms += [t for var in variables for t in var.terms]
    for term in terms:
        bad = [v for v in term.params if float32_unsafe(v)]
        if bad:
            warn(f"parameter {bad[0]!r} of term '{term.name}' is outside float32's safe range "
                 f"({FLOAT32_SAFE_MIN:g} < |x| < {FLOAT32_SAFE_MAX:g}, or 0)", term.span)
    for rule in ruleset.rules:
        if float32_unsafe(rule.weight):
            warn(f"weight {rule.weight!r} of rule {rule.label} is below float32's safe range",
                 rule.span)


def ruleset_numbers(ruleset: ast.RuleSet):
    """Every number an AST holds outside rules' premises, as (value, span, what), in source
    order of kind: bounds, defaults, term parameters, thresholds, counter numbers, weights
    (None where a field is unset: the checks skip what is not a float)."""
    for var in ruleset.inputs + ruleset.outputs:
        for rng, what in ((var.universe, "universe bound"), (var.scale, "scale bound")):
            if rng is not None:
                yield rng.lo, rng.span, what
                yield rng.hi, rng.span, what
        if isinstance(var, ast.OutputVar):
            yield var.default, var.span, "default"
    terms = [t for ts in ruleset.termsets for t in ts.terms]
    terms += [t for var in ruleset.inputs + ruleset.outputs for t in var.terms]
    for term in terms:
        for v in term.params:
            yield v, term.span, f"a parameter of term '{term.name}'"
    for decl in ruleset.events + ruleset.counters:
        yield decl.threshold, decl.span, "threshold"
    for counter in ruleset.counters:
        yield counter.rearm, counter.span, "re-arm level"
        yield counter.gap, counter.gap_span, "gap"
        yield counter.repeat, counter.repeat_span, "repeat"
    for rule in ruleset.rules:
        yield rule.weight, rule.span, "weight"


def check_subnormal(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    """Subnormal numbers in an AST built without the parser (the parser refuses them at
    the literal): the same `number-underflow` error, at what holds the number."""
    for value, span, what in ruleset_numbers(ruleset):
        if subnormal(value):
            sink.error("number-underflow", f"{what} {value!r} is a subnormal float", span,
                       f"the smallest normal number is {SMALLEST_NORMAL!r}; write 0 if you "
                       "mean 0")
