"""Run every benchmark: the kernel (with peers) and, when present, the simulator.

    python benchmarks/run_all.py [--quick]
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    runs = [[sys.executable, str(HERE / "bench_kernel.py")] + (["--quick"] if quick else [])]
    if (HERE / "bench_sim.py").exists():
        runs.append([sys.executable, str(HERE / "bench_sim.py")] + (["--seconds", "5"] if quick else []))
    status = 0
    for cmd in runs:
        print("$", " ".join(Path(c).name if c.endswith(".py") else c for c in cmd), flush=True)
        status |= subprocess.run(cmd, cwd=HERE).returncode
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
