"""Figures of a ruleset alone (no episode): the membership functions of every input and
output variable, and control surfaces, an output against two inputs with every other input
held at a stated point of its universe (facts worked out in the same tick, counters at 0).
``digfuzz plot`` writes them as files; the report embeds them.
"""

from __future__ import annotations

import textwrap
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...compiler.formula_keys import with_formula_keys
from ...compiler.reference_math import membership
from ...dsl import ast
from ...dsl.expand import expand
from ...dsl.vocabulary import SUGENO_OUTPUT_SHAPES
from ..plots import agg_pyplot, save_figure

CURVE_POINTS = 401  # samples of a membership function across its universe
SURFACE_GRID = 41  # samples per swept input of a control surface
HOLD_FRACTION = 0.5  # where the other inputs sit on their universe: the middle
CANDIDATES = 4  # an output's most read inputs whose pairs a default surface is chosen from
STEM_SHAPES = ("singleton", "constant")  # drawn as a stem at their value


@dataclass(frozen=True)
class SurfaceSpec:
    """Output ``output`` against inputs ``x`` and ``y``; every other input held at
    ``hold`` (a fraction of its universe, 0 = lo, 1 = hi) unless ``at`` names its value
    (universe units)."""

    output: str
    x: str
    y: str
    hold: float = HOLD_FRACTION
    at: tuple[tuple[str, float], ...] = ()

    def held(self, ruleset) -> tuple[tuple[str, float], ...]:
        """(input, value) of every input but x and y, in declaration order."""
        fixed = dict(self.at)
        return tuple((v.name, fixed.get(v.name, v.universe.lo + self.hold * (v.universe.hi - v.universe.lo)))
                     for v in ruleset.inputs if v.name not in (self.x, self.y))


def variables(ruleset) -> tuple[ast.InputVar | ast.OutputVar, ...]:
    """Every input then every output of the ruleset, its term sets expanded to terms (a
    membership term under its formula key, which reference_math.membership evaluates)."""
    rs = with_formula_keys(expand(ruleset))
    return (*rs.inputs, *rs.outputs)


def plot_membership(var, path):
    """One variable's terms over its universe; the sensor scale as a second x axis."""
    plt = agg_pyplot()
    lo, hi = var.universe.lo, var.universe.hi
    xs = np.linspace(lo, hi, CURVE_POINTS)
    fig, ax = plt.subplots(figsize=(6.4, 2.8))
    skipped = []
    for k, term in enumerate(var.terms):
        colour = f"C{k % 10}"
        if term.shape in STEM_SHAPES:
            ax.vlines(term.params[0], 0.0, 1.0, colors=colour, lw=2, label=term.name)
        elif term.shape in SUGENO_OUTPUT_SHAPES:
            skipped.append(term.name)
        else:
            ys = np.array([membership(term.shape, term.params, float(x)) for x in xs])
            ax.plot(xs, ys, color=colour, lw=1.5, label=term.name)
            peak = xs[int(np.argmax(ys))]
            side = "left" if peak <= lo + 0.05 * (hi - lo) else "right" if peak >= hi - 0.05 * (hi - lo) else "center"
            ax.annotate(term.name, (peak, float(ys.max())), textcoords="offset points",
                        xytext=(0, 2), ha=side, fontsize=8, color=colour)
    kind = "input" if isinstance(var, ast.InputVar) else "output"
    ax.set_xlim(lo, hi)
    ax.set_ylim(0.0, 1.12)
    ax.set_ylabel("membership")
    ax.set_xlabel(f"universe [{lo:g}, {hi:g}]")
    note = f"; not drawn (Sugeno linear): {', '.join(skipped)}" if skipped else ""
    ax.set_title(f"{kind} {var.name}: {var.description or ''}{note}", fontsize=9)
    if var.scale is not None:
        s0, s1 = var.scale.lo, var.scale.hi
        top = ax.secondary_xaxis("top", functions=(lambda u: s0 + (u - lo) * (s1 - s0) / (hi - lo),
                                                   lambda s: lo + (s - s0) * (hi - lo) / (s1 - s0)))
        top.set_xlabel(f"sensor ({var.unit or 'units'})", fontsize=8)
        top.tick_params(labelsize=7)
    return save_figure(plt, fig, path)


def _inputs_read(expr, facts_from: dict[str, set[str]]) -> list[str]:
    """Inputs a premise reads, a fact standing for the inputs of the rules concluding it."""
    if isinstance(expr, ast.Is):
        return [expr.var]
    if isinstance(expr, ast.FactRef):
        return sorted(facts_from.get(expr.name, ()))
    if isinstance(expr, ast.Not):
        return _inputs_read(expr.operand, facts_from)
    if isinstance(expr, (ast.And, ast.Or)):
        return [name for e in expr.operands for name in _inputs_read(e, facts_from)]
    return []


