"""Arbitrary text, bytes and token soup never raise anything but DslError."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from digfuzz.dsl import check, parse
from digfuzz.dsl.format import KEYWORDS
from digfuzz.errors import DslError
from tests.profile import examples

PUNCT = ["{", "}", "(", ")", "[", "]", ",", "=", ":", ">=", "<", "==", '"s"', "1", "-2.5e3", "1e400",
         "x", "Δp3", "L", "triangle", "#c\n", "\n"]
SOUP = st.lists(st.sampled_from(sorted(KEYWORDS) + PUNCT), max_size=40).map(" ".join)


def parse_and_check(text: str) -> None:
    try:
        check(parse(text))
    except DslError:
        pass


@settings(max_examples=examples(500))
@given(st.text(max_size=300))
def test_arbitrary_text_gives_only_dsl_errors(text):
    parse_and_check(text)


@settings(max_examples=examples(500))
@given(st.binary(max_size=300))
def test_arbitrary_bytes_gives_only_dsl_errors(data):
    parse_and_check(data.decode("utf-8", "replace"))


@settings(max_examples=examples(500))
@given(SOUP)
def test_token_soup_gives_only_dsl_errors(text):
    parse_and_check("ruleset r " + text)
    parse_and_check(text)
