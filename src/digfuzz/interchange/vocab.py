"""The names each format gives digfuzz's operators, defuzzifiers, shapes and hedges.

A term shape maps with a parameter permutation: `order[i]` is the index, in the foreign
parameter list, of digfuzz's i-th parameter (None: variadic, `linear` handled apart since
digfuzz puts the constant first and fuzzylite and MATLAB put it last)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ShapeMap:
    digfuzz: str
    order: tuple[int, ...] | None  # digfuzz param i = foreign param order[i]

    def from_foreign(self, values) -> tuple[float, ...]:
        """The foreign parameter list in digfuzz's order."""
        return tuple(values[i] for i in self.order)

    def to_foreign(self, params) -> list[float]:
        """digfuzz's parameters in the foreign order."""
        values = [0.0] * len(self.order)
        for i, j in enumerate(self.order):
            values[j] = params[i]
        return values


def invert(table: dict) -> dict:
    return {v: k for k, v in table.items()}


# --- fuzzylite (FLL) ----------------------------------------------------------------------
FLL_TNORMS = {"Minimum": "min", "AlgebraicProduct": "product",
              "BoundedDifference": "bounded_difference", "DrasticProduct": "drastic",
              "EinsteinProduct": "einstein", "HamacherProduct": "hamacher",
              "NilpotentMinimum": "nilpotent_min"}
FLL_SNORMS = {"Maximum": "max", "AlgebraicSum": "probabilistic_sum", "BoundedSum": "bounded_sum",
              "DrasticSum": "drastic", "EinsteinSum": "einstein_sum", "HamacherSum": "hamacher_sum",
              "NilpotentMaximum": "nilpotent_max", "NormalizedSum": "normalized_sum",
              "UnboundedSum": "unbounded_sum"}
FLL_IMPLICATIONS = FLL_TNORMS  # any t-norm implies
FLL_INTEGRAL = {"Centroid": "centroid", "Bisector": "bisector",
                "MeanOfMaximum": "mean_of_maximum", "SmallestOfMaximum": "smallest_of_maximum",
                "LargestOfMaximum": "largest_of_maximum"}
FLL_WEIGHTED = {"WeightedAverage": "weighted_average", "WeightedSum": "weighted_sum"}
FLL_SHAPES = {
    "Triangle": ShapeMap("triangle", (0, 1, 2)),
    "Trapezoid": ShapeMap("trapezoid", (0, 1, 2, 3)),
    "Gaussian": ShapeMap("gaussian", (0, 1)),  # mean, standard deviation
    "Bell": ShapeMap("bell", (1, 2, 0)),  # fuzzylite: center, width, slope
    "Sigmoid": ShapeMap("sigmoid", (1, 0)),  # fuzzylite: inflection, slope
    "SShape": ShapeMap("s_shape", (0, 1)),
    "ZShape": ShapeMap("z_shape", (0, 1)),
    "PiShape": ShapeMap("pi_shape", (0, 1, 2, 3)),
    "Constant": ShapeMap("constant", (0,)),
    "Discrete": ShapeMap("points", None),
    "Ramp": ShapeMap("ramp", (0, 1)),
    "Rectangle": ShapeMap("rectangle", (0, 1)),
    "Binary": ShapeMap("binary", (0, 1)),  # fuzzylite's direction +-inf: digfuzz's 1 / -1
    "Cosine": ShapeMap("cosine", (0, 1)),
    "Concave": ShapeMap("concave", (0, 1)),
    "Spike": ShapeMap("spike", (0, 1)),
    "SemiEllipse": ShapeMap("semi_ellipse", (0, 1)),
    "Arc": ShapeMap("arc", (0, 1)),
    "GaussianProduct": ShapeMap("gaussian_product", (0, 1, 2, 3)),
    "SigmoidDifference": ShapeMap("sigmoid_difference", (0, 1, 2, 3)),
    "SigmoidProduct": ShapeMap("sigmoid_product", (0, 1, 2, 3)),
}
# Shapes fuzzylite has and digfuzz does not (yet): an import names them and stops.
FLL_UNSUPPORTED_SHAPES: tuple[str, ...] = ()
FLL_HEDGES = {"not": "not", "very": "very", "somewhat": "somewhat", "extremely": "extremely",
              "seldom": "seldom", "any": "any"}

