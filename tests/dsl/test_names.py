"""Names: compatibility and invisible characters are refused where they stand, look-alike
names draw warnings, did-you-mean sees through case and look-alikes, and a misspelt
keyword is named as one (names.py, syntax_errors.py, transform.py)."""

from __future__ import annotations

import re
import string
import unicodedata

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from digfuzz.dsl import check, format_ruleset, parse
from digfuzz.dsl.names import (
    closest_keyword,
    did_you_mean,
    edit_distance,
    fold,
    is_compat,
    is_invisible,
    mixed_script,
    name_problem,
    skeleton,
)
from digfuzz.dsl.syntax_errors import terminal_texts
from digfuzz.dsl.vocabulary import CONTEXT_WORDS, ITEM_KEYWORDS, KEYWORDS
from digfuzz.errors import DslError, DslSyntaxError
from digfuzz.rulesets import path as shipped
from digfuzz.span import normalise
from tests.profile import examples

HEAD = ("ruleset r\nterms lv = uniform S M L\ninput x in [0, 1] uses lv\n"
        "output y in [-1, 1] default 0 uses lv\n")  # four lines
OK_RULE = "block b {\n  rule 1: if x is L then y is M\n}\n"


def codes(text: str) -> list[tuple[str, int, int]]:
    return [(d.code, d.span.line, d.span.col) for d in check(parse(text))]


def first(text: str):
    with pytest.raises(DslError) as info:
        check_all(text)
    return info.value.first


def check_all(text: str) -> None:
    from digfuzz.dsl import parse_checked

    parse_checked(text, "t.fz")


# --- the tables --------------------------------------------------------------------------


def test_keywords_are_the_grammars():
    assert KEYWORDS | CONTEXT_WORDS == {t for t in terminal_texts().values() if t.isalpha()}
    assert not KEYWORDS & CONTEXT_WORDS
    assert set(ITEM_KEYWORDS) <= KEYWORDS


def test_no_name_character_changes_under_nfc_or_lexes_apart():
    """Every character the lexer puts in a NAME and names.py lets through is NFKC-stable,
    so NFC-stable: the formatter prints it as it is and it lexes back the same."""
    word = re.compile(r"\w")
    for cp in range(0x110000):
        ch = chr(cp)
        if word.fullmatch(ch) and name_problem("a" + ch) is None:
            assert unicodedata.normalize("NFC", ch) == ch, hex(cp)
            assert not is_invisible(ch), hex(cp)


# --- did you mean ---------------------------------------------------------------------------


@pytest.mark.parametrize("name, pool, hint", [
    ("ps", ["PS", "PM"], "did you mean 'PS'? names are case-sensitive"),
    ("DP", ["dp", "dq"], "did you mean 'dp'? names are case-sensitive"),
    ("\u0440ump", ["pump", "dump"],  # Cyrillic er
     ("did you mean 'pump'? '\u0440' here is U+0440 CYRILLIC SMALL LETTER ER, not U+0070 LATIN "
      "SMALL LETTER P")),
    ("\u03bfpen", ["open"],  # Greek omicron
     ("did you mean 'open'? '\u03bf' here is U+03BF GREEK SMALL LETTER OMICRON, not U+006F "
      "LATIN SMALL LETTER O")),
    ("\u0420UMP", ["pump"],  # Cyrillic capital er, and the case
     ("did you mean 'pump'? '\u0420' here is U+0420 CYRILLIC CAPITAL LETTER ER, not U+0070 "
      "LATIN SMALL LETTER P")),
    ("LL", ["S", "M", "L"], "did you mean 'L'?"),
    ("triangel", ["triangle", "trapezoid"], "did you mean 'triangle'?"),
    ("PRESURE", ["pressure"], "did you mean 'pressure'?"),  # case and a typo at once
    ("zzz", ["x", "y"], None),
    ("x", [], None),
])
def test_did_you_mean(name, pool, hint):
    assert did_you_mean(name, pool) == hint


def test_did_you_mean_prefers_the_same_letters_to_a_close_spelling():
    assert did_you_mean("ps", ["p", "PS"]) == "did you mean 'PS'? names are case-sensitive"


