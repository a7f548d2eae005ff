"""`digfuzz run SCENARIO` (one closed-loop episode: trajectory files, plot, verdict); it
registers `digfuzz campaign` (cli/campaign_cmds.py) beside it.

Argument parsing, printing and exit codes only: the episode's wiring is
``digfuzz.experiments.episode``, the results table ``digfuzz.experiments.markdown``.
"""

from __future__ import annotations

import sys

from ..argtypes import seed
from ..experiments.episode import DEFAULT_RULESET, run_one, save
from ..sim.__main__ import import_pybullet_quietly, scenario_name
from . import campaign_cmds


def on_machine(names, machine: str | None) -> list[str]:
    """The scenario names on ``machine`` ("S-a" -> "S-a@20t"); as given without one. A name
    that names another machine is a usage error (exit 2)."""
    from ..sim.scenarios import on_machine as join

    try:
        return list(names) if machine is None else [join(name, machine) for name in names]
    except ValueError as err:
        print(f"digfuzz: error: --machine {machine}: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def cmd_run(args) -> int:
    from ..experiments.cache import enable_compile_cache

    enable_compile_cache()
    import_pybullet_quietly()
    (name,) = on_machine([args.scenario], args.machine)
    run = run_one(name, args.seed, args.ruleset, args.law, args.gui)
    paths = save(run, args.out, f"{name}_seed{args.seed}")
    print(run.verdict.line())
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0 if run.verdict.ok else 1


def machine_names() -> list[str]:
    from ..sim.config import MACHINES

    return sorted(MACHINES)


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one scenario in closed loop; write trajectory, plot, verdict")
    p.add_argument("scenario", type=scenario_name,
                   help="scenario name (digfuzz sim list): S-a ... T-5, or on a machine: S-a@20t")
    p.add_argument("--machine", choices=machine_names(),
                   help="run the scenario on this machine (its lengths scaled; docs/sim-api.md)")
    p.add_argument("--ruleset", help=f"rule file or shipped name (default {DEFAULT_RULESET})")
    p.add_argument("--seed", type=seed, default=0, help="jitter seed (default 0)")
    p.add_argument("--law", choices=("impedance", "apf"), default="impedance",
                   help="swing law: the paper's eq. 3 or the APF baseline")
    p.add_argument("--gui", action="store_true", help="open the pybullet GUI")
    p.add_argument("--out", default="out/run", help="output folder (default out/run)")
    p.set_defaults(func=cmd_run)

    campaign_cmds.register(subparsers, machine_names())
