"""Names: which characters a name may hold, look-alike names, and did-you-mean.

Names are compared exactly, in NFC (the whole text is NFC before lexing). They are not
NFKC-normalised: a compatibility character (fullwidth `ｉｓ`, circled `①`, the ligature
`ﬁ`, the fraction `½`, U+FDFA...) is refused where it stands, because NFKC would turn it
into something else (a keyword, a number, text that is not a name). So are invisible
(default-ignorable) characters such as U+3164 HANGUL FILLER, which make names that look
empty or identical.

What remains may still look alike: Latin `p` and Cyrillic `р`. A *skeleton* maps each
letter of a small table of Latin/Greek/Cyrillic look-alikes to one representative; two
declared names with one skeleton draw a `confusable-name` warning, one name mixing
Cyrillic with Latin or Greek, or Latin with a Greek look-alike of a Latin letter, draws
`mixed-script`. Greek letters that look like no Latin one (`Δp3`, `θ3`, `σx`) are the
usual mathematical prefixes and pass.
"""

from __future__ import annotations

import difflib
import re
import unicodedata
from collections.abc import Iterable

from ..errors import DiagnosticSink
from ..span import Span
from . import ast
from .vocabulary import KEYWORDS

# Default-ignorable code points (Unicode's Default_Ignorable_Code_Point, written out here
# as ranges): they render as nothing, or as nothing visible, in most contexts.
_IGNORABLE = (
    (0x00AD, 0x00AD), (0x034F, 0x034F), (0x061C, 0x061C), (0x115F, 0x1160),
    (0x17B4, 0x17B5), (0x180B, 0x180F), (0x200B, 0x200F), (0x202A, 0x202E),
    (0x2060, 0x206F), (0x3164, 0x3164), (0xFE00, 0xFE0F), (0xFEFF, 0xFEFF),
    (0xFFA0, 0xFFA0), (0xFFF0, 0xFFF8), (0x1BCA0, 0x1BCA3), (0x1D173, 0x1D17A),
    (0xE0000, 0xE0FFF),
)

# Look-alikes -> one representative (a skeleton letter). Latin is the reference script;
# Cyrillic letters with a Greek twin but no Latin one map to the Greek letter.
_ACROSS = {
    # Cyrillic small, capital
    "а": "a", "е": "e", "о": "o", "р": "p", "с": "c", "у": "y", "х": "x",
    "ѕ": "s", "і": "i", "ј": "j", "һ": "h", "ԁ": "d", "ԛ": "q", "ԝ": "w", "ӏ": "l",
    "А": "A", "В": "B", "Е": "E", "К": "K", "М": "M", "Н": "H", "О": "O", "Р": "P",
    "С": "C", "Т": "T", "Х": "X", "Ѕ": "S", "І": "I", "Ј": "J", "Ү": "Y", "Ԛ": "Q",
    "Ԝ": "W", "Ӏ": "I", "Г": "Γ", "П": "Π", "Ф": "Φ",
    # Greek small, capital
    "ο": "o", "ρ": "p", "ν": "v", "ι": "i", "κ": "k", "υ": "u", "χ": "x", "ϲ": "c",
    "ϳ": "j", "Α": "A", "Β": "B", "Ε": "E", "Ζ": "Z", "Η": "H", "Ι": "I", "Κ": "K",
    "Μ": "M", "Ν": "N", "Ο": "O", "Ρ": "P", "Τ": "T", "Υ": "Y", "Χ": "X", "Ϲ": "C",
}
# Within Latin and the digits, for declared names only: capital I and 1 look like l, 0 like O.
_WITHIN = {"I": "l", "1": "l", "0": "O"}
_LOOKALIKES = {**{k: _WITHIN.get(v, v) for k, v in _ACROSS.items()}, **_WITHIN}
_SCRIPTS = ("LATIN", "GREEK", "CYRILLIC")
_NAME = re.compile(r"[^\W\d]\w*")  # grammar.lark's NAME, less its keyword guard


def label(ch: str) -> str:
    """`U+0440 CYRILLIC SMALL LETTER ER`."""
    return f"U+{ord(ch):04X} {unicodedata.name(ch, 'unnamed character')}"


def shown(text: str) -> str:
    """`text` with its invisible characters written as \\uXXXX, for messages."""
    return "".join(f"\\u{ord(c):04x}" if is_invisible(c) or not c.isprintable() else c
                   for c in text)


def is_invisible(ch: str) -> bool:
    cp = ord(ch)
    return any(lo <= cp <= hi for lo, hi in _IGNORABLE)


