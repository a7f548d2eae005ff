"""`digfuzz report`: the page built from a small results file (S-a on three seeds and under
one variation) with one short closed-loop episode, re-run by the report at S-a's first seed
in the file. The page parses, every image decodes as a PNG, its success rates are the
file's, every in-page link lands, each rule's statistics are those of the episode; a bad
file exits 1 with the cause. The file readers' numbers on a larger file, and episodes handed
in, without running any. With Chromium installed the page is rendered and checked for
broken images too."""

from __future__ import annotations

import base64
import io
import re
import shutil
import subprocess
from datetime import UTC, datetime
from html.parser import HTMLParser
from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from digfuzz.cli import main as digfuzz_main
from digfuzz.dsl import ast
from digfuzz.experiments.episode import compiled, ruleset_path
from digfuzz.experiments.report import build_report, read_results
from digfuzz.experiments.report.build import _dp_settings
from digfuzz.experiments.report.data import (
    all_rates,
    metric_means,
    representative_specs,
    success_rates,
)
from digfuzz.experiments.report.episodes import STRONG_DEGREE, kernel_inputs
from digfuzz.experiments.report.page import MARK_BROKEN
from digfuzz.experiments.report.ruleset_figures import SURFACE_GRID
from digfuzz.experiments.stats import wilson_interval
from digfuzz.runtime import cycle

CHROMIUM = "/usr/bin/chromium"
VARIATION = "stone_along_+0.10"
# (scenario, seed, variation, ok, metric rms_m or None): S-a 2/3 baseline, 1/2 varied
RUNS = (("S-a", 2, "none", True, 0.004), ("S-a", 0, "none", True, 0.001), ("S-a", 1, "none", False, 0.031),
        ("S-a", 0, VARIATION, False, 0.05), ("S-a", 1, VARIATION, True, 0.06))
# a larger file for the readers alone: two scenarios, T-1 reporting no rms_m
MORE_RUNS = RUNS + (("T-1", 5, "none", True, None), ("T-1", 4, "none", True, None),
                    ("T-1", 3, VARIATION, False, None))


def write_results(path, runs=RUNS, sha: str = "", drop: tuple[str, ...] = (), machines=None, rulesets=None,
                  shas=None):
    """A results file in the campaign's schema (one row per run); ``machines``, ``rulesets``
    and ``shas``: one per run (default: the lab rig's shipped ruleset, ``sha``)."""
    n = len(runs)
    now = datetime(2026, 12, 1, 12, 0, tzinfo=UTC)
    cols = {
        "run_key": pa.array([f"t|{s}|{seed}|{v}" for s, seed, v, _, _ in runs]),
        "experiment": pa.array(["report-test"] * n), "scenario": pa.array([r[0] for r in runs]),
        "machine": pa.array(machines or ["lab"] * n), "seed": pa.array([r[1] for r in runs], pa.int64()),
        "variation": pa.array([r[2] for r in runs]), "ruleset": pa.array(rulesets or ["arm_digging"] * n),
        "law": pa.array(["impedance"] * n), "ok": pa.array([r[3] for r in runs], pa.bool_()),
        "reason": pa.array(["ok" if r[3] else "RMS too large" for r in runs]),
        "sim_seconds": pa.array([9.0] * n, pa.float64()), "wall_seconds": pa.array([1.0] * n, pa.float64()),
        "metric_rms_m": pa.array([r[4] for r in runs], pa.float64()),
        "metric_finished": pa.array([True if r[4] is not None else None for r in runs], pa.bool_()),
        "ruleset_sha256": pa.array(shas or [sha] * n), "digfuzz_version": pa.array(["0.1.0"] * n),
        "git_revision": pa.array([None] * n, pa.string()), "config_hash": pa.array(["c"] * n),
        "finished_at": pa.array([now] * n, pa.timestamp("us", tz="UTC")),
    }
    pq.write_table(pa.table({k: v for k, v in cols.items() if k not in drop}), path)
    return path


class Page(HTMLParser):
    """Tags, ids, in-page links, images and the rows of the rates tables, checking that
    every non-void element is closed in order."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.stack, self.ids, self.hrefs, self.images, self.rows = [], set(), [], [], []
        self.errors, self._row = [], None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag not in self.VOID:
            self.stack.append(tag)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "a" and a.get("href", "").startswith("#"):
            self.hrefs.append(a["href"][1:])
        if tag == "img":
            self.images.append(a["src"])
        if tag == "tr" and "data-scenario" in a:
            self._row = {"scenario": a["data-scenario"], "variation": a.get("data-variation", "none"), "text": []}
        if tag == "td" and "data-passed" in a and self._row is not None:
            self._row.update(passed=int(a["data-passed"]), n=int(a["data-n"]))

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
            return
        self.stack.pop()
        if tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._row is not None:
            self._row["text"].append(data)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(page text, results path, the S-a run the report re-ran, the ruleset): one report."""
    tmp = tmp_path_factory.mktemp("report")
    ruleset = compiled(str(ruleset_path("arm_digging")), "lab")[0]
    results = write_results(tmp / "results.parquet", sha=ruleset.source_sha256)
    report = build_report(results, tmp / "out")
    (shown,) = report.shown
    assert (shown.spec.scenario, shown.run.seed) == ("S-a", 0)
    return report.path.read_text(encoding="utf-8"), results, shown.run, ruleset


