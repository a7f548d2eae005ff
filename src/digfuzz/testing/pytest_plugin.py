"""pytest plugin (entry point `pytest11: digfuzz`): `.fz` properties as test items.

A `.fz` file holding `expect` lines (a ruleset with properties, or a property file) becomes
one item per property, run by both methods (search and sweep) as `digfuzz test` runs it.
Files are collected only where asked for, so an ordinary `pytest` run (testpaths) never
loads a ruleset: when the file, or a folder above it, is named on the command line
(`pytest src/digfuzz/rulesets/`), or everywhere with `--digfuzz` or the ini option
`digfuzz_properties = true`. Importing the plugin imports nothing of digfuzz.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

_EXPECT = re.compile(rb"^[ \t]*(expect|properties)\b", re.M)


def pytest_addoption(parser):
    group = parser.getgroup("digfuzz", "digfuzz rule properties")
    group.addoption("--digfuzz", action="store_true",
                    help="collect the properties of every .fz file found (not only below the "
                         "paths named)")
    group.addoption("--digfuzz-examples", type=int, default=None,
                    help="hypothesis examples per property (default: digfuzz test's)")
    group.addoption("--digfuzz-points", type=int, default=None,
                    help="sweep grid points per property (default: digfuzz test's)")
    parser.addini("digfuzz_properties", type="bool", default=False,
                  help="collect the properties of every .fz file found")


def _named(config, path: Path) -> bool:
    """Whether `path` is, or lies below, a path named on the command line."""
    for arg in config.invocation_params.args:
        arg = str(arg).split("::")[0]
        if arg.startswith("-"):
            continue
        named = (Path(config.invocation_params.dir) / arg).resolve()
        if path == named or named in path.parents:
            return True
    return False


def pytest_collect_file(file_path: Path, parent):
    if file_path.suffix != ".fz":
        return None
    config = parent.config
    wanted = config.getoption("digfuzz") or config.getini("digfuzz_properties") or \
        _named(config, file_path.resolve())
    if not wanted:
        return None
    try:
        if not _EXPECT.search(file_path.read_bytes()):
            return None
    except OSError:
        return None
    return PropertyFile.from_parent(parent, path=file_path)


class PropertyFile(pytest.File):
    def collect(self):
        from ..dsl import load

        self.ruleset = load(self.path)
        self._probe = None
        for e in self.ruleset.expects:
            yield PropertyItem.from_parent(self, name=e.label, expect=e)

    def probe(self):
        if self._probe is None:
            from .probe import Probe

            self._probe = Probe(self.ruleset)
        return self._probe


class PropertyFailed(Exception):
    pass


class PropertyItem(pytest.Item):
    def __init__(self, *, expect, **kwargs):
        super().__init__(**kwargs)
        self.expect = expect

    def runtest(self):
        from .report import counterexample_lines
        from .runner import run_ruleset

        options = {}
        for key in ("examples", "points"):
            value = self.config.getoption(f"digfuzz_{key}")
            if value is not None:
                options[key] = value
        parent = self.parent
        index = parent.ruleset.expects.index(self.expect)
        result = run_ruleset(parent.ruleset, str(self.path), probe=parent.probe(),
                             indices=[index], **options)
        (prop,) = result.properties
        if not prop.passed:
            raise PropertyFailed("\n".join(counterexample_lines(str(self.path), prop)))

    def repr_failure(self, excinfo):
        if isinstance(excinfo.value, PropertyFailed):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, self.expect.span.line - 1, f"property {self.name}"
