"""The contract between a ruleset and a machine (docs/language.md, "Machines and bindings").

- ``check_units``: every ``from [s0, s1] UNIT`` names a unit of the vocabulary
  (``contract.units``), with or without a machine. The one place a unit is checked: the
  compiler and the runtime take the checked AST's units as they are.
- ``check_machine``: which machine the ruleset is checked against (its ``machine`` line,
  or the caller's ``machine``), then ``check_contract`` with that machine's profile;
  bindings with no machine known are an error (``no-machine``).
- ``check_contract``: the ruleset against one profile. Each input reads a signal
  (``sensor``) with a scale in that signal's dimension that brings its range onto the
  universe; each output drives a channel of its own (``drives``); each required role is
  bound (``role``) to a declared part of the right kind.

Every diagnostic is positioned at the most specific span the AST has (the unit, the signal
name, the role's target...), or at the declaration for ASTs built in Python.
"""

from __future__ import annotations

import math
import re

from ..contract import units
from ..contract.profile import MachineProfile, load_profile, profile_names
from ..errors import Diagnostic, DiagnosticSink
from ..span import NO_SPAN, Span
from . import ast
from .names import did_you_mean

# Every code this module gives; docs/language.md lists each (a test checks it does).
CODES = ("unknown-unit", "unknown-machine", "machine-mismatch", "no-machine", "unbound-input",
         "unknown-sensor", "unit-mismatch", "missing-scale", "scale-coverage", "unbound-output",
         "unknown-channel", "channel-unit", "duplicate-channel", "unbound-role", "unknown-role",
         "role-target", "role-kind", "duplicate-role")

# Words that say nothing about which signal a variable means (for the unbound hints).
_STOP_WORDS = frozenset("a an the of per in on at to as and or from for with its is by".split())
_LISTED = 6  # names a hint lists before it says how many there are in all


def _at(*spans: Span) -> Span:
    """The first span that points into a file (an AST built in Python has none)."""
    return next((s for s in spans if s.line > 0), NO_SPAN)


def _g(x: float) -> str:
    """A number for a message: 6 significant digits, no '-0'."""
    return f"{x + 0.0:g}"


def _a(dimension: str) -> str:
    return ("an " if dimension[0] in "aeiou" else "a ") + dimension


def _in(unit: str | None) -> str:
    """' MPa' after a number; nothing for no unit or the unit 1."""
    return "" if unit in (None, "", "1") else f" {unit}"


def _listing(names, limit: int = _LISTED) -> str:
    names = list(names)
    if len(names) <= limit:
        return ", ".join(names)
    return ", ".join(names[:limit]) + f" … ({len(names)} in all)"


def _words(*texts: str | None) -> set[str]:
    found: set[str] = set()
    for text in texts:
        found |= set(re.findall(r"[^\W_]+", (text or "").casefold()))
    return found - _STOP_WORDS


def _closest(var, things, dimension: str | None) -> list:
    """The things (signals or channels) a variable most likely means, best first: most
    words shared by the two names and descriptions; only those of ``dimension`` if given."""
    pool = [t for t in things if dimension is None or t.dimension == dimension]
    mine = _words(var.name, var.description)
    scored = [(len(mine & _words(t.name, t.description)), i, t) for i, t in enumerate(pool)]
    return [t for score, _, t in sorted(scored, key=lambda x: (-x[0], x[1])) if score > 0]


def unit_dimension(unit: str | None) -> str | None:
    """The dimension of a scale's unit: no unit is a plain number (a fraction, like the unit
    1); None for a unit not in the vocabulary (check_units reports it)."""
    if unit is None:
        return "fraction"
    found = units.lookup(unit)
    return found.dimension if found else None


def nice_unit(dimension: str, lo: float, hi: float) -> str:
    """The unit a scale of [lo, hi] (SI) reads best in: the SI unit where the numbers are
    neither tiny nor huge, else the largest unit of the dimension they are still >= 1 in
    (24.5e6 Pa -> MPa)."""
    si = units.SI_UNIT[dimension]
    top = max(abs(lo), abs(hi))
    if top == 0 or 0.1 <= top < 1000:
        return si
    fits = [u for u in units.UNITS.values() if u.dimension == dimension and top / u.si >= 1]
    return max(fits, key=lambda u: u.si).symbol if fits else si