def _fact_inputs(ruleset) -> dict[str, set[str]]:
    """fact -> the inputs that reach it through the rules concluding it (to a fixed point)."""
    facts = {f.name for f in ruleset.facts}
    found: dict[str, set[str]] = {f: set() for f in facts}
    for _ in range(len(facts) + 1):
        for rule in ruleset.rules:
            reads = set(_inputs_read(rule.premise, found))
            for c in rule.conclusions:
                if c.target in found:
                    found[c.target] |= reads
    return found


def ranked_inputs(ruleset, output: str) -> list[str]:
    """The inputs the rules concluding ``output`` read, most read first: by the rules that
    read them themselves, then by the reads through facts, then declaration order (one
    count per rule)."""
    facts_from = _fact_inputs(ruleset)
    order = [v.name for v in ruleset.inputs]
    direct, via = Counter(), Counter()
    for rule in ruleset.rules:
        if any(c.target == output for c in rule.conclusions):
            direct.update(set(_inputs_read(rule.premise, {})))
            via.update(set(_inputs_read(rule.premise, facts_from)))
    return sorted(via, key=lambda n: (-direct[n], -via[n], order.index(n)))


def default_surfaces(ruleset, kernel, hold: float = HOLD_FRACTION, at=()) -> tuple[SurfaceSpec, ...]:
    """For each output, of the pairs of its CANDIDATES most read inputs (``ranked_inputs``),
    the one over which it varies most where the others are held (the first such pair on a
    tie): a pair whose surface is flat at the held point shows nothing."""
    specs = []
    for out in ruleset.outputs:
        ranked = ranked_inputs(ruleset, out.name)[:CANDIDATES]
        pairs = [SurfaceSpec(out.name, x, y, hold, tuple(at)) for k, x in enumerate(ranked)
                 for y in ranked[k + 1:]]
        if pairs:
            spreads = [float(np.ptp(surface_values(kernel, ruleset, spec)[2])) for spec in pairs]
            specs.append(pairs[int(np.argmax(spreads))])
    return tuple(specs)


def surface_values(kernel, ruleset, spec: SurfaceSpec):
    """(xs, ys, Z) with Z[i, j] the output at y = ys[i], x = xs[j]."""
    universes = {v.name: (v.universe.lo, v.universe.hi) for v in ruleset.inputs}
    xs = np.linspace(*universes[spec.x], SURFACE_GRID)
    ys = np.linspace(*universes[spec.y], SURFACE_GRID)
    gx, gy = np.meshgrid(xs, ys)
    rows = gx.size
    inputs = {name: np.full(rows, value) for name, value in spec.held(ruleset)}
    inputs[spec.x] = gx.ravel()
    inputs[spec.y] = gy.ravel()
    z = np.asarray(kernel({name: inputs[name] for name in kernel.input_names})[spec.output])
    return xs, ys, z.reshape(gx.shape)


def plot_surface(kernel, ruleset, spec: SurfaceSpec, path):
    plt = agg_pyplot()
    xs, ys, z = surface_values(kernel, ruleset, spec)
    out = next(v for v in ruleset.outputs if v.name == spec.output)
    fig, ax = plt.subplots(figsize=(5.6, 4.4))
    shown = ax.pcolormesh(xs, ys, z, shading="auto", cmap="coolwarm",
                          vmin=out.universe.lo, vmax=out.universe.hi)
    lo, hi = out.universe.lo, out.universe.hi
    # levels at odd sixteenths of the universe: off the term peaks and 0, where flat plateaus
    # sit and float noise would draw contours around nothing
    ax.contour(xs, ys, z, levels=lo + (hi - lo) * np.arange(1, 16, 2) / 16, colors="k", linewidths=0.4)
    ax.set_xlabel(f"{spec.x} (universe)")
    ax.set_ylabel(f"{spec.y} (universe)")
    held = ", ".join(f"{name} {value:.3g}" for name, value in spec.held(ruleset))
    notes = ([f"held (universe): {held}"] if held else []) + (["counters at 0"] if ruleset.counters else [])
    ax.set_title(f"{spec.output} against {spec.x}, {spec.y}" + (
        "\n" + textwrap.fill("; ".join(notes), 70) if notes else ""), fontsize=8)
    fig.colorbar(shown, ax=ax, label=f"{spec.output} (universe)")
    return save_figure(plt, fig, path)


def safe_stem(name: str) -> str:
    """A file-name stem for a variable name (Greek letters kept, separators replaced)."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


@dataclass(frozen=True)
class Written:
    """The files ``write_ruleset_plots`` wrote."""

    membership: tuple[Path, ...]
    surfaces: tuple[Path, ...]


def write_ruleset_plots(ruleset, kernel, out_dir, surfaces=None) -> Written:
    """Membership PNGs of every variable and control surfaces (``surfaces``, default
    ``default_surfaces``), into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    mfs = tuple(plot_membership(var, out / f"mf_{safe_stem(var.name)}.png") for var in variables(ruleset))
    surfaces = tuple(plot_surface(kernel, ruleset, spec, out / (
        f"surface_{safe_stem(spec.output)}_{safe_stem(spec.x)}_{safe_stem(spec.y)}.png"))
        for spec in (default_surfaces(ruleset, kernel) if surfaces is None else surfaces))
    return Written(mfs, surfaces)