@pytest.mark.parametrize("word, pool, expected", [
    ("inptu", ITEM_KEYWORDS, "input"),     # transposition
    ("ouptut", ITEM_KEYWORDS, "output"),
    ("fcat", ITEM_KEYWORDS, "fact"),
    ("blok", ITEM_KEYWORDS, "block"),
    ("INPUT", ITEM_KEYWORDS, "input"),     # case
    ("\u0456nput", ITEM_KEYWORDS, "input"),  # Cyrillic i
    ("countr", ("counter", "counts"), "counter"),  # a tie: the first offered wins
    ("countr", ("counts", "counter"), "counts"),
    ("vry", ("not", "very", "somewhat"), "very"),
    ("i", ("in", "if", "is"), None),        # one letter is never a keyword typo
    ("x", ("or", "and"), None),
    ("hot", ITEM_KEYWORDS, None),
    ("facts_and_more", ITEM_KEYWORDS, None),
])
def test_closest_keyword(word, pool, expected):
    assert closest_keyword(word, pool) == expected


def test_edit_distance_counts_a_transposition_once():
    assert edit_distance("inptu", "input") == 1
    assert edit_distance("kitten", "sitting") == 3
    assert edit_distance("", "abc") == 3


def test_skeleton_and_fold():
    assert skeleton("\u0440ump") == skeleton("pump")
    assert skeleton("Il1") == "lll" and skeleton("x0") == "xO"
    assert fold("\u0420UMP") == "pump"
    assert fold("IS") != fold("LS")  # case is folded, so I and l stay apart


# --- characters a name may not hold --------------------------------------------------------


@pytest.mark.parametrize("name, index, code", [
    ("\uff49\uff53", 0, "compat-character"),    # fullwidth `is`
    ("\u2460", 0, "compat-character"),           # circled digit one
    ("\u00bdx", 0, "compat-character"),          # vulgar fraction one half
    ("\ufdfa", 0, "compat-character"),           # an Arabic ligature that NFKC makes 4 words
    ("\ufb01le", 0, "compat-character"),         # ligature fi
    ("x\u00b2", 1, "compat-character"),          # superscript two
    ("\u00b5m", 0, "compat-character"),          # micro sign (NFKC: Greek mu)
    ("\u3164", 0, "invisible-character"),        # Hangul filler
    ("a\u115f", 1, "invisible-character"),
    ("a\u1160b", 1, "invisible-character"),
    ("ab\uffa0", 2, "invisible-character"),      # halfwidth Hangul filler (also compat)
])
def test_name_problem(name, index, code):
    found = name_problem(name)
    assert found is not None and found[:2] == (index, code), found


@pytest.mark.parametrize("name", ["p3", "\u0394p3", "\u03b83", "dig_out", "\u00e9t\u00e9",
                                  "\u4e2d\u6587", "\uac00", "\u03bc", "\u0440\u0443\u0441"])
def test_ordinary_names_have_no_problem(name):
    assert name_problem(name) is None


@pytest.mark.parametrize("ch", ["\u200b", "\u2060", "\ufeff", "\u00ad", "\ufe0f"])
def test_invisible_characters_between_tokens_are_named(ch):
    d = first(HEAD + f"fact ho{ch}t\n" + OK_RULE)
    assert (d.code, d.span.line, d.span.col) == ("invisible-character", 5, 8)


@pytest.mark.parametrize("ch", ["\u3000", "\u00a0", "\uff1d", "\uff11"])
def test_compatibility_characters_between_tokens_are_named(ch):
    d = first(HEAD + f"input z in [0, 1]{ch}uses lv\n" + OK_RULE)
    assert (d.code, d.span.line, d.span.col) == ("compat-character", 5, 18)
    assert unicodedata.normalize("NFKC", ch) in d.hint or "plain space" in d.hint


