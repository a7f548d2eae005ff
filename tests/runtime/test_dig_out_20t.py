"""S-c@20t at tuning seed 0, where the bucket's lip plate lands on the stone's top corner and
rests there: the teeth never go down the face (docs/runtime.md, "Dig out on hard stones", the
S-c@20t bullet). Strict xfail until that mode is fixed, so a fix shows up as XPASS here."""

from __future__ import annotations

import numpy as np
import pytest

from digfuzz.experiments.episode import run_one
from digfuzz.runtime.digging import DIGGING


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="open: the lip plate rests on the stone's top corner "
                   "and the back-off cannot take the teeth back (docs/runtime.md)")
def test_s_c_20t_seed_0_takes_the_teeth_under_the_stone_and_digs_it_out():
    run = run_one("S-c@20t", 0)
    a = run.episode.arrays()
    digging = (a["phase"][:, 0] == 0) & (a["dig_mode"][:, 0] == DIGGING)
    bottom = run.ctx.rock_box[2]
    lowest = float(np.min(a["tip_rz"][digging, 0, 1]))
    assert lowest < bottom, f"tip lowest {lowest:.3f} m, stone bottom {bottom:.3f} m"
    assert run.verdict.ok, run.verdict.line()
