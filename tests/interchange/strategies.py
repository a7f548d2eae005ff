"""Rulesets each interchange format can hold, built from the shared term strategies."""

from __future__ import annotations

from hypothesis import strategies as st

from digfuzz.dsl import ast
from tests.strategies import EXTENDED_SHAPES, membership_terms, sugeno_terms

MAMDANI_SHAPES = {
    "fll": ("triangle", "trapezoid", "gaussian", "bell", "sigmoid", "s_shape", "z_shape",
            "pi_shape", "points") + EXTENDED_SHAPES,
    "fis": ("triangle", "trapezoid", "gaussian", "bell", "sigmoid", "s_shape", "z_shape",
            "pi_shape", "ramp", "gaussian_product", "sigmoid_product"),
    "fcl": ("triangle", "trapezoid", "gaussian", "bell", "sigmoid", "points"),
}
IMPLICATIONS = {"fll": ("min", "product", "einstein", "hamacher", "bounded_difference"),
                "fis": ("min", "product"), "fcl": ("min", "product")}
T_NORMS = {"fll": ("min", "product", "bounded_difference", "drastic", "einstein", "hamacher",
                   "nilpotent_min"),
           "fis": ("min", "product"), "fcl": ("min", "product", "bounded_difference")}
S_NORMS = {"fll": ("max", "probabilistic_sum", "bounded_sum", "drastic", "einstein_sum",
                   "hamacher_sum", "nilpotent_max", "normalized_sum", "unbounded_sum"),
           "fis": ("max", "probabilistic_sum"), "fcl": ("max", "probabilistic_sum", "bounded_sum")}
AGGREGATIONS = {"fll": ("max", "probabilistic_sum", "bounded_sum", "einstein_sum",
                        "unbounded_sum"),
                "fis": ("max", "unbounded_sum", "probabilistic_sum"),
                "fcl": ("max", "bounded_sum", "normalized_sum", "unbounded_sum",
                        "probabilistic_sum")}
MAMDANI_DEFUZZ = ("centroid", "bisector", "mean_of_maximum", "smallest_of_maximum",
                  "largest_of_maximum")
SUGENO_DEFUZZ = {"fll": ("weighted_average", "weighted_sum"),
                 "fis": ("weighted_average",), "fcl": ("weighted_average",)}
HEDGES = {"fll": ((), ("not",), ("very",), ("somewhat",), ("extremely",), ("seldom",),
                  ("not", "very")),
          "fis": ((), ("not",)), "fcl": ((), ("not",))}
# FLL's activation methods (None: general, as the other formats)
ACTIVATIONS = (None, None, ast.Activation("first", count=2, above=0.25), ast.Activation("last"),
               ast.Activation("highest", count=2), ast.Activation("lowest"),
               ast.Activation("proportional"), ast.Activation("threshold", comparison="<=",
                                                             value=0.5))
UNIVERSES = (ast.Range(0.0, 1.0), ast.Range(-1.0, 1.0), ast.Range(-2.5, 7.5))


@st.composite
def premises(draw, fmt: str, inputs: list[ast.InputVar], depth: int = 0) -> ast.Expr:
    """FIS: one `and` or one `or` of terms of distinct inputs, in input order; FLL and FCL:
    nested."""
    def atom(var: ast.InputVar) -> ast.Is:
        hedges = draw(st.sampled_from(HEDGES[fmt]))
        if fmt == "fll" and draw(st.integers(0, 9)) == 0:
            return ast.Is(var.name, None, hedges)
        return ast.Is(var.name, draw(st.sampled_from([t.name for t in var.terms])), hedges)

    if fmt == "fis":
        chosen = draw(st.lists(st.sampled_from(inputs), min_size=1, max_size=len(inputs),
                               unique_by=lambda v: v.name))
        chosen.sort(key=inputs.index)  # a FIS rule lists its terms in input order
        atoms = tuple(atom(v) for v in chosen)
        if len(atoms) == 1:
            return atoms[0]
        return draw(st.sampled_from((ast.And, ast.Or)))(atoms)
    if depth >= 2 or draw(st.booleans()):
        return atom(draw(st.sampled_from(inputs)))
    parts = tuple(draw(st.lists(premises(fmt, inputs, depth + 1), min_size=2, max_size=3)))
    return draw(st.sampled_from((ast.And, ast.Or)))(parts)


