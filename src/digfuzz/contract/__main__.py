"""`python -m digfuzz.contract`: the machine profiles as the Markdown table of docs/runtime.md."""

from . import load_profile, profile_names
from .profile import markdown_table

print(markdown_table(tuple(load_profile(n) for n in sorted(profile_names(), key=lambda n: n != "lab"))))
