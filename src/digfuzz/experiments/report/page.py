"""The report as one HTML page, built with the standard library: every figure a PNG data
URI, plain CSS inline, no script but a few lines that mark the page with the count of images
that failed to decode (``data-broken-images`` on ``body``, read by the rendering test).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from html import escape

from .data import BASELINE, MetricMean, Provenance, Rate
from .episodes import STRONG_DEGREE, RuleStats

CSS = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1100px; padding: 0 1.5em 3em;
       color: #222; line-height: 1.4; }
h1 { margin-top: 1em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; vertical-align: top; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f3f3f3; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
.note { background: #fff8e1; border-left: 4px solid #f0b400; padding: 0.4em 0.8em; }
.pass { color: #1b7a1b; font-weight: bold; } .fail { color: #b00020; font-weight: bold; }
pre.ruleset { background: #fafafa; border: 1px solid #ddd; padding: 0.8em; overflow-x: auto;
              font-size: 0.82em; line-height: 1.35; }
pre.ruleset a { color: #0b3d91; text-decoration: none; display: inline-block; width: 100%;
                background: #f0f6ff; }
pre.ruleset a:hover, pre.ruleset :target { background: #e3f0ff; }
tr:target { background: #e3f0ff; }
nav ul { columns: 2; } .grid { display: flex; flex-wrap: wrap; gap: 0.5em; }
.grid figure { flex: 1 1 45%; margin: 0.3em 0; }
"""

MARK_BROKEN = """
window.addEventListener("load", function () {
  var broken = Array.prototype.filter.call(document.images, function (im) {
    return !im.complete || im.naturalWidth === 0; });
  document.body.setAttribute("data-broken-images", String(broken.length));
});
"""


@dataclass(frozen=True)
class Figure:
    caption: str
    png: bytes


@dataclass(frozen=True)
class ScenarioSection:
    name: str
    label: str
    seed: int
    law: str
    ruleset: str
    ok: bool
    reason: str
    metrics: str
    figures: tuple[Figure, ...]
    rerun: bool = True  # the episode was run for the page (else: the run of the file's row)
    baseline: bool = True  # the file has runs of the scenario as it is (else only varied ones)


@dataclass(frozen=True)
class RulesetView:
    """The ruleset's source text and the lines of each rule (rule index, first, last)."""

    name: str
    file_name: str
    text: str
    sha256: str
    rule_lines: tuple[tuple[int, int, int], ...]
    rule_labels: tuple[str, ...]


@dataclass(frozen=True)
class Page:
    title: str
    provenance: Provenance
    rates: tuple[Rate, ...]
    rate_chart: Figure | None
    sensitivity: tuple[Rate, ...]
    sensitivity_chart: Figure | None
    metrics: tuple[MetricMean, ...]
    scenarios: tuple[ScenarioSection, ...]
    ruleset: RulesetView | None
    rule_stats: tuple[RuleStats, ...]
    membership: tuple[Figure, ...]
    surfaces: tuple[Figure, ...]
    surfaces_note: str = ""
    notes: tuple[str, ...] = ()
    generator: str = ""  # the program version that wrote the page


def slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text).strip("-").lower() or "x"


def rule_anchor(index: int) -> str:
    return f"rule-{index + 1}"


def stats_anchor(index: int) -> str:
    return f"rule-stats-{index + 1}"


def _img(fig: Figure) -> str:
    data = base64.b64encode(fig.png).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{escape(fig.caption)}">'
            f"<figcaption>{escape(fig.caption)}</figcaption></figure>")


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _rate_cells(r: Rate) -> str:
    return (f'<td class="num" data-passed="{r.passed}" data-n="{r.n}">{r.passed}/{r.n}</td>'
            f'<td class="num">{_pct(r.rate)}</td><td class="num">{_pct(r.lo)} – {_pct(r.hi)}</td>')


