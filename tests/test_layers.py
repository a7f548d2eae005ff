"""Data and imports flow one way: dsl -> compiler -> runtime <- sim; the contract package
(units, machine profiles, the kernel Signature) is a leaf every layer may use."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "digfuzz"

# package -> packages of ours (and third-party modules) it must never import
FORBIDDEN = {
    "dsl": {"digfuzz.compiler", "digfuzz.runtime", "digfuzz.sim", "jax", "pybullet"},
    "compiler": {"digfuzz.runtime", "digfuzz.sim", "pybullet"},
    "runtime": {"digfuzz.dsl", "digfuzz.compiler", "lark", "digfuzz.sim.env"},
    "sim": {"digfuzz.dsl", "digfuzz.compiler", "digfuzz.runtime", "lark", "jax"},
    "contract": {"digfuzz.dsl", "digfuzz.compiler", "digfuzz.runtime", "digfuzz.sim",
                 "digfuzz.experiments", "digfuzz.cli", "lark", "jax", "numpy", "pybullet"},
}


def imported_modules(path: Path, package: str) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the file's package
                parts = path.relative_to(SRC.parent).with_suffix("").parts[:-node.level]
                base = ".".join(parts)
                found.add(f"{base}.{node.module}" if node.module else base)
            else:
                found.add(node.module or "")
    return found


def violations(package: str) -> list[str]:
    bad = []
    for path in sorted((SRC / package).rglob("*.py")):
        for mod in imported_modules(path, package):
            for banned in FORBIDDEN[package]:
                if mod == banned or mod.startswith(banned + "."):
                    bad.append(f"{path.relative_to(SRC)} imports {mod}")
    return bad


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_respects_layers(package):
    assert violations(package) == []


def test_runtime_import_does_not_load_lark():
    code = (
        "import sys, importlib, pkgutil, digfuzz.runtime as r\n"
        "for m in pkgutil.walk_packages(r.__path__, 'digfuzz.runtime.'):\n"
        "    importlib.import_module(m.name)\n"
        "assert 'lark' not in sys.modules, 'runtime pulled in lark'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_layer_check_sees_a_violation(tmp_path, monkeypatch):
    """The checker itself must be able to fail."""
    fake = tmp_path / "digfuzz" / "sim"
    fake.mkdir(parents=True)
    (fake / "bad.py").write_text("from ..compiler import kernel\n")
    monkeypatch.setattr(sys.modules[__name__], "SRC", tmp_path / "digfuzz")
    assert violations("sim") == ["sim/bad.py imports digfuzz.compiler"]
