"""Which of the paper's digging decisions an episode took (Fig. 4 a-d), judged from the
recorded episode and the ground truth, for cases beyond a scenario's own ranges.

A varied case need not call for the scenario's own decision: a stone moved below the cut is
never met (the right outcome is to follow the path), and one moved later along the path is
met "after a long dug path", where the paper's rules lift over it rather than dig it out. So
an episode is judged twice: which decision it took (the first of ``DECISIONS`` whose
criterion holds, `experiments.verdicts`), and whether that is a decision the case allows: the
scenario's own, "follow" alone for a stone off the cut, and the alternatives a variation
names (`Variation.also_allowed`: a stone moved along the path may be met where the rules
choose the neighbouring decision).
Nothing here steers the run; it only names what happened.
"""

from __future__ import annotations

from dataclasses import dataclass

from .verdicts import JUDGES, Context, with_faults

# checked in this order: a return or a dug-out stone is what happened even if the path was
# also followed for a while; "follow" last, it only holds when nothing was avoided
DECISIONS = ("return", "dig_out", "lift_over", "follow")


@dataclass(frozen=True)
class Decision:
    """``taken``: the decision whose criterion the episode meets (None: none of them);
    ``allowed``: the decisions this case admits; ``stone_on_cut``: the stone's top lies above
    the planned tip depth within the path's radial span (ground truth); ``reason``: what
    the scenario's own criterion and the loop's faults said."""

    scenario: str
    seed: int
    variation: str
    taken: str | None
    allowed: tuple[str, ...]
    stone_on_cut: bool
    reason: str
    faults: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return self.taken in self.allowed and not self.faults

    def line(self) -> str:
        verdict = "ok" if self.ok else "FAIL"
        faults = f"; faults: {', '.join(self.faults)}" if self.faults else ""
        return (f"{self.scenario} {self.variation} seed {self.seed}: {verdict} - took "
                f"{self.taken or 'no decision'} (allowed: {', '.join(self.allowed)}){faults}; "
                f"{self.reason}")


def stone_on_cut(ctx: Context) -> bool:
    """The rock's top above the planned tip depth, and its radial extent overlapping the path."""
    if ctx.rock_box is None or ctx.planned is None:
        return False
    r0, r1, _, top = ctx.rock_box
    path_r, path_z = ctx.planned[:, 0], ctx.planned[:, 1]
    return bool(top > path_z.min() and r1 >= path_r.min() and r0 <= path_r.max())


def allowed_decisions(ctx: Context, variation=None) -> tuple[str, ...]:
    """Follow for a stone off the cut; otherwise the scenario's decision and the alternatives
    ``variation`` (a `Variation`, or None) admits."""
    if not stone_on_cut(ctx):
        return ("follow",)
    return variation.allowed(ctx.label) if variation is not None else (ctx.label,)


def taken_decision(episode, ctx: Context, row: int = 0) -> str | None:
    for label in DECISIONS:
        if label == "follow" or ctx.rock_box is not None:
            if JUDGES[label](episode, ctx, row).ok:
                return label
    return None


def judge_decision(episode, ctx: Context, seed: int, variation, row: int = 0) -> Decision:
    """``variation``: the `Variation` the episode ran under."""
    own = with_faults(JUDGES[ctx.label](episode, ctx, row), episode, row)
    faults = tuple(part for part in own.reason.split("; ")
                   if part.startswith(("watchdog", "ended at the time limit")))
    return Decision(ctx.name, seed, variation.name, taken_decision(episode, ctx, row),
                    allowed_decisions(ctx, variation), stone_on_cut(ctx), own.reason, faults)


def decision_counts(decisions) -> dict[str, int]:
    """How often each decision (and 'none') was taken, in DECISIONS order."""
    taken = [d.taken or "none" for d in decisions]
    return {k: taken.count(k) for k in (*DECISIONS, "none") if k in taken}


def summary_rows(decisions) -> list[tuple[str, str, int, int, dict[str, int], list]]:
    """(variation, scenario, ok, n, decision counts, failing decisions) per group, in order."""
    groups: dict[tuple[str, str], list[Decision]] = {}
    for d in decisions:
        groups.setdefault((d.variation, d.scenario), []).append(d)
    return [(v, s, sum(d.ok for d in ds), len(ds), decision_counts(ds), [d for d in ds if not d.ok])
            for (v, s), ds in groups.items()]


def markdown(decisions, seconds: float, workers: int, seeds) -> str:
    seeds = list(seeds)
    lines = [f"{len(decisions)} episodes, seeds {seeds[0]}..{seeds[-1]} per case, "
             f"{seconds:.0f} s wall time with {workers} worker{'s' if workers != 1 else ''}.", "",
             "| variation | scenario | allowed decision taken | decisions taken | failures (seed: cause) |",
             "|---|---|---|---|---|"]
    for v, s, ok, n, counts, bad in summary_rows(decisions):
        taken = ", ".join(f"{k} {c}" for k, c in counts.items())
        fails = "; ".join(f"{d.seed}: took {d.taken or 'no decision'}"
                          f"{' (' + ', '.join(d.faults) + ')' if d.faults else ''} - {d.reason}"
                          for d in bad) or "-"
        lines.append(f"| {v} | {s} | {ok}/{n} ({100.0 * ok / max(n, 1):.0f} %) | {taken} | {fails} |")
    return "\n".join(lines) + "\n"

