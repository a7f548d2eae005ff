"""Put the report together: read the results, get the representative episodes, draw every
figure to PNG bytes, render the page and write it."""

from __future__ import annotations

import io
from dataclasses import dataclass, fields
from pathlib import Path

from ... import __version__
from ...runtime.digging import DiggingConfig
from ...span import normalise
from .. import plots
from ..episode import compiled, ruleset_path
from ..spec import DEFAULT_MACHINE
from . import data, episodes, figures, page, ruleset_figures

REPORT_FILE = "index.html"


def _figure(caption: str, draw, *args, **kwargs) -> page.Figure:
    """Draw with ``draw(*args, target, **kwargs)`` into memory."""
    buffer = io.BytesIO()
    draw(*args, buffer, **kwargs)
    return page.Figure(caption, buffer.getvalue())


def _dp_settings() -> tuple[int, bool]:
    """The digging controller's Δp window and form (DiggingConfig's defaults)."""
    defaults = {f.name: f.default for f in fields(DiggingConfig)}
    return int(defaults["dp_window"]), bool(defaults["dp_mean"])


def episode_figures(shown: episodes.Shown) -> tuple[page.Figure, ...]:
    run, name = shown.run, shown.spec.scenario
    window, mean = _dp_settings()
    title = f"{name} seed {shown.spec.seed}: {'PASS' if run.verdict.ok else 'FAIL'}"
    shade = "; green: the digging phase" if run.ctx.planned is not None else ""
    pressures = _figure(f"Cylinder head pressures and their change Δp as the digging rules read it{shade}.",
                        plots.plot_pressures, run.episode,
                        title=f"{title}: pressures", window=window, mean=mean)
    if run.ctx.planned is None:
        return (_figure("Transport: swing angle and speed against the sonar distance estimate, "
                        "true clearance over time.", plots.plot_transport, run.episode, run.ctx,
                        title=f"{title}: transport"), pressures)
    rs = episodes.ruleset_of(shown)
    return (
        _figure("Fig. 4 view: 1 the planned path, 2 the actual tip path, the rock's true outline.",
                plots.plot_dig, run.episode, run.ctx, title=f"{title}: tip path"),
        pressures,
        _figure("Rule timeline: each row a rule (then the facts and events), darker = fired more "
                "strongly.", plots.plot_rule_timeline, run.episode, [r.label for r in rs.rules],
                title=f"{title}: rules", fact_names=[f.name for f in rs.facts],
                event_names=[e.name for e in rs.events]),
    )


def _metric_text(metrics) -> str:
    from ..verdicts import _fmt

    return ", ".join(f"{k} = {_fmt(v)}" for k, v in metrics.items())


def _variable_caption(var) -> str:
    scale = f" from [{var.scale.lo:g}, {var.scale.hi:g}] {var.unit or ''}" if var.scale else ""
    binding = getattr(var, "sensor", None) or getattr(var, "drives", None)
    return (f"{var.name}: universe [{var.universe.lo:g}, {var.universe.hi:g}]{scale}"
            + (f", bound to {binding}" if binding else ""))


def _ruleset_choice(results: data.Results, ruleset: str | None) -> tuple[str | None, str]:
    """(the ruleset to re-run and show, the machine it is loaded for: that of the rows run
    with it, else of the first row)."""
    if ruleset:
        ran = [r for r in results.rows if r.ruleset == ruleset]
        return ruleset, (ran or results.rows)[0].machine or DEFAULT_MACHINE
    machine = results.rows[0].machine or DEFAULT_MACHINE
    named = {r.ruleset for r in results.rows}
    if len(named) > 1:
        raise data.ReportError(f"the results file holds runs of {len(named)} rulesets "
                               f"({', '.join(sorted(n or 'default' for n in named))}); "
                               "name the one to show with --ruleset")
    return (named.pop() or None), machine


def _check_scenarios(results_path, specs) -> None:
    """ReportError for a scenario name this digfuzz does not know (it could not be re-run)."""
    import argparse

    from ...sim.__main__ import scenario_name

    for spec in specs:
        try:
            scenario_name(spec.scenario)
        except argparse.ArgumentTypeError as err:
            raise data.ReportError(f"{results_path}: scenario {spec.scenario!r}: {err}") from None


def ruleset_view(path: Path, rs) -> page.RulesetView:
    text = normalise(path.read_text(encoding="utf-8"))
    lines = tuple((k, r.span.line, r.span.end_line) for k, r in enumerate(rs.rules)
                  if r.span.line > 0 and Path(r.span.file).name == path.name)
    return page.RulesetView(rs.name, path.name, text, rs.source_sha256 or "", lines,
                            tuple(r.label for r in rs.rules))