@pytest.fixture(scope="module")
def page(built):
    return Page(built[0])


def test_page_parses_with_every_section(page):
    assert page.errors == [] and page.stack == []
    assert {"rates", "sensitivity", "metrics", "scenario-s-a", "ruleset", "rule-stats",
            "membership", "surfaces"} <= page.ids


def test_every_in_page_link_lands(page):
    assert page.hrefs and set(page.hrefs) <= page.ids


def test_every_image_is_a_png(page):
    from PIL import Image

    # 2 rate charts, S-a 3 figures (path, pressures, rule timeline), 13 variables, 4 surfaces
    assert len(page.images) == 2 + 3 + 13 + 4
    for src in page.images:
        assert src.startswith("data:image/png;base64,")
        image = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        image.verify()
        assert image.format == "PNG" and min(image.size) > 100


def test_success_rates_are_the_files(page, built):
    table = pq.read_table(built[1]).to_pylist()
    shown = {(r["scenario"], r["variation"]): r for r in page.rows}
    keys = {(r["scenario"], r["variation"]) for r in table}
    assert keys <= set(shown)
    for scenario, variation in keys:
        mine = [r for r in table if (r["scenario"], r["variation"]) == (scenario, variation)]
        passed, n = sum(r["ok"] for r in mine), len(mine)
        row = shown[(scenario, variation)]
        assert (row["passed"], row["n"]) == (passed, n)
        lo, hi = wilson_interval(passed, n)
        text = "".join(row["text"])
        assert f"{100 * passed / n:.1f} %" in text and f"{100 * lo:.1f} % – {100 * hi:.1f} %" in text


def test_provenance_in_the_header(built):
    text, _, _, ruleset = built
    header = text[: text.index("</header>")]
    assert ruleset.source_sha256 in header and "report-test" in header and "0.1.0" in header
    assert re.search(r"<th>runs</th><td><code>5</code>", header)
    assert "is not the text the results were run with" not in text


def test_the_page_names_the_episodes_seed(built):
    assert "Representative episode: seed 0, the first seed of this scenario in the results file, re-run in closed loop for this page" in built[0]


def test_readers_on_a_file_of_two_scenarios(tmp_path):
    results = read_results(write_results(tmp_path / "r.parquet", runs=MORE_RUNS))
    assert results.scenarios == ("S-a", "T-1") and results.variations == ("none", VARIATION)
    rates = {(r.scenario, r.variation): (r.passed, r.n) for r in all_rates(results)}
    assert rates == {("S-a", "none"): (2, 3), ("S-a", VARIATION): (1, 2), ("T-1", "none"): (2, 2),
                     ("T-1", VARIATION): (0, 1)}
    assert [(r.scenario, r.passed, r.n) for r in success_rates(results)] == [("S-a", 2, 3), ("T-1", 2, 2)]
    means = {(m.scenario, m.name): (m.mean, m.count) for m in metric_means(results)}
    assert means == {("S-a", "rms_m"): (pytest.approx(0.012), 3), ("S-a", "finished"): (1.0, 3)}
    # the first baseline seed, whatever the row order; the variation's seed 3 does not count
    assert {s.scenario: s.seed for s in representative_specs(results)} == {"S-a": 0, "T-1": 4}


def test_a_file_of_varied_runs_only(tmp_path):
    """No baseline run: no success-rate table or chart, the sensitivity instead, and the
    scenario's section says its episode is the scenario without the variation."""
    from digfuzz.experiments.report import page as html

    results = read_results(write_results(tmp_path / "r.parquet", runs=(("T-1", 3, VARIATION, False, None),
                                                                       ("T-1", 2, VARIATION, True, None))))
    (spec,) = representative_specs(results)
    assert (spec.seed, spec.baseline) == (2, False) and success_rates(results) == ()
    section = html.ScenarioSection("T-1", "free", spec.seed, spec.law, "arm_digging.fz", True, "ok", "",
                                   (), baseline=spec.baseline)
    text = html.render(html.Page("t", results.provenance, (), None, all_rates(results), None, (),
                                 (section,), None, (), (), ()))
    parsed = Page(text)
    assert parsed.errors == [] and parsed.images == [] and "rates-table" not in parsed.ids
    assert "The file holds no such runs: see the variations below." in text
    assert "only varied runs of this scenario; the episode is the scenario as it is" in text
    assert [(r["scenario"], r["variation"], r["passed"], r["n"]) for r in parsed.rows] == [
        ("T-1", VARIATION, 1, 2)]


