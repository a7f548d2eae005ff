"""`digfuzz explain FILE --stage tree|ast|ir|jaxpr|signature`: show one stage of the pipeline."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import DslError


def stage_tree(path: str) -> str:
    from ..dsl.inspect import tree_text
    from ..dsl.loader import read_text

    return tree_text(read_text(Path(path)), path)


def stage_ast(path: str) -> str:
    from ..dsl import load
    from ..dsl.inspect import ast_text

    return ast_text(load(path))


def compiler_stage(function: str):
    def run(path: str) -> str:
        from ..dsl import load

        ruleset = load(path)
        try:
            from ..compiler import inspect
            show = getattr(inspect, function)
        except (ImportError, AttributeError):
            raise StageMissing(f"stage not available yet: digfuzz.compiler.inspect.{function} "
                               "does not exist") from None
        return show(ruleset)

    return run


class StageMissing(Exception):
    pass


STAGES = {
    "tree": stage_tree,
    "ast": stage_ast,
    "ir": compiler_stage("ir_text"),
    "jaxpr": compiler_stage("jaxpr_text"),
    "signature": compiler_stage("signature_text"),
}


def run_explain(args) -> int:
    try:
        text = STAGES[args.stage](args.file)
    except StageMissing as err:
        print(f"digfuzz: {err}", file=sys.stderr)
        return 1
    except DslError:
        raise
    sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("explain", help="show a stage of the pipeline for a rule file")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--stage", choices=sorted(STAGES), default="ast")
    p.set_defaults(func=run_explain)