def _provenance(p: Provenance, ruleset: RulesetView | None, generator: str) -> str:
    rows = [("results file", p.path), ("runs", str(p.n_runs)), ("experiment", ", ".join(p.experiments)),
            ("digfuzz version", ", ".join(p.digfuzz_versions)), ("git revision", ", ".join(p.git_revisions)),
            ("ruleset", ", ".join(p.rulesets)), ("ruleset sha256", ", ".join(p.ruleset_sha256)),
            ("swing law", ", ".join(p.laws)), ("finished", f"{p.first_finished} … {p.last_finished}")]
    if ruleset is not None:
        rows.append(("ruleset shown", f"{ruleset.file_name} (sha256 {ruleset.sha256})"))
    if generator:
        rows.append(("page written by", generator))
    body = "".join(f"<tr><th>{escape(k)}</th><td><code>{escape(v)}</code></td></tr>" for k, v in rows)
    return f'<table class="provenance">{body}</table>'


def _toc(page: Page) -> str:
    items = [("rates", "Success rates")]
    if page.sensitivity:
        items.append(("sensitivity", "Sensitivity across variations"))
    if page.metrics:
        items.append(("metrics", "Metrics"))
    items += [(f"scenario-{slug(s.name)}", f"Scenario {s.name} ({s.label})") for s in page.scenarios]
    if page.ruleset is not None:
        items += [("ruleset", "Ruleset text"), ("rule-stats", "Rule firing statistics")]
    if page.membership:
        items.append(("membership", "Membership functions"))
    if page.surfaces:
        items.append(("surfaces", "Control surfaces"))
    links = "".join(f'<li><a href="#{a}">{escape(t)}</a></li>' for a, t in items)
    return f"<nav><h2>Contents</h2><ul>{links}</ul></nav>"


def _rates(page: Page) -> str:
    head = "<tr><th>scenario</th><th>passed</th><th>rate</th><th>95 % Wilson interval</th></tr>"
    body = "".join(f'<tr data-scenario="{escape(r.scenario)}"><td>{escape(r.scenario)}</td>'
                   f"{_rate_cells(r)}</tr>" for r in page.rates)
    intro = (f'<h2 id="rates">Success rates</h2><p>Runs of each scenario as it is (variation '
             f'<code>{BASELINE}</code>), from the results file.</p>')
    if not page.rates:
        return intro + "<p>The file holds no such runs: see the variations below.</p>"
    chart = _img(page.rate_chart) if page.rate_chart else ""
    return f'{intro}<table id="rates-table">{head}{body}</table>{chart}'


def _sensitivity(page: Page) -> str:
    if not page.sensitivity:
        return ""
    head = "<tr><th>scenario</th><th>variation</th><th>passed</th><th>rate</th><th>95 % Wilson interval</th></tr>"
    body = "".join(f'<tr data-scenario="{escape(r.scenario)}" data-variation="{escape(r.variation)}">'
                   f"<td>{escape(r.scenario)}</td><td>{escape(r.variation)}</td>{_rate_cells(r)}</tr>"
                   for r in page.sensitivity)
    chart = _img(page.sensitivity_chart) if page.sensitivity_chart else ""
    return (f'<h2 id="sensitivity">Sensitivity across variations</h2>{chart}'
            f'<table id="sensitivity-table">{head}{body}</table>')


def _metrics(page: Page) -> str:
    if not page.metrics:
        return ""
    by_scenario: dict[str, list[MetricMean]] = {}
    for m in page.metrics:
        by_scenario.setdefault(m.scenario, []).append(m)
    body = "".join(f"<tr><td>{escape(name)}</td><td>" + ", ".join(
        f"<code>{escape(m.name)}</code> {m.mean:.4g}" + (f" ({m.count} runs)" if m.count != ms[0].count else "")
        for m in ms) + f'</td><td class="num">{ms[0].count}</td></tr>' for name, ms in by_scenario.items())
    return ('<h2 id="metrics">Metrics</h2><p>Means over the baseline runs that report a finite '
            "value (a yes/no metric: the share of yes).</p><table><tr><th>scenario</th><th>metric means</th>"
            f"<th>runs</th></tr>{body}</table>")