def test_episodes_handed_in_are_not_run_again(tmp_path, monkeypatch):
    from digfuzz.experiments.report import episodes

    def no_run(*args, **kwargs):
        raise AssertionError("ran an episode it was handed")

    monkeypatch.setattr(episodes, "run_one", no_run)
    specs = representative_specs(read_results(write_results(tmp_path / "r.parquet", runs=MORE_RUNS)))
    runs = [SimpleNamespace(ctx=SimpleNamespace(name=name), seed=seed) for name, seed in (("T-1", 4), ("S-a", 0))]
    shown = episodes.representatives(specs, runs)
    assert [(s.spec.scenario, s.run, s.rerun) for s in shown] == [("S-a", runs[1], False), ("T-1", runs[0], False)]


TWO_MACHINES = (("T-1", 0, "none", True, None), ("T-1@20t", 0, "none", True, None))


def _two_machines(tmp_path):
    rulesets = ("arm_digging", "arm_digging_20t")
    shas = [compiled(str(ruleset_path(name, m)), m)[0].source_sha256 for name, m in zip(rulesets, ("lab", "20t"))]
    return write_results(tmp_path / "r.parquet", runs=TWO_MACHINES, machines=["lab", "20t"],
                         rulesets=list(rulesets), shas=shas)


def test_a_file_of_two_machines_shows_the_ruleset_named_and_each_episode_with_its_own(tmp_path, capsys):
    """The two_machines spec's file: one ruleset per machine. Named, the page shows it, loaded
    for its own machine; the other machine's episodes are re-run with their own ruleset, and
    no note says the text differs from the one the runs used."""
    results = _two_machines(tmp_path)
    assert digfuzz_main(["report", str(results), "--out", str(tmp_path / "no")]) == 1
    assert "2 rulesets (arm_digging, arm_digging_20t); name the one to show with --ruleset" in capsys.readouterr().err
    report = build_report(results, tmp_path / "out", ruleset="arm_digging_20t")
    text = report.path.read_text(encoding="utf-8")
    assert [(s.spec.scenario, episodes_file(s)) for s in report.shown] == [
        ("T-1", "arm_digging.fz"), ("T-1@20t", "arm_digging_20t.fz")]
    assert "ruleset <code>arm_digging.fz</code>" in text and "ruleset <code>arm_digging_20t.fz</code>" in text
    assert "not the text the results were run with" not in text


def episodes_file(shown) -> str:
    from digfuzz.experiments.report import episodes

    return episodes.ruleset_file(shown).name


def test_a_ruleset_named_for_one_machine_replaces_only_its_own_episodes(tmp_path, monkeypatch):
    from digfuzz.experiments.report import episodes

    calls = []
    monkeypatch.setattr(episodes, "run_one", lambda scenario, seed, ruleset, law: calls.append((scenario, ruleset)))
    specs = representative_specs(read_results(_two_machines(tmp_path)))
    episodes.representatives(specs, (), "mine_20t.fz", machine="20t")
    assert calls == [("T-1", "arm_digging"), ("T-1@20t", "mine_20t.fz")]


def test_rule_text_and_statistics_link_both_ways(page, built):
    text, _, _, ruleset = built
    for k in range(len(ruleset.rules)):
        assert f'id="rule-{k + 1}" href="#rule-stats-{k + 1}"' in text
        assert f'<tr id="rule-stats-{k + 1}"><td><a href="#rule-{k + 1}">' in text


def test_rule_statistics_are_the_episodes(built):
    text, _, run, ruleset = built
    a = run.episode.arrays()
    degrees = a["dig_rules"][a["phase"][:, 0] == cycle.DIG, 0, :]
    for k, rule in enumerate(ruleset.rules):
        row = re.search(rf'<tr id="rule-stats-{k + 1}">(.*?)</tr>', text).group(1)
        cells = re.findall(r'<td class="num">([^<]*)</td>', row)
        col = degrees[:, k]
        assert cells == [f"{100 * np.mean(col > 0):.1f} %", f"{100 * np.mean(col >= STRONG_DEGREE):.1f} %",
                         f"{col.max():.3f}"]
        assert row.endswith("<td>S-a</td>" if np.any(col > 0) else "<td>–</td>")


