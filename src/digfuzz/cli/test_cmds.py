"""`digfuzz test FILE...`: check a ruleset's properties (`expect` lines) two ways, a
hypothesis search and an exhaustive sweep of the compiled kernel (docs/testing.md)."""

from __future__ import annotations

import sys

from ..argtypes import positive_int, seed
from ..errors import DslError


def with_property_file(path: str) -> str:
    """A ruleset's sibling property file (`x.fz` -> `x.properties.fz`, which holds the
    ruleset and its own expect lines merged), if there is one; else the path itself."""
    from pathlib import Path

    from ..rulesets import EXTENSION, PROPERTIES

    p = Path(path)
    if p.name.endswith(PROPERTIES) or not p.name.endswith(EXTENSION):
        return path
    sibling = p.with_name(p.name[: -len(EXTENSION)] + PROPERTIES)
    return str(sibling) if sibling.is_file() else path


def run_test(args) -> int:
    from ..testing.report import print_report, to_json
    from ..testing.runner import run_file

    methods = tuple(m for m in ("search", "sweep") if m not in (args.skip or ()))
    paths = [with_property_file(path) for path in args.files]
    for given, used in zip(args.files, paths):
        if used != given:
            print(f"{given}: testing with its property file {used}", file=sys.stderr)
    results = []
    for path in paths:
        try:
            results.append(run_file(path, examples=args.examples, points=args.points,
                                    seed=args.seed, pattern=args.k, methods=methods,
                                    with_differential=args.differential))
        except DslError as err:
            if args.json:  # stdout stays JSON; the diagnostics go to stderr as well
                print(to_json(results, err.diagnostics))
            raise
    if args.json:
        print(to_json(results))
    else:
        print_report(results)
    empty = [r.path for r in results if not r.properties and r.differential is None]
    for path in empty:
        print(f"{path}: no properties" + (f" match -k {args.k!r}" if args.k else ""),
              file=sys.stderr)
    return 0 if all(r.passed for r in results) and not empty else 1


def register(sub) -> None:
    from ..testing.search import DEFAULT_EXAMPLES
    from ..testing.sweep import DEFAULT_POINTS

    p = sub.add_parser("test", help="check a ruleset's properties (expect lines): hypothesis "
                                    "search and exhaustive sweep")
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="a ruleset with expect lines (its sibling NAME.properties.fz, if there is "
                        "one, is used instead: it holds the ruleset's lines too), or a property "
                        "file (properties for ...)")
    p.add_argument("-k", metavar="NAME", help="only the properties whose name matches this "
                   "glob (an unnamed one by its line number)")
    p.add_argument("--examples", type=positive_int, default=DEFAULT_EXAMPLES,
                   help=f"hypothesis examples per property (default {DEFAULT_EXAMPLES})")
    p.add_argument("--points", type=positive_int, default=DEFAULT_POINTS,
                   help=f"grid points per property for the sweep (default {DEFAULT_POINTS:,})")
    p.add_argument("--seed", type=seed, default=0, help="seed of the search and the sweep's "
                   "sampled inputs (default 0)")
    p.add_argument("--skip", action="append", choices=("search", "sweep"),
                   help="leave one method out")
    p.add_argument("--differential", action="store_true",
                   help="also compare the kernel with the reference interpreter on this ruleset")
    p.add_argument("--json", action="store_true", help="the results as JSON on stdout")
    p.set_defaults(func=run_test)