def test_a_fullwidth_keyword_is_never_a_keyword():
    for text in (HEAD + "\uff46\uff41\uff43\uff54 hot\n" + OK_RULE,   # at the start of an item
                 HEAD + "fact \uff49\uff53\n" + OK_RULE,              # where a name is due
                 HEAD + "block b {\n  rule 1: \uff49\uff46 x is L then y is M\n}\n"):
        with pytest.raises(DslSyntaxError) as info:
            parse(text)
        assert info.value.first.code == "compat-character"
        assert "keyword" in info.value.first.hint


# --- look-alike names ---------------------------------------------------------------------


def test_two_names_that_look_alike_draw_a_warning_at_the_second():
    text = (HEAD + "input pump in [0, 1] uses lv\ninput \u0440ump in [0, 1] uses lv\n" + OK_RULE)
    found = [d for d in check(parse(text)) if d.code == "confusable-name"]
    assert [(d.span.line, d.span.col) for d in found] == [(6, 1)]
    assert found[0].severity == "warning"
    assert "'\u0440ump' looks like input 'pump' (line 5)" in found[0].message
    assert "CYRILLIC SMALL LETTER ER" in found[0].hint
    # one warning about the pair: not a mixed-script one besides
    assert "mixed-script" not in [c for c, _, _ in codes(text)]


def test_look_alike_terms_of_one_variable_draw_a_warning():
    text = HEAD + "input z in [0, 1] uses lv { \u041c = triangle(0, 0.5, 1) }\n" + OK_RULE
    found = [d for d in check(parse(text)) if d.code == "confusable-name"]
    assert len(found) == 1 and found[0].span.line == 5


@pytest.mark.parametrize("name, warned", [
    ("pum\u0440", True),    # Latin with a Cyrillic er
    ("\u03bfpen", True),    # Latin with a Greek omicron
    ("\u0394p3", False),    # Greek Delta as a prefix: the shipped ruleset's style
    ("\u03b8max", False),
    ("\u03c3_x", False),
    ("\u0440\u0443\u0441", False),  # Cyrillic alone
    ("\u0394\u0444", True),  # Greek with Cyrillic
])
def test_mixed_script(name, warned):
    assert (mixed_script(name) is not None) == warned
    text = HEAD + f"input {name} in [0, 1] uses lv\n" + OK_RULE
    assert ("mixed-script" in [c for c, _, _ in codes(text)]) == warned


def test_shipped_ruleset_has_no_name_warnings():
    ruleset = parse(shipped("arm_digging").read_text(encoding="utf-8"))
    assert not [d for d in check(ruleset) if d.code in ("confusable-name", "mixed-script")]


# --- names of the wrong kind ----------------------------------------------------------------


@pytest.mark.parametrize("decl, also, premise, code, hint", [
    ("fact hot", " and hot", "hot is L", "term-on-fact", "a fact is used alone: 'if hot then ...'"),
    ("counter c counts rule 1", "", "c is L", "unknown-variable",
     "'c' is a counter: compare it, e.g. 'c >= 3'"),
    ("event e", " and e", "e is L", "unknown-variable",
     "'e' is an event: events are raised, not read"),
])
def test_a_name_of_another_kind_with_a_term_explains_itself(decl, also, premise, code, hint):
    text = (HEAD + decl + f"\nblock b {{\n  rule 1: if x is L then y is M{also}\n"
            f"  rule 2: if {premise} then y is S\n}}\n")
    found = [d for d in check(parse(text)) if d.code == code]
    assert [(d.span.line, d.span.col, d.hint) for d in found] == [(8, 14, hint)]


@pytest.mark.parametrize("premise, code, hint", [
    ("hot >= 2", "unknown-counter", "'hot' is a fact: a fact is used alone, 'if hot then ...'"),
    ("x >= 2", "unknown-counter", "'x' is an input: write 'x is TERM'"),
    ("y", "unknown-fact", "'y' is an output: premises read inputs, facts and counters"),
    ("x is vry", "unknown-term",
     "'vry' looks like the hedge 'very', which comes before a term: 'x is very TERM'"),
])
def test_other_misuses_in_a_premise_explain_themselves(premise, code, hint):
    text = (HEAD + "fact hot\nblock b {\n  rule 1: if x is L then y is M and hot\n"
            f"  rule 2: if {premise} then y is S\n}}\n")
    found = [d for d in check(parse(text)) if d.code == code]
    assert [(d.span.line, d.span.col, d.hint) for d in found] == [(8, 14, hint)]