@dataclass(frozen=True)
class Built:
    """The page written and the representative episodes it shows."""

    path: Path
    shown: tuple[episodes.Shown, ...]


def build_report(results_path, out_dir, *, ruleset: str | None = None, runs=(),
                 surfaces_at=(), progress=None) -> Built:
    """Write ``out_dir/index.html`` (``Built.path``). ``runs``: episodes already run
    (``experiments.episode.Run``); a scenario's representative episode is taken from them
    where one has its (scenario, seed), else re-run; ``surfaces_at``: (input, value) pairs
    to hold the control surfaces' other inputs at."""
    results = data.read_results(results_path)
    name, machine = _ruleset_choice(results, ruleset)
    try:
        path = ruleset_path(name, machine)
    except FileNotFoundError as err:
        raise data.ReportError(f"{err}; name the ruleset with --ruleset") from None
    if not path.is_file():
        raise data.ReportError(f"ruleset {path} of the results file not found; name it with --ruleset")
    specs = data.representative_specs(results)
    _check_scenarios(results_path, specs)
    rs, kernel = compiled(str(path), machine)
    unknown = [n for n, _ in surfaces_at if n not in kernel.input_names]
    if unknown:
        raise data.ReportError(f"--at: {path.name} has no input {', '.join(map(repr, unknown))}; "
                               f"its inputs: {', '.join(kernel.input_names)}")
    shown = episodes.representatives(specs, runs, str(path), progress, machine=machine)
    # the rules' statistics and held inputs come from the episodes the shown ruleset dug
    mine = tuple(s for s in shown if s.run.scenario.env_config.machine == machine)
    dig_shown = [s for s in mine if s.run.ctx.planned is not None]
    notes = []
    ran = {r.ruleset_sha256 or "unknown" for r in results.rows if (r.machine or DEFAULT_MACHINE) == machine}
    if rs.source_sha256 and any(sha not in ("unknown", rs.source_sha256) for sha in ran):
        notes.append(f"The ruleset shown and re-run ({path.name}, sha256 {rs.source_sha256[:12]}…) is "
                     "not the text the results were run with (their sha256 differs): the episodes "
                     "and rule statistics may not match the rates.")
    all_rates = data.all_rates(results)
    rates = data.success_rates(results)
    varied = any(v != data.BASELINE for v in results.variations)
    sections = tuple(page.ScenarioSection(
        s.spec.scenario, s.run.ctx.label, s.spec.seed, s.spec.law, episodes.ruleset_file(s).name,
        bool(s.run.verdict.ok),
        s.run.verdict.reason, _metric_text(s.run.verdict.metrics), episode_figures(s), s.rerun,
        s.spec.baseline) for s in shown)
    window, mean = _dp_settings()
    typical = episodes.typical_inputs(mine, kernel, window, mean)
    held = tuple({**dict(typical), **dict(surfaces_at)}.items())
    held_note = ("the other inputs held at their median over the digging ticks of the episodes above"
                 if typical else "the other inputs held at the middle of their universe")
    if surfaces_at:
        held_note += f", but {', '.join(f'{n} = {v:g}' for n, v in surfaces_at)} as asked"
    view = ruleset_view(path, rs)
    content = page.Page(
        title=f"digfuzz report: {', '.join(results.provenance.experiments)}",
        provenance=results.provenance, rates=rates,
        rate_chart=_figure("Success rate per scenario; whiskers: the 95 % Wilson interval.",
                           figures.plot_success_rates, rates) if rates else None,
        sensitivity=all_rates if varied else (),
        sensitivity_chart=_figure("Success rate per variation (orange: the scenario as it is); whiskers: the 95 % "
                                  "Wilson interval.", figures.plot_sensitivity, all_rates,
                                  results.scenarios, list(results.variations)) if varied else None,
        metrics=data.metric_means(results), scenarios=sections, ruleset=view,
        rule_stats=episodes.rule_stats(view.rule_labels, dig_shown),
        membership=tuple(_figure(_variable_caption(v), ruleset_figures.plot_membership, v)
                         for v in ruleset_figures.variables(rs)),
        surfaces=tuple(_figure(f"{spec.output} against {spec.x} and {spec.y}", ruleset_figures.plot_surface,
                               kernel, rs, spec)
                       for spec in ruleset_figures.default_surfaces(rs, kernel, at=held)),
        surfaces_note=held_note,
        notes=tuple(notes), generator=f"digfuzz {__version__}",
    )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / REPORT_FILE
    target.write_text(page.render(content), encoding="utf-8")
    return Built(target, shown)
