"""What `digfuzz test` prints: a summary table (rich), the counterexamples, `--json`."""

from __future__ import annotations

import json
import sys
import math
from dataclasses import asdict

from .runner import FileResult, PropertyResult


def _num(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.4g}"


def row_text(inputs: dict) -> str:
    """A ready-to-paste input row: a dict for kernel(...) (universe units)."""
    return "{" + ", ".join(f"{k!r}: {float(v)!r}" for k, v in inputs.items()) + "}"


def reproduction(path: str, p: PropertyResult, seed: int) -> str:
    return f"pytest '{path}::{p.name}'   (or: digfuzz test {path} -k '{p.name}' --seed {seed})"


def counterexample_lines(path: str, p: PropertyResult) -> list[str]:
    out: list[str] = []
    if p.search is not None and not p.search.passed:
        c = p.search.counterexample
        out.append(f"{p.file}:{p.line}: {p.text}")
        out.append(f"  search: falsified after {p.search.examples} examples (seed "
                   f"{p.search.seed}); minimal counterexample, margin {_num(c['margin'])}:")
        if "ticks" in c:
            for run in c["ticks"]:
                out.append(f"    {run['ticks']} tick(s) of {row_text(run['inputs'])}")
        else:
            out.append(f"    row = {row_text(c['inputs'])}")
        if "from" in c:
            out.append(f"    {p.text.split()[-1] if ' where ' not in p.text else ''}"
                       f"from {c['from']!r} to {c['to']!r} along the input")
        if c.get("value") is not None:
            out.append(f"    the claim's output there: {c['value']!r}")
        if c.get("counts"):
            out.append(f"    counts at the start: {c['counts']}")
        if c.get("hold"):
            out.append(f"    held values at the start: {c['hold']}")
        out.append(f"    reproduce: {reproduction(path, p, p.search.seed)}")
    if p.sweep is not None and not p.sweep.passed:
        s = p.sweep
        out.append(f"  sweep: {s.violations} of {s.applicable} applicable grid points fail; worst "
                   f"margin {_num(s.worst_margin)} at")
        out.append(f"    row = {row_text(s.worst['inputs'])}")
        if s.worst.get("counts"):
            out.append(f"    counts: {s.worst['counts']}")
    return out


def print_report(results: list[FileResult], console=None) -> None:
    from rich.console import Console
    from rich.table import Table

    console = console or Console(highlight=False, width=None if sys.stdout.isatty() else 140)
    for fr in results:
        table = Table(title=f"{fr.path} ({fr.ruleset})", title_justify="left")
        for col in ("property", "kind", "search", "examples", "worst", "sweep", "points",
                    "worst", "points/s"):
            table.add_column(col, justify="right" if col in ("examples", "points", "worst",
                                                              "points/s") else "left")
        for p in fr.properties:
            se, sw = p.search, p.sweep
            table.add_row(
                p.name, p.kind,
                "-" if se is None else ("[green]pass[/]" if se.passed else "[red]FAIL[/]"),
                "-" if se is None else f"{se.applicable}/{se.examples}",
                "-" if se is None else _num(se.counterexample["margin"] if se.counterexample
                                            else se.worst_margin),
                "-" if sw is None else ("[green]pass[/]" if sw.passed else "[red]FAIL[/]"),
                "-" if sw is None else f"{sw.points:,}",
                "-" if sw is None else _num(sw.worst_margin),
                "-" if sw is None else f"{sw.rate:,.0f}")
        console.print(table)
        for p in fr.properties:
            if p.sweep is not None:
                console.print(f"  {p.name}: swept {', '.join(p.sweep.swept) or 'nothing'}"
                              + (f"; sampled {', '.join(p.sweep.sampled)}" if p.sweep.sampled
                                 else ""), style="dim")
        for p in fr.properties:
            for line in counterexample_lines(fr.path, p):
                console.print(line, markup=False)
        d = fr.differential
        if d is not None:
            verdict = "[green]pass[/]" if d.passed else f"[red]{d.mismatches} mismatch(es)[/]"
            w = d.worst or {}
            console.print(f"differential (kernel float32 vs reference): {d.rows} ticks, {verdict}; "
                          f"largest error {_num(w.get('error'))} (bound {_num(w.get('bound'))}, "
                          f"{w.get('output', '-')})")
        passed = sum(p.passed for p in fr.properties)
        console.print(f"{passed} of {len(fr.properties)} properties passed in {fr.seconds:.1f} s")


def to_json(results: list[FileResult], errors=()) -> str:
    """The results as JSON; ``errors``, Diagnostics of a file that could not be tested (it
    did not check), make it not passed and are listed under "errors"."""
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return str(x)
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    out = []
    for fr in results:
        d = clean(asdict(fr))
        d["passed"] = fr.passed
        for p, pd in zip(fr.properties, d["properties"]):
            pd["passed"] = p.passed
        out.append(d)
    doc = {"passed": all(fr.passed for fr in results) and not errors, "files": out}
    if errors:
        doc["errors"] = [d.as_json() for d in errors]
    return json.dumps(doc, indent=2, ensure_ascii=False)
