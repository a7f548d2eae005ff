"""Rules as tables: per output, the cell of active input terms -> the terms it concludes.

An eligible rule's premise is `x is T` or a conjunction of such, each input at most once,
no hedges. All rules concluding one output read the same inputs; the output's table is
indexed by the partition rank of each input's term. At evaluation each input has a pair
of adjacent ranks (j, j + 1), so 2^d corners of the table can fire; their conclusions are
packed per pair cell, 8 bits each, 4 to an int32 word, so one gather reads them all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..static import And, CounterCmp, FactIs, Is, IsAny, Not, Or, walk

CODE_BITS = 8
NO_RULE = (1 << CODE_BITS) - 1  # the code of a corner no rule concludes
PER_WORD = 32 // CODE_BITS
MAX_TABLE_INPUTS = 4  # 16 corners per output; beyond, the dense kernel is the better path
MAX_PAIR_CELLS = 1 << 20  # pair cells of one output's table (host memory and compile time)


@dataclass(frozen=True, eq=False)
class OutputTable:
    """The rules of one output as a table over its inputs' pair cells."""

    output: int
    inputs: tuple[int, ...]  # input indices, in order (the table's axes)
    slots: int  # conclusions per corner (rules with one premise and different terms)
    words: np.ndarray  # (pair cells, n words) int32, row-major over `inputs`' pair indices
    n_rules: int

    @property
    def n_corners(self) -> int:
        return 1 << len(self.inputs)


NOT_PLAIN = {IsAny: "`is any`", FactIs: "a fact", CounterCmp: "a counter comparison",
             Not: "`not`", Or: "`or`"}  # what a premise node other than `is`/`and` is


def premise_terms(premise) -> list[int] | str:
    """The input term ids of a conjunction of plain `x is T`, or what else it holds."""
    terms = []
    for node in walk(premise):
        if isinstance(node, Is):
            if node.hedges:
                return f"a hedge ({' '.join(node.hedges)})"
            terms.append(node.term)
        elif not isinstance(node, And):
            return NOT_PLAIN.get(type(node), type(node).__name__)
    return terms


def _pack(codes: np.ndarray) -> np.ndarray:
    """(cells, corners * slots) codes < 256 -> (cells, words) int32, 4 codes per word."""
    n = codes.shape[1]
    width = -(-n // PER_WORD)
    padded = np.full((codes.shape[0], width * PER_WORD), NO_RULE, dtype=np.int64)
    padded[:, :n] = codes
    shifts = CODE_BITS * np.arange(PER_WORD)
    words = (padded.reshape(len(codes), width, PER_WORD) << shifts).sum(axis=2)
    return words.astype(np.uint32).view(np.int32)


def output_table(o: int, rules: list[tuple[dict[int, int], int]], pairs: dict[int, int],
                 name: str) -> OutputTable | str:
    """The table of output o from its rules ({input: rank}, concluded term), or why not.
    pairs: input -> number of pair cells."""
    inputs = sorted({v for premise, _ in rules for v in premise})
    if any(sorted(premise) != inputs for premise, _ in rules):
        return f"the rules concluding output {name!r} do not all read the same inputs"
    if len(inputs) > MAX_TABLE_INPUTS:
        return f"the rules concluding output {name!r} read {len(inputs)} inputs " \
               f"(at most {MAX_TABLE_INPUTS})"
    shape = [pairs[v] for v in inputs]
    n_cells = int(np.prod(shape, dtype=np.int64))
    if n_cells > MAX_PAIR_CELLS:
        return f"output {name!r} has a table of {n_cells} pair cells (at most {MAX_PAIR_CELLS})"
    at: dict[tuple[int, ...], list[int]] = {}
    for premise, term in rules:
        key = tuple(premise[v] for v in inputs)
        if term not in at.setdefault(key, []):
            at[key].append(term)
    slots = max((len(t) for t in at.values()), default=1)
    d = len(inputs)
    sizes = [n + 1 for n in shape]  # terms per input
    by_rank = np.full((int(np.prod(sizes, dtype=np.int64)), slots), NO_RULE, dtype=np.int64)
    for key, terms in at.items():
        by_rank[np.ravel_multi_index(key, sizes), : len(terms)] = terms
    cells = np.indices(shape).reshape(d, -1)  # (d, cells): each input's pair index
    codes = np.empty((n_cells, (1 << d) * slots), dtype=np.int64)
    for corner in range(1 << d):
        bits = np.asarray([(corner >> i) & 1 for i in range(d)], dtype=np.int64)[:, None]
        rank = np.ravel_multi_index(tuple(cells + bits), sizes) if d else np.zeros(1, np.int64)
        codes[:, corner * slots:(corner + 1) * slots] = by_rank[rank]
    return OutputTable(o, tuple(inputs), slots, _pack(codes), len(rules))