def _scale_text(lo: float, hi: float, unit: str) -> str:
    factor = units.si_factor(unit)
    return f"from [{_g(lo / factor)}, {_g(hi / factor)}]{_in(unit)}"


# --- units ---------------------------------------------------------------------------------


def check_units(ruleset: ast.RuleSet) -> list[Diagnostic]:
    """``unknown-unit`` at each scale unit that is not in contract.units.UNITS."""
    sink = DiagnosticSink()
    for var in ruleset.inputs + ruleset.outputs:
        if var.scale is None or var.unit is None or var.unit in units.UNITS:
            continue
        close = units.suggest(var.unit) if var.unit else None
        hint = f"did you mean '{close}'?" if close else f"known units: {', '.join(units.UNITS)}"
        sink.error("unknown-unit", f"unknown unit '{var.unit}'",
                   _at(var.unit_span, var.scale.span, var.span), hint)
    return sink.items


# --- which machine -------------------------------------------------------------------------


def resolve_profile(machine: str | MachineProfile) -> MachineProfile:
    """A profile from a name (ValueError with the known names for an unknown one)."""
    if isinstance(machine, MachineProfile):
        return machine
    if machine not in profile_names():
        raise ValueError(f"unknown machine {machine!r}; known machines: "
                         f"{', '.join(profile_names())}")
    return load_profile(machine)


def machine_name_span(decl: ast.MachineDecl) -> Span:
    """The name in ``machine NAME``: the item ends with it, on one line."""
    s = decl.span
    if s.line <= 0:
        return s
    return Span(s.file, s.end_line, s.end_col - len(decl.name), s.end_line, s.end_col)


def header_span(ruleset: ast.RuleSet) -> Span:
    """Where a diagnostic about the ruleset as a whole goes: its machine line, else the
    `ruleset` keyword of its header."""
    if ruleset.machine is not None and ruleset.machine.span.line > 0:
        return ruleset.machine.span
    s = ruleset.span
    return Span(s.file, s.line, s.col, s.line, s.col + len("ruleset")) if s.line > 0 else s


def bindings(ruleset: ast.RuleSet) -> list[tuple[str, Span]]:
    """(the binding as written, its span) of every sensor, drives and role, in source order."""
    found = [(f"sensor {v.sensor}", _at(v.sensor_span, v.span))
             for v in ruleset.inputs if v.sensor is not None]
    found += [(f"drives {v.drives}", _at(v.drives_span, v.span))
              for v in ruleset.outputs if v.drives is not None]
    found += [(f"role {r.role} = {r.target}", r.span) for r in ruleset.roles]
    return sorted(found, key=lambda b: (b[1].line, b[1].col))


def best_machine(ruleset: ast.RuleSet) -> str:
    """The shipped machine the ruleset's bindings fit best: fewest contract errors, then
    fewest warnings (a scale written for 24.5 MPa fits the lab rig, not the 20 t machine)."""
    def cost(name):
        found = check_contract(ruleset, load_profile(name))
        errors = sum(d.severity == "error" for d in found)
        return errors, len(found) - errors

    return min(profile_names(), key=cost)