def is_compat(ch: str) -> bool:
    """A compatibility character: NFKC changes it."""
    return unicodedata.normalize("NFKC", ch) != ch


def _nfkc_hint(text: str) -> str:
    folded = unicodedata.normalize("NFKC", text)
    if folded in KEYWORDS:
        return f"its NFKC form is the keyword '{folded}': write keywords in plain ASCII letters"
    if _NAME.fullmatch(folded) and not any(map(is_invisible, folded)):
        return f"write '{folded}', its NFKC form"
    return f"its NFKC form '{shown(folded)}' is not a name: names are letters, digits and '_'"


def name_problem(text: str) -> tuple[int, str, str, str] | None:
    """(index of the culprit character, code, message, hint) for a name the language
    refuses although the grammar lexed it: invisible or compatibility characters."""
    for i, ch in enumerate(text):
        if is_invisible(ch):
            return (i, "invisible-character",
                    f"name '{shown(text)}' holds the invisible character {label(ch)}",
                    "invisible characters make names that look empty or alike; remove it")
    if unicodedata.normalize("NFKC", text) != text:
        i = next((i for i, ch in enumerate(text) if is_compat(ch)), 0)
        return (i, "compat-character",
                f"name '{text}' holds the compatibility character '{text[i]}' ({label(text[i])})",
                _nfkc_hint(text))
    return None


def char_problem(ch: str) -> tuple[str, str, str] | None:
    """(code, message, hint) for a character that stops the lexer, where it is one of the
    invisible or compatibility characters (fullwidth digits and punctuation, NBSP...)."""
    if is_invisible(ch):
        return ("invisible-character", f"invisible character {label(ch)}",
                "it makes the text look different from how it parses; remove it")
    if is_compat(ch):
        folded = unicodedata.normalize("NFKC", ch)
        plain = "a plain space" if folded.isspace() else f"'{shown(folded)}'"
        return ("compat-character", f"unexpected compatibility character '{shown(ch)}' ({label(ch)})",
                f"write {plain}, its NFKC form")
    return None


# --- look-alikes ----------------------------------------------------------------------------


def skeleton(name: str) -> str:
    return "".join(_LOOKALIKES.get(c, c) for c in name)


def _across(text: str) -> str:
    return "".join(_ACROSS.get(c, c) for c in text)


def fold(name: str) -> str:
    """The key of did-you-mean: case and the other scripts' look-alikes of Latin letters
    ignored (`Рump`, `pump`); I and l stay apart, since case is ignored."""
    return _across(_across(name).casefold())


def script(ch: str) -> str | None:
    if not ch.isalpha():
        return None
    word = unicodedata.name(ch, "").split(" ", 1)[0]
    return "GREEK" if word == "COPTIC" else word if word in _SCRIPTS else None


def _latin_twin(ch: str) -> str | None:
    twin = _ACROSS.get(ch)
    return twin if twin is not None and twin.isascii() else None


def mixed_script(name: str) -> str | None:
    """A hint naming the odd letter out, where `name` mixes Cyrillic with Latin or Greek
    letters, or Latin with a Greek letter that looks like a Latin one."""
    scripts = {s for s in map(script, name) if s}
    if "CYRILLIC" in scripts and len(scripts) > 1:
        odd = [c for c in name if script(c) == "CYRILLIC"]
        ours = "Cyrillic and " + " and ".join(s.title() for s in sorted(scripts - {"CYRILLIC"}))
    elif scripts == {"LATIN", "GREEK"}:
        odd = [c for c in name if script(c) == "GREEK" and _latin_twin(c)]
        ours = "Latin and Greek"
    else:
        return None
    if not odd:
        return None
    ch = next((c for c in odd if _latin_twin(c)), odd[0])
    twin = _latin_twin(ch)
    looks = f", which looks like Latin '{twin}'" if twin else ""
    return f"it mixes {ours} letters: '{ch}' is {label(ch)}{looks}"


def difference(name: str, other: str) -> str | None:
    """Why `name` is not `other` although they look alike: the first letter that differs."""
    for a, b in zip(name, other):
        if a != b:
            if a.casefold() == b.casefold():
                return None
            return f"'{a}' here is {label(a)}, not {label(b)}"
    return None


# --- did you mean ---------------------------------------------------------------------------