# --- MATLAB Fuzzy Logic Toolbox (.fis) --------------------------------------------------------
FIS_AND = {"min": "min", "prod": "product"}
FIS_OR = {"max": "max", "probor": "probabilistic_sum"}
FIS_IMP = {"min": "min", "prod": "product"}
FIS_AGG = {"max": "max", "sum": "unbounded_sum", "probor": "probabilistic_sum"}
FIS_DEFUZZ = {"centroid": "centroid", "bisector": "bisector", "mom": "mean_of_maximum",
              "som": "smallest_of_maximum", "lom": "largest_of_maximum",
              "wtaver": "weighted_average"}  # wtsum: MATLAB does not clamp it, digfuzz does
FIS_SHAPES = {
    "trimf": ShapeMap("triangle", (0, 1, 2)),
    "trapmf": ShapeMap("trapezoid", (0, 1, 2, 3)),
    "gaussmf": ShapeMap("gaussian", (1, 0)),  # MATLAB: [sigma c]
    "gbellmf": ShapeMap("bell", (0, 1, 2)),  # MATLAB: [a b c] = width, slope, center
    "sigmf": ShapeMap("sigmoid", (0, 1)),  # MATLAB: [a c] = slope, center
    "smf": ShapeMap("s_shape", (0, 1)),
    "zmf": ShapeMap("z_shape", (0, 1)),
    "pimf": ShapeMap("pi_shape", (0, 1, 2, 3)),
    "constant": ShapeMap("constant", (0,)),
    "gauss2mf": ShapeMap("gaussian_product", (1, 0, 3, 2)),  # MATLAB: [sig1 c1 sig2 c2]
    "psigmf": ShapeMap("sigmoid_product", (1, 0, 2, 3)),  # MATLAB: [a1 c1 a2 c2]
    "linsmf": ShapeMap("ramp", (0, 1)),  # MATLAB: [a b], rising from a to b
    "linzmf": ShapeMap("ramp", (1, 0)),  # MATLAB: [a b], falling from a to b
}
# dsigmf is f1 - f2, negative where f1 < f2; digfuzz's sigmoid_difference is |f1 - f2|.
FIS_UNSUPPORTED_SHAPES = ("dsigmf",)

# --- IEC 61131-7 FCL, jFuzzyLogic's dialect ---------------------------------------------------
FCL_AND = {"min": "min", "prod": "product", "bdif": "bounded_difference"}
FCL_OR = {"max": "max", "asum": "probabilistic_sum", "bsum": "bounded_sum"}
FCL_ACT = {"min": "min", "prod": "product"}
FCL_ACCU = {"max": "max", "bsum": "bounded_sum", "nsum": "normalized_sum",
            "sum": "unbounded_sum", "asum": "probabilistic_sum"}
FCL_METHODS = {"cog": "centroid", "coa": "bisector", "lm": "smallest_of_maximum",
               "rm": "largest_of_maximum", "mm": "mean_of_maximum", "cogs": "weighted_average"}
FCL_SHAPES = {
    "trian": ShapeMap("triangle", (0, 1, 2)),
    "trape": ShapeMap("trapezoid", (0, 1, 2, 3)),
    "gauss": ShapeMap("gaussian", (0, 1)),  # jFuzzyLogic: mean, stdev
    "gbell": ShapeMap("bell", (0, 1, 2)),  # jFuzzyLogic: a, b, mean
    "sigm": ShapeMap("sigmoid", (0, 1)),  # jFuzzyLogic: gain, center
}
FCL_UNSUPPORTED_SHAPES = ("cosine", "dsigm", "function")