def check_machine(ruleset: ast.RuleSet,
                  machine: str | MachineProfile | None = None) -> list[Diagnostic]:
    """The contract diagnostics of ``ruleset``: against ``machine`` when given (a profile
    name or a MachineProfile; ValueError for an unknown name), else against the machine of
    its ``machine`` line; with neither, ``no-machine`` at its first binding, if any."""
    profile = resolve_profile(machine) if machine is not None else None
    decl = ruleset.machine
    out: list[Diagnostic] = []
    if decl is not None and decl.name not in profile_names():
        hint = did_you_mean(decl.name, profile_names()) or \
            f"known machines: {', '.join(profile_names())}"
        out.append(Diagnostic("error", f"unknown machine '{decl.name}'",
                              _at(machine_name_span(decl), decl.span), hint, "unknown-machine"))
        if profile is None:
            return out
    elif decl is not None and profile is None:
        profile = load_profile(decl.name)
    if profile is None:
        found = bindings(ruleset)
        if found:
            text, span = found[0]
            out.append(Diagnostic(
                "error", f"`{text}` needs a machine: add `machine {best_machine(ruleset)}` after "
                "the ruleset line, or check with --machine", span, None, "no-machine"))
        return out
    if out:  # the file's machine is unknown: its line cannot mismatch as well
        return out + [d for d in check_contract(ruleset, profile) if d.code != "machine-mismatch"]
    return out + check_contract(ruleset, profile)


# --- the contract with one machine -----------------------------------------------------------


def check_contract(ruleset: ast.RuleSet, profile: MachineProfile | str) -> list[Diagnostic]:
    """Every problem of ``ruleset`` on the machine of ``profile`` (a MachineProfile or a
    shipped profile's name), in source order: its machine line, the bindings of its inputs
    and outputs, its roles."""
    profile = resolve_profile(profile)
    sink = DiagnosticSink()
    decl = ruleset.machine
    if decl is not None and decl.name != profile.name:
        sink.error("machine-mismatch", f"the ruleset is written for machine {decl.name}, but is "
                   f"checked for machine {profile.name}", _at(decl.span),
                   f"check it with --machine {decl.name}, or write `machine {profile.name}`")
    for var in ruleset.inputs:
        _check_input(var, profile, sink)
    driven: dict[str, ast.OutputVar] = {}
    for var in ruleset.outputs:
        _check_output(var, ruleset, profile, driven, sink)
    _check_roles(ruleset, profile, sink)
    return sorted(sink.items, key=lambda d: (d.span.line, d.span.col))


def _unit_problem(var, dimension: str, unit: str, whose: str) -> tuple[str, str] | None:
    """(message, hint) when the scale of ``var`` is not in ``dimension``; None when it is
    (or its unit is unknown: check_units says so)."""
    if var.scale is None:
        return None
    mine = unit_dimension(var.unit)
    if mine is None or mine == dimension:
        return None
    fitting = [u.symbol for u in units.UNITS.values() if u.dimension == dimension]
    if var.unit is None:
        said = f"the scale of {var.name} has no unit (a plain number)"
    else:
        said = f"the scale of {var.name} is in {var.unit}, {_a(mine)}"
    return (f"{said}, but {whose} {_a(dimension)} ({unit})",
            f"write it in a unit of {dimension}: {', '.join(fitting)}")


def _check_input(var: ast.InputVar, profile: MachineProfile, sink: DiagnosticSink) -> None:
    where = _at(var.sensor_span, var.span)
    if var.sensor is None:
        best = _closest(var, profile.signals, unit_dimension(var.unit) if var.scale else None)
        if best:
            hint = (f"add e.g. `sensor {best[0].name}` after the universe and scale; signals of "
                    f"{profile.name} like it: {', '.join(s.name for s in best[:3])}")
        else:
            hint = (f"add `sensor SIGNAL` after the universe and scale; {profile.name} has "
                    f"{_listing(s.name for s in profile.signals)}")
        sink.error("unbound-input", f"input {var.name} reads no sensor signal of machine "
                   f"{profile.name}", _at(var.span), hint)
        return
    signal = profile.signal(var.sensor)
    if signal is None:
        if profile.channel(var.sensor) is not None:
            hint = f"'{var.sensor}' is an actuation channel: an output drives it"
        else:
            hint = did_you_mean(var.sensor, (s.name for s in profile.signals)) or \
                f"signals of {profile.name}: {_listing(s.name for s in profile.signals)}"
        sink.error("unknown-sensor", f"machine {profile.name} has no sensor signal "
                   f"'{var.sensor}'", where, hint)
        return
    problem = _unit_problem(var, signal.dimension, signal.unit, f"{signal.name} reports")
    if problem:
        sink.error("unit-mismatch", problem[0], _at(var.unit_span, var.scale.span, var.span),
                   problem[1])
        return
    if var.scale is not None and unit_dimension(var.unit) is None:
        return  # an unknown unit: check_units
    u = var.universe
    if var.scale is None:
        if not u.lo <= signal.lo <= signal.hi <= u.hi:
            sink.error("missing-scale", f"input {var.name} has no `from` scale: {signal.name} "
                       f"reports {_g(signal.lo)} to {_g(signal.hi)}{_in(signal.unit)}, its "
                       f"universe is [{_g(u.lo)}, {_g(u.hi)}]", _at(u.span, var.span),
                       "e.g. write `" + _scale_text(signal.lo, signal.hi,
                                                    nice_unit(signal.dimension, signal.lo,
                                                              signal.hi)) + "` after the universe")
        return
    _check_coverage(var, signal, sink)


