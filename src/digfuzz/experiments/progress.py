"""How a campaign reports finished runs on stderr: a rich progress bar (runs done of all,
rate, time left, passes and failures per scenario) on a terminal; one line per finished run
(scenario, seed, verdict) otherwise or when asked to be quiet."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from .runner import RunResult


@dataclass
class Lines:
    """One line per finished run."""

    stream: object = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    def __call__(self, result: RunResult) -> None:
        print(f"  {result.line()}", file=self.stream or sys.stderr, flush=True)


@dataclass
class Bar:
    """A live rich display: the bar (n/N, runs per minute, time left) and a pass/fail count
    per scenario (per variation too, where the experiment has more than the baseline)."""

    total: int
    skipped: int = 0
    _counts: dict = field(default_factory=dict)

    def __enter__(self):
        from rich.console import Console, Group
        from rich.live import Live
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        console = Console(stderr=True)
        self._progress = Progress(TextColumn("campaign"), BarColumn(), MofNCompleteColumn(),
                                  TextColumn("{task.fields[rate]}"), TimeRemainingColumn(),
                                  console=console)
        self._task = self._progress.add_task("runs", total=self.total, completed=self.skipped,
                                             rate="")
        self._group = Group(self._progress, self._table())
        self._live = Live(self._group, console=console, refresh_per_second=4, transient=False)
        self._live.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self._live.__exit__(*exc)

    def __call__(self, result: RunResult) -> None:
        s = result.spec
        key = s.scenario if s.variation == "none" else f"{s.scenario} [{s.variation}]"
        passed, failed = self._counts.get(key, (0, 0))
        self._counts[key] = (passed + result.ok, failed + (not result.ok))
        self._progress.advance(self._task)
        speed = self._progress.tasks[0].speed
        self._progress.update(self._task, rate=f"{60 * speed:.1f} runs/min" if speed else "")
        self._group.renderables[1] = self._table()

    def _table(self):
        from rich.table import Table

        table = Table(box=None, show_header=bool(self._counts), pad_edge=False)
        for name in ("scenario", "pass", "fail"):
            table.add_column(name, justify="left" if name == "scenario" else "right")
        for key, (passed, failed) in self._counts.items():
            table.add_row(key, str(passed), f"[red]{failed}[/red]" if failed else "0")
        return table


def reporter(total: int, skipped: int, quiet: bool):
    """A context manager that is also the progress callback: the bar where stderr is a
    terminal and ``quiet`` is off, lines otherwise."""
    if quiet or not sys.stderr.isatty():
        return Lines()
    return Bar(total, skipped)
