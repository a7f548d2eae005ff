"""The static structure as frozen nodes: the walks over premises, the JSON the standalone
module embeds, and the core files it concatenates."""

from __future__ import annotations

import ast
import importlib.util

import numpy as np

from digfuzz.compiler import compile_ruleset, lower, module
from digfuzz.compiler.lower import COMBINE
from digfuzz.compiler.static import (COMBINES, SUGENO, And, CounterCmp, FactIs, Is, IsAny, Not,
                                     Or, facts_read, from_json, to_json, transform, walk)
from digfuzz.dsl import parse_checked, vocabulary

DEEP = 5000  # far beyond Python's recursion limit


def deep_premise(depth=DEEP):
    node = FactIs(0)
    for k in range(depth):
        node = Not(node) if k % 2 else And((Is(k), node))
    return node


def test_walk_and_transform_need_no_recursion():
    node = deep_premise()
    assert sum(1 for _ in walk(node)) == DEEP + DEEP // 2 + 1
    assert facts_read(node) == {0}
    depth = transform(node, lambda n, parts: 1 + max(parts, default=0))
    assert depth == DEEP + 1


def test_walk_is_in_order_and_transform_sees_children_first():
    node = Or((And((Is(1, ("very",)), IsAny())), Not(CounterCmp(0, ">=", 2)), FactIs(3)))
    order = [type(n).__name__ for n in walk(node)]
    assert order == ["Or", "And", "Is", "IsAny", "Not", "CounterCmp", "FactIs"]
    text = transform(node, lambda n, parts: f"{type(n).__name__}({','.join(parts)})")
    assert text == "Or(And(Is(),IsAny()),Not(CounterCmp()),FactIs())"


def test_json_round_trip_keeps_tuples_and_nodes():
    node = deep_premise(50)
    back = from_json(to_json(node))
    assert back == node and hash(back) == hash(node)
    assert to_json(Is(2, ("very",))) == {"node": "Is", "term": 2, "hedges": ["very"]}


EXTREMES = """ruleset extremes
input x in [0, 1] { L = triangle(0, 0, 1)  H = triangle(0, 1, 1) }
output b in [0, 1] default 0 defuzzifier bisector { L = triangle(0, 0, 1)  H = triangle(0, 1, 1) }
output m in [0, 1] default 0 defuzzifier mean_of_maximum {
  L = triangle(0, 0, 1)  H = triangle(0, 1, 1) }
block r {
  rule: if x is L then b is L and m is L
  rule: if x is H then b is H and m is H
}
"""


def load_unregistered(path):
    """A module run from its file the way importlib's recipe does, without sys.modules."""
    spec = importlib.util.spec_from_file_location("standalone_extremes", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_module_embeds_the_static_and_defuzzifies_like_the_kernel(tmp_path):
    rs = parse_checked(EXTREMES, "extremes.fz")
    ir = lower(rs)
    mod = load_unregistered(module.write_module(ir, tmp_path / "extremes.py"))
    assert to_json(mod._STATIC) == to_json(ir.static)
    assert type(mod._STATIC).__name__ == "Static" and hash(mod._STATIC) is not None
    x = np.asarray([[0.0], [0.3], [0.55], [1.0]], dtype=np.float32)
    got, want = mod.evaluate(x), compile_ruleset(rs)(x)
    for name in ("b", "m"):
        np.testing.assert_array_equal(np.asarray(got[name]), np.asarray(want[name]))


def _top_level_names(text):
    for node in ast.parse(text).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            yield node.name
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                for t in (target.elts if isinstance(target, ast.Tuple) else [target]):
                    if isinstance(t, ast.Name):
                        yield t.id


def test_the_output_kinds_are_the_languages_where_it_names_them():
    assert vocabulary.output_kind(["constant", "linear"]) == SUGENO
    assert set(COMBINE.values()) | {"sum"} == set(COMBINES)


def test_the_core_files_define_each_name_once():
    """The module concatenates them: a second definition would replace the first."""
    seen: dict[str, str] = {}
    for name in module.CORE_FILES:
        text = (module._HERE / name).read_text(encoding="utf-8")
        for top in _top_level_names(text):
            assert top not in seen, f"{top} is defined in {seen.get(top)} and {name}"
            seen[top] = name
    assert module.CORE_FILES.index("static.py") < module.CORE_FILES.index("exact.py")