def _check_coverage(var: ast.InputVar, signal, sink: DiagnosticSink) -> None:
    """``scale-coverage``: the scale (in SI) leaves out part of what the signal reports."""
    factor = units.si_factor(var.unit)
    s0, s1 = var.scale.lo * factor, var.scale.hi * factor
    lo, hi = min(s0, s1), max(s0, s1)
    if not all(map(math.isfinite, (lo, hi))):
        return
    tol = 1e-9 * max(abs(lo), abs(hi), abs(signal.lo), abs(signal.hi))
    short_lo, short_hi = lo - signal.lo, signal.hi - hi
    ends = [f"{_g(d / factor)}{_in(var.unit)} short at the {end}"
            for d, end in ((short_lo, "bottom"), (short_hi, "top")) if d > tol]
    if not ends:
        return
    wide_lo, wide_hi = min(lo, signal.lo), max(hi, signal.hi)
    if s0 > s1:
        wide_lo, wide_hi = wide_hi, wide_lo
    sink.warning("scale-coverage", f"the scale of {var.name} ({_g(lo / factor)} to "
                 f"{_g(hi / factor)}{_in(var.unit)}) does not cover {signal.name} "
                 f"({_g(signal.lo / factor)} to {_g(signal.hi / factor)}{_in(var.unit)}): it "
                 f"stops {' and '.join(ends)}", _at(var.scale.span, var.span),
                 "readings past its ends read as the universe's ends; unless that is meant, "
                 f"write `{_scale_text(wide_lo, wide_hi, var.unit or '')}`")


def _check_output(var: ast.OutputVar, ruleset: ast.RuleSet, profile: MachineProfile,
                  driven: dict, sink: DiagnosticSink) -> None:
    where = _at(var.drives_span, var.span)
    if var.drives is None:
        taken = {o.drives for o in ruleset.outputs if o.drives is not None}
        free = [c for c in profile.channels if c.name not in taken]
        best = _closest(var, free, unit_dimension(var.unit) if var.scale else None)
        if best:
            hint = f"add e.g. `drives {best[0].name}` before `default`"
        else:
            hint = "add `drives CHANNEL` before `default`"
        if free:
            hint += f"; channels of {profile.name} no output drives: " + \
                _listing(c.name for c in free)
        sink.error("unbound-output", f"output {var.name} drives no channel of machine "
                   f"{profile.name}", _at(var.span), hint)
        return
    channel = profile.channel(var.drives)
    if channel is None:
        if profile.signal(var.drives) is not None:
            hint = f"'{var.drives}' is a sensor signal: an input reads it"
        else:
            hint = did_you_mean(var.drives, (c.name for c in profile.channels)) or \
                f"channels of {profile.name}: {_listing(c.name for c in profile.channels)}"
        sink.error("unknown-channel", f"machine {profile.name} has no actuation channel "
                   f"'{var.drives}'", where, hint)
        return
    first = driven.setdefault(channel.name, var)
    if first is not var:
        line = f" (line {first.span.line})" if first.span.line > 0 else ""
        sink.error("duplicate-channel", f"output {var.name} drives {channel.name}, which output "
                   f"{first.name}{line} drives already", where,
                   "a channel takes one output: bind this one to another channel, or drop it")
        return
    problem = _unit_problem(var, channel.dimension, channel.unit, f"{channel.name} takes")
    if problem:
        sink.error("channel-unit", problem[0], _at(var.unit_span, var.scale.span, var.span),
                   problem[1])


