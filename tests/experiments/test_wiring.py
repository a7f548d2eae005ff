"""digfuzz.experiments is a wiring layer under the CLI: none of its modules imports
digfuzz.cli (the CLI parses, prints and exits; the episode wiring lives in
experiments.episode)."""

from __future__ import annotations

import ast
from pathlib import Path

import digfuzz.experiments

PACKAGE = Path(digfuzz.experiments.__file__).parent


def imported_modules(path: Path, source: str | None = None) -> set[str]:
    """Absolute names of every module ``path`` (in the package) imports, relative imports
    resolved; ``source``: its text (default: read from ``path``)."""
    parts = ["digfuzz", *path.relative_to(PACKAGE.parent).with_suffix("").parts]
    out = set()
    text = path.read_text(encoding="utf-8") if source is None else source
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = parts[:len(parts) - node.level] if node.level else []
            module = ".".join([*base, *(node.module.split(".") if node.module else [])])
            out.add(module)
            out.update(f"{module}.{a.name}" for a in node.names)
    return out


def test_experiments_never_imports_the_cli():
    offenders = {str(p.relative_to(PACKAGE)): sorted(m for m in imported_modules(p) if m.startswith("digfuzz.cli"))
                 for p in PACKAGE.rglob("*.py")}
    assert not {k: v for k, v in offenders.items() if v}


def test_the_check_sees_a_cli_import():
    probe = PACKAGE / "report" / "probe.py"
    assert "digfuzz.cli.run_cmds" in imported_modules(probe, "from ...cli.run_cmds import on_machine\n")
    assert "digfuzz.cli" in imported_modules(probe, "import digfuzz.cli\n")
    assert "digfuzz.experiments.episode" in imported_modules(probe, "from ..episode import run_one\n")
