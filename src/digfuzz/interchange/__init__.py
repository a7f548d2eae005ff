"""Interchange with other fuzzy-logic tools: fuzzylite's FLL, MATLAB's .fis and IEC 61131-7
FCL (jFuzzyLogic's dialect), in and out (docs/interchange.md).

Importers read a file into a `dsl.ast.RuleSet` (a plain fuzzy system: no machine) whose
canonical `.fz` text `digfuzz check` accepts; exporters write a checked RuleSet. What one
side can say and the other cannot is an `InterchangeError` naming the construct, at its
position, never an approximation.

    from digfuzz.interchange import import_file, export_ruleset
    imported = import_file("tipper.fll")          # .ruleset, .text (commented .fz)
    fis_text = export_ruleset(digfuzz.load("r.fz"), "fis")
"""

from __future__ import annotations

from .api import FORMATS as FORMATS
from .api import ImportOptions as ImportOptions
from .api import Imported as Imported
from .api import export_ruleset as export_ruleset
from .api import import_file as import_file
from .api import import_text as import_text
from .common import InterchangeError as InterchangeError
