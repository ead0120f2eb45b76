"""Start-up time of whole commands, as a ratio to a bare interpreter started the same way.

Each command runs as a fresh process (best and median of ``--repeat``); the baseline is
``python -c pass`` in the same session.  Goals (issue 11): ``runout params`` and ``runout
cases`` under 0.3 s, a cold ``runout run`` under 0.6 s.

    python bench/bench_startup.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass (baseline)": [sys.executable, "-c", "pass"],
    "import runout": [sys.executable, "-c", "import runout"],
    "runout params": [sys.executable, "-m", "runout.cli", "params"],
    "runout cases": [sys.executable, "-m", "runout.cli", "cases"],
    "runout run (three models)": [sys.executable, "-m", "runout.cli", "run"],
    "runout run --model coulomb": [sys.executable, "-m", "runout.cli", "run", "--model", "coulomb"],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    base = None
    print(f"{'command':32s}{'best [s]':>10s}{'median [s]':>12s}{'x baseline':>12s}")
    for name, cmd in COMMANDS.items():
        ts = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=True)
            ts.append(time.perf_counter() - t0)
        best = min(ts)
        base = base or best
        print(f"{name:32s}{best:10.3f}{statistics.median(ts):12.3f}{best / base:12.1f}")


if __name__ == "__main__":
    main()