def did_you_mean(name: str, candidates: Iterable) -> str | None:
    """A hint naming the candidate `name` most likely meant: the same letters up to case or
    look-alikes first (`ps` for `PS`, Cyrillic `р` for `p`), then the closest spelling."""
    pool = list(dict.fromkeys(str(c) for c in candidates))
    name = str(name)
    if not pool:
        return None
    key = fold(name)
    for cand in pool:
        if cand != name and fold(cand) == key:
            why = difference(name, cand)
            if why is None:
                return f"did you mean '{cand}'? names are case-sensitive"
            return f"did you mean '{cand}'? {why}"
    close = difflib.get_close_matches(name, pool, n=1, cutoff=0.6)
    if not close:
        keys = {fold(c): c for c in reversed(pool)}
        folded = difflib.get_close_matches(key, list(keys), n=1, cutoff=0.6)
        close = [keys[folded[0]]] if folded else []
    return f"did you mean '{close[0]}'?" if close else None


def edit_distance(a: str, b: str) -> int:
    """Levenshtein distance with adjacent transpositions (optimal string alignment)."""
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        prev2, prev = prev, cur
    return prev[-1]


def closest_keyword(word: str, keywords: Iterable[str]) -> str | None:
    """The keyword `word` is a typo of (case ignored): one edit away for keywords of up to
    four letters, two for longer ones; on a tie the first in `keywords` order."""
    key = fold(word)
    best, best_d = None, None
    for kw in keywords:
        d = edit_distance(key, kw)
        if d <= (1 if len(kw) <= 4 else 2) and d < len(key) and (best_d is None or d < best_d):
            best, best_d = kw, d
    return best


# --- the checker's part ---------------------------------------------------------------------


def _where(span: Span) -> str:
    return f"line {span.line}" if span.line > 0 else "elsewhere"


def declared_names(ruleset: ast.RuleSet):
    """(namespace, name, span, what) of every name the ruleset declares, once each."""
    for kind, decls in (("input", ruleset.inputs), ("output", ruleset.outputs),
                        ("fact", ruleset.facts), ("event", ruleset.events),
                        ("counter", ruleset.counters)):
        for d in decls:
            yield "name", d.name, d.span, kind
    for ts in ruleset.termsets:
        yield "termset", ts.name, ts.span, "term set"
        for lab in ts.partition.labels if ts.partition else ():
            yield f"termset {ts.name}", lab, ts.partition.span, "term"
        for t in ts.terms:
            yield f"termset {ts.name}", t.name, t.span, "term"
    for var in ruleset.inputs + ruleset.outputs:
        for t in var.terms:
            yield f"var {var.name}", t.name, t.span, "term"
    for b in ruleset.blocks:
        yield "block", b.name, b.span, "block"
        for r in b.rules:
            if r.name is not None:
                yield "rule", r.name, r.span, "rule"


def check_names(ruleset: ast.RuleSet, sink: DiagnosticSink) -> None:
    """Warnings: two declared names that look alike (`confusable-name`), one name that mixes
    scripts (`mixed-script`). Terms of a variable are compared with those of its sets."""
    found = list(declared_names(ruleset))
    spaces: dict[str, list] = {}
    for space, name, span, what in found:
        spaces.setdefault(space, []).append((name, span, what))
    for var in ruleset.inputs + ruleset.outputs:  # a variable's terms: its sets' and its own
        own = spaces.get(f"var {var.name}", [])
        shared = [x for ts in dict.fromkeys(var.uses) for x in spaces.get(f"termset {ts}", [])]
        if shared and (own or len(var.uses) > 1):
            spaces[f"var {var.name}"] = shared + own
    pairs: set[tuple[str, str]] = set()
    for items in spaces.values():
        first: dict[str, tuple] = {}
        for name, span, what in items:
            seen = first.setdefault(skeleton(name), (name, span, what))
            if seen[0] != name and (name, seen[0]) not in pairs:
                pairs.add((name, seen[0]))
                why = difference(name, seen[0]) or "they differ in look-alike letters"
                sink.warning("confusable-name", f"{what} '{name}' looks like {seen[2]} "
                             f"'{seen[0]}' ({_where(seen[1])}) but is a different name", span, why)
    done = {n for pair in pairs for n in pair}  # one warning about a name is enough
    for _, name, span, what in found:  # `іn` with a Cyrillic i reads as the keyword `in`
        if name not in done and _across(name) != name and fold(name) in KEYWORDS:
            done.add(name)
            sink.warning("confusable-name", f"{what} '{name}' looks like the keyword "
                         f"'{fold(name)}'", span, difference(name, fold(name)))
    for _, name, span, what in found:
        hint = mixed_script(name) if name not in done else None
        if hint:
            done.add(name)
            sink.warning("mixed-script", f"{what} name '{name}' mixes scripts", span, hint)
