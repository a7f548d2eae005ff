"""`python -m digfuzz.contract`: the machine profiles as the Markdown table of docs/runtime.md;
`python -m digfuzz.contract units`: the unit vocabulary as the table of docs/language.md."""

import sys

from . import load_profile, profile_names, units
from .profile import markdown_table

if sys.argv[1:] == ["units"]:
    print(units.markdown_table())
else:
    print(markdown_table(tuple(load_profile(n) for n in sorted(profile_names(), key=lambda n: n != "lab"))))
