"""The flow solver on the Frank DEM: wall time and memory of 100 s simulated, C-M.

    python bench/bench_flow.py [--t-end S] [--threads N] [--model M] [--cold-start]

The built-in case frank-1903-dem (201 x 201 cells of 20 m, its release raster, 36e6 m3), the
C-M of the case (phi_b 18 deg, saturated), 100 s simulated by default.  Compilation is done
first, on a 2 s run, and not timed.  Reported: the wall and CPU seconds of the timed run, the
process's peak resident memory, the steps, and the summary (centre of mass travel and
direction, farthest cell reached, stopped, residuals).  Goal of issue 28: <= 10 s and <= 2 GB
on the 2-core machine.  The load of the machine is printed beside the figures: on a shared
machine the wall time is the CPU time divided by the share the process gets.  ``--cold-start``
also times a 2 s flow in a fresh process (imports, loading the cached kernels, the run).

The figures of earlier versions (one thread, 100 s, C-M) are printed beside this run's
(``RECORDED``), with their machine load: the CPU time is the fairer comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import subprocess
import sys

from runout.flow import case

#: earlier measurements of this benchmark (one thread, 100 s, C-M): the version, steps, CPU and
#: wall seconds, the 1-minute load average, and the cold start of a 2 s flow in a second process [s]
RECORDED = [
    {"version": "2026-12-20 before (690a0aa)", "steps": 1211, "cpu_s": 13.36, "wall_s": 19.91, "load": 1.7, "cold_start_s": 13.7},
    {"version": "2026-12-20 after (kernels cached, faces once a cell, no pow of 0)", "steps": 1211, "cpu_s": 7.57, "wall_s": 20.6,
     "load": 8.9, "cold_start_s": 5.5},
]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=100.0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--model", default="coulomb")
    ap.add_argument("--cold-start", action="store_true", help="also time a 2 s flow in a fresh process")
    a = ap.parse_args(argv)
    case.flow_case("frank-1903-dem", a.model, t_end=2.0, threads=a.threads)  # compile
    w0, c0 = time.perf_counter(), time.process_time()
    run = case.flow_case("frank-1903-dem", a.model, t_end=a.t_end, threads=a.threads)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    load = os.getloadavg()[0]
    cold = cold_start(a.model) if a.cold_start else None
    print(json.dumps({"t_end_s": a.t_end, "threads": a.threads, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                      "peak_rss_MB": round(rss, 1), "load_average_1min": load, "cold_start_s": cold, **run.summary,
                      "recorded": RECORDED}, indent=2))


def cold_start(model: str) -> float:
    """Wall seconds of a 2 s Frank flow in a fresh Python process (imports and kernels loaded or compiled)."""
    code = f"from runout.flow import case; case.flow_case('frank-1903-dem', {model!r}, t_end=2.0, threads=1)"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return round(time.perf_counter() - t0, 2)


if __name__ == "__main__":
    main()
