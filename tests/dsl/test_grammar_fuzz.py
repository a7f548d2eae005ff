"""Text drawn from the grammar itself (hypothesis.extra.lark): it parses, formats back to
the same AST, and checking it raises nothing but diagnostics."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark

from digfuzz.dsl import check, format_ruleset, parse
from digfuzz.dsl.format import KEYWORDS
from digfuzz.dsl.parser import lark_parser
from digfuzz.dsl.syntax_errors import terminal_texts
from digfuzz.errors import DslSyntaxError
from tests.profile import examples


def padded(strategy):
    return strategy.map(lambda s: f" {s} ")


def grammar_texts():
    parser = lark_parser()
    keywords = {name: padded(st.just(text)) for name, text in terminal_texts().items()
                if text.isalpha()}
    names = st.from_regex(r"[a-zA-Zαθ_][a-zA-Z0-9_Δ]{0,4}", fullmatch=True).filter(
        lambda s: s not in KEYWORDS)
    numbers = st.one_of(st.integers(-50, 50).map(str),
                        st.floats(-1e6, 1e6, allow_nan=False).map(repr))
    strings = st.text(alphabet='abc "\\é\n', max_size=8).map(
        lambda s: '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"')
    machines = st.sampled_from(["lab", "20t", "lab2", "x"])  # known, a digit first, unknown
    explicit = {**keywords, "NAME": padded(names), "NUMBER": padded(numbers),
                "MACHINE_NAME": padded(machines),
                "COMMENT": st.just(" # c\n"), "STRING": padded(strings), "CMP": padded(st.sampled_from([">=", ">", "<=", "<", "=="]))}
    return from_lark(parser, start="start", explicit=explicit)


@settings(max_examples=examples(200), suppress_health_check=list(HealthCheck))
@given(grammar_texts())
def test_grammar_text_parses_and_round_trips(text):
    try:
        ruleset = parse(text)
    except DslSyntaxError as err:
        # Grammatical text may still hold a literal the grammar cannot pin down (a rule
        # number 1.5, a number that underflows to a subnormal: 2.2e-309), break a limit or
        # name a second machine (the AST holds one), or write a slope's names without
        # their d (|A/dB|: the grammar takes any NAME there); anything else means grammar
        # and parser disagree.
        assert err.first.code in ("not-an-integer", "number-underflow", "limit-depth",
                                  "limit-name", "duplicate-machine", "bad-derivative"), \
            err.render()
        return
    assert parse(format_ruleset(ruleset)) == ruleset
    try:
        check(ruleset)
    except Exception as exc:  # the checker reports; it never crashes on odd but parsed input
        raise AssertionError(f"check raised {exc!r}") from exc