@st.composite
def portable_rulesets(draw, fmt: str) -> ast.RuleSet:
    n_in = draw(st.integers(1, 3))
    inputs = []
    for i in range(n_in):
        u = draw(st.sampled_from(UNIVERSES))
        shapes = st.sampled_from(MAMDANI_SHAPES[fmt])
        terms = tuple(draw(membership_terms(f"t{k}", u, draw(shapes)))
                      for k in range(draw(st.integers(1, 3))))
        inputs.append(ast.InputVar(f"x{i}", u, terms=terms))
    universes = [v.universe for v in inputs]
    kinds = draw(st.sampled_from((("mamdani",), ("sugeno",), ("mamdani", "sugeno"))
                                 if fmt != "fis" else (("mamdani",), ("sugeno",))))
    outputs, defuzz = [], draw(st.sampled_from(MAMDANI_DEFUZZ))
    sugeno_defuzz = draw(st.sampled_from(SUGENO_DEFUZZ[fmt]))
    for o in range(draw(st.integers(1, 2))):
        kind = draw(st.sampled_from(kinds))
        u = draw(st.sampled_from(UNIVERSES))
        if kind == "sugeno":
            terms = []
            for k in range(draw(st.integers(1, 3))):
                t = draw(sugeno_terms(f"s{k}", u, universes))
                if fmt == "fcl" and t.shape == "linear":
                    t = ast.Term(t.name, "constant", (u.lo,))
                terms.append(t)
            method = sugeno_defuzz if fmt == "fis" else draw(st.sampled_from(SUGENO_DEFUZZ[fmt]))
        else:
            shapes = st.sampled_from(MAMDANI_SHAPES[fmt])
            terms = [draw(membership_terms(f"m{k}", u, draw(shapes)))
                     for k in range(draw(st.integers(1, 3)))]
            method = defuzz if fmt == "fis" else draw(st.sampled_from(MAMDANI_DEFUZZ))
        mid = (u.lo + u.hi) / 2
        default = mid if fmt == "fis" else draw(st.sampled_from((mid, u.lo, ast.HOLD)))
        outputs.append(ast.OutputVar(f"y{o}", u, default=default, defuzzifier=method,
                                     terms=tuple(terms)))
    rules = []
    for _ in range(draw(st.integers(1, 5))):
        targets = draw(st.lists(st.sampled_from(outputs), min_size=1, max_size=len(outputs),
                                unique_by=lambda v: v.name))
        conclusions, carried = [], ()
        for v in targets:
            if fmt == "fll":  # FLL carries each conclusion's hedges on to the ones after it
                carried = draw(st.sampled_from(HEDGES["fll"])) + carried
            conclusions.append(ast.Conclusion(
                v.name, draw(st.sampled_from([t.name for t in v.terms])), hedges=carried))
        conclusions = tuple(conclusions)
        weight = draw(st.sampled_from((None, None, 0.5, 0.25, 1.0)))
        rules.append(ast.Rule(draw(premises(fmt, inputs)), conclusions, weight=weight))
    sugeno_only = all(v.terms[0].shape in ("constant", "linear", "singleton") for v in outputs)
    ops = [ast.OperatorSetting("and", draw(st.sampled_from(T_NORMS[fmt]))),
           ast.OperatorSetting("or", draw(st.sampled_from(S_NORMS[fmt]))),
           ast.OperatorSetting("implication", draw(st.sampled_from(IMPLICATIONS[fmt])))]
    if not (fmt == "fis" and sugeno_only):  # MATLAB's Sugeno systems always add
        agg = draw(st.sampled_from((None,) + AGGREGATIONS[fmt]))
        if agg is not None:
            ops.append(ast.OperatorSetting("aggregation", agg))
    activation = draw(st.sampled_from(ACTIVATIONS)) if fmt == "fll" else None
    return ast.RuleSet("r", operators=tuple(ops), inputs=tuple(inputs), outputs=tuple(outputs),
                       blocks=(ast.Block("main", tuple(rules), activation=activation),))