def test_a_name_that_looks_like_a_keyword_draws_a_warning():
    text = HEAD + "input \u0456n in [0, 1] uses lv\n" + OK_RULE  # Cyrillic i
    (d,) = [d for d in check(parse(text)) if d.code == "confusable-name"]
    assert d.message == "input '\u0456n' looks like the keyword 'in'" and d.span.line == 5
    assert not [d for d in check(parse(HEAD + "input IN in [0, 1] uses lv\n" + OK_RULE))
                if d.code == "confusable-name"]  # plain Latin in another case: no look-alike


def test_a_fact_typo_swallowed_by_uniform_is_explained_where_the_fact_is_used():
    text = (HEAD.replace("uniform S M L\n", "uniform S M L\nevnet done\n")
            + "block b {\n  rule 1: if x is L then y is M and done\n}\n")
    (d,) = [d for d in check(parse(text)) if d.code == "unknown-fact"]
    assert d.hint == ("'evnet done' reads as two labels of term set 'lv' (line 2): did you "
                      "mean 'event done'?")


def test_a_terms_typo_swallowed_by_uniform_is_refused():
    text = HEAD.replace("uniform S M L\n", "uniform S M L\ntemrs sh { a = triangle(0, 0.5, 1) }\n")
    with pytest.raises(DslSyntaxError) as info:
        parse(text + OK_RULE)
    d = info.value.first
    assert (d.code, d.span.line, d.span.col) == ("unknown-keyword", 3, 1)
    assert d.message == "unknown keyword 'temrs': did you mean 'terms'?"


def test_labels_on_several_lines_stay_labels():
    text = HEAD.replace("uniform S M L\n", "uniform S M\n  L LL\n") + OK_RULE
    assert parse(text).termsets[0].partition.labels == ("S", "M", "L", "LL")


# --- hedges -----------------------------------------------------------------------------


@pytest.mark.parametrize("premise, col, hedge", [
    ("x is vry L", 19, "very"),
    ("x is somwhat L", 19, "somewhat"),
    ("x is very extremly L", 24, "extremely"),
    ("(x is seldm L)", 20, "seldom"),
    ("x is L and x is nto S", 30, "not"),
])
def test_a_misspelt_hedge_is_reported_at_the_hedge(premise, col, hedge):
    d = first(HEAD + f"block b {{\n  rule 1: if {premise} then y is M\n}}\n")
    assert (d.code, d.span.line, d.span.col) == ("unknown-hedge", 6, col)
    assert d.message.endswith(f"did you mean '{hedge}'?")


def test_a_word_after_is_that_is_no_hedge_typo_still_reads_as_missing_then():
    d = first(HEAD + "block b {\n  rule 1: if x is A y is B\n}\n")
    assert d.code == "missing-then"


# --- misspelt keywords: a property -----------------------------------------------------------

# A valid file with every top-level keyword. Its fact and event carry a description and a
# threshold: a bare `fcat hot` straight after a `uniform` list is two more labels, which is
# grammatical (the checker explains it where `hot` is used: see above).
ITEMS = [
    ['include "lib.fz"'],
    ["operators { and = min }"],
    ["terms sh { a = triangle(0, 0.5, 1) }"],
    ["terms lv = uniform S M L"],
    ["input x in [0, 1] from [0, 5] bar uses lv"],
    ["output y in [-1, 1] default 0 uses lv"],
    ['fact hot "desc"'],
    ["event done above 0.5"],
    ["counter tries counts rule 1 gap 5 ticks"],
    ["block b {", "  rule 1: if x is L then y is M and hot", "}"],
]
LETTERS = string.ascii_letters


