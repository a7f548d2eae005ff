"""`digfuzz compile FILE -o OUT [--format module|export] [--dtype float32|float64]`."""

from __future__ import annotations

import os
from pathlib import Path


def run_compile(args) -> int:
    if args.dtype == "float64":
        # This process owns jax's configuration: turn x64 on before jax is first used.
        os.environ["JAX_ENABLE_X64"] = "1"
        import jax

        jax.config.update("jax_enable_x64", True)
    from .. import load
    from ..compiler import compile_ruleset, lower
    from ..compiler.export import sha256_text, write_export
    from ..compiler.module import write_module

    source = Path(args.file).read_text(encoding="utf-8")
    ruleset = load(args.file)  # DslError -> diagnostics, exit 1 (cli.main)
    out = Path(args.output)
    if args.format == "module":
        write_module(lower(ruleset), out, args.dtype, sha256_text(source))
    else:
        write_export(compile_ruleset(ruleset, dtype=args.dtype), out, source)
    print(f"wrote {out} ({args.format}, {args.dtype})")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("compile", help="compile a ruleset to a standalone module or a "
                                              "jax.export artifact")
    p.add_argument("file", help="the .fz ruleset")
    p.add_argument("-o", "--output", required=True, help="where to write the result")
    p.add_argument("--format", choices=("module", "export"), default="module",
                   help="module: a .py needing only numpy and jax (default); "
                        "export: a serialized jax.export artifact with a JSON header")
    p.add_argument("--dtype", choices=("float32", "float64"), default="float32")
    p.set_defaults(func=run_compile)
