"""``digfuzz report``: one self-contained HTML page from a results file (Parquet, one row
per run): success rates with Wilson intervals, sensitivity across variations, one
representative closed-loop episode per scenario (path, pressures and Δp, rule timeline,
transport), the ruleset's text linked to each rule's firing statistics, membership
functions and control surfaces.

Modules: ``data`` reads the file, ``episodes`` re-runs and measures the representative
episodes, ``figures`` and ``ruleset_figures`` draw, ``page`` writes the HTML; ``build``
puts them together.
"""

from __future__ import annotations

from .build import REPORT_FILE as REPORT_FILE
from .build import build_report as build_report
from .data import ReportError as ReportError
from .data import read_results as read_results