def _kinds(ruleset: ast.RuleSet) -> dict[str, str]:
    """Declared name -> its kind (the first declaration of a name: duplicates are
    check_terms' business)."""
    found: dict[str, str] = {}
    for kind, decls in (("input", ruleset.inputs), ("output", ruleset.outputs),
                        ("fact", ruleset.facts), ("event", ruleset.events),
                        ("counter", ruleset.counters)):
        for d in decls:
            found.setdefault(d.name, kind)
    return found


def _short(description: str) -> str:
    """A role's description up to its first parenthesis, for a hint."""
    return description.split(" (", 1)[0].strip()


def _check_roles(ruleset: ast.RuleSet, profile: MachineProfile, sink: DiagnosticSink) -> None:
    kinds = _kinds(ruleset)
    bound: dict[str, ast.RoleDecl] = {}
    for decl in ruleset.roles:
        if decl.role in bound:
            first = bound[decl.role].span
            sink.error("duplicate-role", f"role {decl.role} is bound twice",
                       _at(decl.role_span, decl.span),
                       f"the first binding is at line {first.line}" if first.line > 0 else None)
            continue
        bound[decl.role] = decl
        role = profile.role(decl.role)
        if role is None:
            sink.error("unknown-role", f"machine {profile.name} has no role '{decl.role}'",
                       _at(decl.role_span, decl.span),
                       did_you_mean(decl.role, (r.name for r in profile.roles)) or
                       f"roles of {profile.name}: {', '.join(r.name for r in profile.roles)}")
        kind = kinds.get(decl.target)
        target_span = _at(decl.target_span, decl.span)
        if kind is None:
            wanted = [n for n, k in kinds.items() if role is None or k == role.kind]
            pool = wanted or [n for n, k in kinds.items() if k in ("fact", "event", "counter")]
            sink.error("role-target", f"role {decl.role} = {decl.target}: '{decl.target}' is "
                       "no fact, event or counter of this ruleset", target_span,
                       did_you_mean(decl.target, pool))
        elif role is not None and kind != role.kind:
            same = [n for n, k in kinds.items() if k == role.kind]
            hint = (f"{role.kind}s of this ruleset: {_listing(same)}" if same else
                    f"this ruleset declares no {role.kind}")
            sink.error("role-kind", f"role {decl.role} needs {_a(role.kind)}; '{decl.target}' "
                       f"is {_a(kind)}", target_span, hint)
    for role in profile.roles:
        if role.required and role.name not in bound:
            sink.error("unbound-role", f"no `role {role.name}` line: machine {profile.name} "
                       f"needs {_a(role.kind)} for it ({_short(role.description)})",
                       header_span(ruleset), _role_hint(ruleset, role, kinds))


def _role_hint(ruleset: ast.RuleSet, role, kinds: dict[str, str]) -> str:
    decls = {"fact": ruleset.facts, "event": ruleset.events, "counter": ruleset.counters}
    pool = [d for d in decls.get(role.kind, ()) if kinds.get(d.name) == role.kind]
    if not pool:
        return (f"declare {_a(role.kind)} and add `role {role.name} = NAME`; this ruleset "
                f"declares no {role.kind}")
    mine = _words(role.name, role.description)
    ranked = sorted(pool, key=lambda d: (d.name != role.name,
                                         -len(mine & _words(d.name, getattr(d, 'description', None)))))
    hint = f"add `role {role.name} = {ranked[0].name}`"
    if len(pool) > 1:
        hint += f" ({role.kind}s of this ruleset: {_listing(d.name for d in pool)})"
    return hint