@st.composite
def typo_files(draw):
    """(text, line, col, keyword): one keyword of a valid file misspelt by one deletion,
    transposition or substitution (which leaves it no keyword)."""
    lines = ['ruleset r "d"'] + [ln for item in draw(st.permutations(ITEMS)) for ln in item]
    at = draw(st.sampled_from([i for i, ln in enumerate(lines) if ln.split()[0] in KEYWORDS]))
    keyword = lines[at].split()[0]
    i = draw(st.integers(0, len(keyword) - 1))
    kind = draw(st.sampled_from(["delete", "transpose", "substitute"]))
    if kind == "delete":
        typo = keyword[:i] + keyword[i + 1:]
    elif kind == "transpose" and i + 1 < len(keyword) and keyword[i] != keyword[i + 1]:
        typo = keyword[:i] + keyword[i + 1] + keyword[i] + keyword[i + 2:]
    else:
        letter = draw(st.sampled_from(LETTERS).filter(lambda c: c != keyword[i]))
        typo = keyword[:i] + letter + keyword[i + 1:]
    # one edit can make another keyword (rule -> role): that is no typo, draw again
    assume(typo not in KEYWORDS)
    col = lines[at].index(keyword) + 1
    lines[at] = lines[at].replace(keyword, typo, 1)
    return "\n".join(lines) + "\n", at + 1, col, keyword


def test_the_typo_file_is_valid_untypoed():
    text = "\n".join(['ruleset r "d"'] + [ln for item in ITEMS for ln in item]) + "\n"
    parse(text)


@settings(max_examples=examples(300))
@given(typo_files())
def test_a_misspelt_keyword_is_named_at_its_place(case):
    text, line, col, keyword = case
    with pytest.raises(DslSyntaxError) as info:
        parse(text)
    d = info.value.first
    assert (d.code, d.span.line, d.span.col) == ("unknown-keyword", line, col), d.render()
    assert d.message.endswith(f": did you mean '{keyword}'?"), d.message


# --- whatever is accepted formats to text that parses back -------------------------------------

HOSTILE = (
    "abcxyzXYZ_019"
    "\u0394\u03b8\u03c1\u03bf\u03b1\u03a9"                 # Greek, look-alikes among them
    "\u0440\u0430\u0435\u0445\u0420\u041c"                 # Cyrillic look-alikes
    "\uff41\uff49\uff53\uff11\u2460\u00bd\u00b2\ufb01\ufdfa\u00b5"  # compatibility characters
    "\u3164\u115f\u1160\uffa0\u200b\u00ad"                 # invisible
    "\u00e9\u0301\u212b\u2126\u1100\u1161\uac00\u4e2d"     # NFC business: é, e + acute, Å...
    "\u0bf5\u16ee\u09f4"                                   # digits/numbers that are \\w
)
NAMES = st.text(alphabet=HOSTILE, min_size=1, max_size=4) | st.text(
    alphabet=st.characters(categories=["Lu", "Ll", "Lo", "Lm", "Lt", "Nl", "No", "Nd", "Mn"]),
    min_size=1, max_size=3)


def template(a, t, u, f, b, r):
    return (f"ruleset r\ninput {a} in [0, 1] from [0, 1] {u} {{ {t} = triangle(0, 0.5, 1) }}\n"
            "output y in [0, 1] default 0 { M = triangle(0, 0.5, 1) }\n"
            f"fact {f}\nblock {b} {{\n  rule 1 {r}: if {a} is {t} then y is M and {f}\n}}\n")


@settings(max_examples=examples(300))
@given(st.tuples(NAMES, NAMES, NAMES, NAMES, NAMES, NAMES))
def test_accepted_names_format_to_text_that_parses_back(names):
    text = template(*names)
    try:
        ruleset = parse(text)
    except DslError as err:
        d = err.first
        assert d.span.line >= 1 and d.span.col >= 1 and d.code, d.render()
        if d.code in ("compat-character", "invisible-character"):
            line = normalise(text).split("\n")[d.span.line - 1]
            ch = line[d.span.col - 1]
            assert is_compat(ch) or is_invisible(ch), (d.render(), ch)
        return
    canonical = format_ruleset(ruleset)
    assert parse(canonical) == ruleset
    assert format_ruleset(parse(canonical)) == canonical
    check(ruleset)  # reports, never raises