def _scenario(s: ScenarioSection) -> str:
    verdict = '<span class="pass">PASS</span>' if s.ok else '<span class="fail">FAIL</span>'
    figures = "".join(_img(f) for f in s.figures)
    return (f'<h2 id="scenario-{slug(s.name)}">Scenario {escape(s.name)} ({escape(s.label)})</h2>'
            f"<p>Representative episode: seed {s.seed}, the first seed of this scenario in the results "
            f"file, {'re-run in closed loop for this page' if s.rerun else 'the closed-loop run that made its row'}"
            f" (swing law <code>{escape(s.law)}</code>, ruleset "
            f"<code>{escape(s.ruleset)}</code>)."
            + ("" if s.baseline else " The file holds only varied runs of this scenario; the episode "
               "is the scenario as it is, without a variation.")
            + f"</p><p>Verdict: {verdict} {escape(s.reason)}<br>"
            f"<small>{escape(s.metrics)}</small></p>{figures}")


def _ruleset_text(view: RulesetView) -> str:
    starts = {first: (k, last) for k, first, last in view.rule_lines}
    out, lines, n = [], view.text.split("\n"), 0
    while n < len(lines):
        line_no = n + 1
        if line_no in starts:
            k, last = starts[line_no]
            chunk = "\n".join(lines[n:last])
            out.append(f'<a id="{rule_anchor(k)}" href="#{stats_anchor(k)}" '
                       f'title="rule {escape(view.rule_labels[k])}: firing statistics">{escape(chunk)}</a>')
            n = last
        else:
            out.append(escape(lines[n]))
            n += 1
    return (f'<h2 id="ruleset">Ruleset text: {escape(view.file_name)}</h2>'
            "<p>Each rule links to its firing statistics.</p>"
            f'<pre class="ruleset">{chr(10).join(out)}</pre>')


def _rule_stats(page: Page) -> str:
    if not any(s.ticks for s in page.rule_stats):
        return ('<h2 id="rule-stats">Rule firing statistics</h2><p>No digging scenario in the results '
                "file: the rules did not run in any episode shown.</p>")
    head = ("<tr><th>rule</th><th>fired (degree &gt; 0)</th>"
            f"<th>fired at &ge; {STRONG_DEGREE:g}</th><th>peak degree</th><th>fired in</th></tr>")
    body = "".join(
        f'<tr id="{stats_anchor(s.index)}"><td><a href="#{rule_anchor(s.index)}">{escape(s.label)}</a></td>'
        f'<td class="num">{_pct(s.share_fired)}</td>'
        f'<td class="num">{_pct(s.share_strong)}</td><td class="num">{s.peak:.3f}</td>'
        f"<td>{escape(', '.join(s.scenarios) or '–')}</td></tr>" for s in page.rule_stats)
    ticks = page.rule_stats[0].ticks if page.rule_stats else 0
    return ('<h2 id="rule-stats">Rule firing statistics</h2><p>Over the '
            f"{ticks} digging-phase ticks of the representative episodes above (one per dig scenario): "
            "the share of ticks a rule fired at all and strongly, its peak degree, the scenarios where "
            "it fired. Each rule links to its text.</p>"
            f"<table>{head}{body}</table>")


def render(page: Page) -> str:
    parts = [f"<header><h1>{escape(page.title)}</h1>{_provenance(page.provenance, page.ruleset, page.generator)}</header>"]
    parts += [f'<p class="note">{escape(n)}</p>' for n in page.notes]
    parts += [_toc(page), _rates(page), _sensitivity(page), _metrics(page)]
    parts += [_scenario(s) for s in page.scenarios]
    if page.ruleset is not None:
        parts += [_ruleset_text(page.ruleset), _rule_stats(page)]
    if page.membership:
        parts.append('<h2 id="membership">Membership functions</h2><p>Every term of every input and '
                     "output over its universe; the sensor's units on the top axis where the input has a "
                     f'scale.</p><div class="grid">{"".join(_img(f) for f in page.membership)}</div>')
    if page.surfaces:
        parts.append('<h2 id="surfaces">Control surfaces</h2><p>One output against two inputs in one '
                     f"tick from the initial state (counters at 0), {escape(page.surfaces_note)}; each title "
                     "lists the values.</p>"
                     f'<div class="grid">{"".join(_img(f) for f in page.surfaces)}</div>')
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(page.title)}</title><style>{CSS}</style></head>"
            f"<body>{''.join(parts)}<script>{MARK_BROKEN}</script></body></html>\n")