def test_the_demos_results_file_reads_back(built, tmp_path):
    """`digfuzz demo` writes its runs through experiments.results; the report reads them."""
    from digfuzz.cli.demo import result_rows
    from digfuzz.experiments import results as results_file

    _, _, run, ruleset = built
    path = results_file.write(tmp_path / "demo.parquet", result_rows([run], "arm_digging", ruleset.source_sha256))
    back = read_results(path)
    (row,) = back.rows
    assert (row.scenario, row.seed, row.variation, row.ok) == ("S-a", 0, "none", bool(run.verdict.ok))
    assert dict(row.metrics)["rms_m"] == pytest.approx(run.verdict.metrics["rms_m"])
    assert back.provenance.ruleset_sha256 == (ruleset.source_sha256,)
    assert row.sim_seconds == pytest.approx(len(run.episode.arrays()["t"]) * 0.01)


def _reads_a_counter(expr) -> bool:
    if isinstance(expr, ast.CounterCmp):
        return True
    inner = getattr(expr, "operands", None) or ([expr.operand] if isinstance(expr, ast.Not) else [])
    return any(_reads_a_counter(e) for e in inner)


def test_rebuilt_kernel_inputs_are_what_the_rules_read(built):
    """The inputs the surfaces are held at come from the episode through the runtime's
    binding: run from them, the kernel gives the recorded degrees of every rule that reads
    no counter (those need the counters' history)."""
    _, _, run, ruleset = built
    kernel = compiled(str(ruleset_path("arm_digging")), "lab")[1]
    window, mean = _dp_settings()
    x = kernel_inputs(run, kernel, window, mean)
    rows = SURFACE_GRID**2  # a batch shape the surfaces compiled already
    assert len(x) <= rows
    padded = np.vstack([x, np.full((rows - len(x), x.shape[1]), 0.5)])
    degrees = np.asarray(kernel.step_traced(kernel.init_state(rows), padded)[2].rules)[: len(x)]
    recorded = run.episode.arrays()["dig_rules"][:, 0, :]
    free = [k for k, r in enumerate(ruleset.rules) if not _reads_a_counter(r.premise)]
    assert len(free) == len(ruleset.rules) - 1  # rule 5 counts the tries
    np.testing.assert_allclose(degrees[:, free], recorded[:, free], atol=1e-6)
    assert np.ptp(recorded[:, free]) > 0.5  # the rules did move


@pytest.mark.parametrize("make, message", [
    (lambda p: p, "no such results file"),
    (lambda p: p.write_bytes(b"not parquet at all") and p, "not a Parquet results file"),
    (lambda p: write_results(p, drop=("ok", "seed")), "not a digfuzz results file (no column 'seed')"),
    (lambda p: write_results(p, runs=()), "holds no runs"),
    (lambda p: write_results(p, runs=(("X-9", 0, "none", True, None),)), "scenario 'X-9': unknown scenario"),
])
def test_a_bad_results_file_exits_1_with_the_cause(tmp_path, capsys, make, message):
    path = make(tmp_path / "results.parquet")
    assert digfuzz_main(["report", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("digfuzz: error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "out" / "index.html").exists()


def test_an_unknown_input_to_hold_exits_1(built, tmp_path, capsys):
    results = write_results(tmp_path / "r.parquet")
    assert digfuzz_main(["report", str(results), "--out", str(tmp_path / "out"), "--at", "p9=0.5"]) == 1
    assert "--at: arm_digging.fz has no input 'p9'; its inputs: p2, p3" in capsys.readouterr().err


@pytest.mark.skipif(not shutil.which(CHROMIUM), reason="Chromium is not installed (apt-get install chromium)")
def test_rendered_page_has_no_broken_images_and_the_files_rates(built, tmp_path):
    html = tmp_path / "index.html"
    html.write_text(built[0], encoding="utf-8")
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom",
                           html.as_uri()], capture_output=True, text=True, timeout=60, check=True)
    rendered = Page(done.stdout)
    assert re.search(r'<body data-broken-images="0"', done.stdout)
    assert len(rendered.images) == len(Page(built[0]).images)
    # the marker counts a broken image: a page with one good and one corrupt PNG reads 1
    good = Page(built[0]).images[0]
    probe = tmp_path / "probe.html"
    probe.write_text(f'<html><body><img src="{good}"><img src="{good[:60]}AAAA">'
                     f"<script>{MARK_BROKEN}</script></body></html>", encoding="utf-8")
    done = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom",
                           probe.as_uri()], capture_output=True, text=True, timeout=60, check=True)
    assert re.search(r'<body data-broken-images="1"', done.stdout)
    table = pq.read_table(built[1]).to_pylist()
    for row in rendered.rows:
        mine = [r for r in table if (r["scenario"], r["variation"]) == (row["scenario"], row["variation"])]
        assert (row["passed"], row["n"]) == (sum(r["ok"] for r in mine), len(mine))
