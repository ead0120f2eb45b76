"""Time of `runout map` on the Frank DEM, and the share of path routing in it.

    python bench/bench_map.py [--n 10000] [--model general] [--workers W]

One warm-up map of 200 members first (Numba's compilation or its disk cache).  Then, in the
same process: the whole map of ``--n`` members (seconds, members per second), and the routing
alone for 2000 members (the compiled walk, without smoothing, the physics or footprints),
as JSON.  Goal of issue 16: 10,000 members in under 20 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np

from runout.maps import MapRun, run_map
from runout.maps.route import route


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--model", default="general")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_map(MapRun("frank-1903-dem", args.model, n=200, seed=99), f"{tmp}/warm", progress=False, workers=1)
        t = time.perf_counter()
        res = run_map(MapRun("frank-1903-dem", args.model, n=args.n, seed=0), f"{tmp}/map", progress=False, workers=args.workers)
        total = time.perf_counter() - t
    req = MapRun("frank-1903-dem", args.model, n=2000, seed=0)
    starts = req._starts(np.arange(2000))
    g, bufE, bufN = req.dem, np.empty(20000), np.empty(20000)
    t = time.perf_counter()
    points = 0
    for i in range(2000):
        n, _ = route(g.values, g.x0, g.y0, g.dx, g.dy, starts[i, 0], starts[i, 1], req.settings.exponent, req.settings.persistence, 300.0, 5000.0, i, bufE, bufN)
        points += n
    t_route = time.perf_counter() - t
    print(json.dumps({"model": args.model, "n": args.n, "workers": res["timings"]["workers"], "map_seconds": round(total, 2),
                      "members_per_second": round(args.n / total), "route_us_per_member": round(1e6 * t_route / 2000, 1),
                      "route_points_per_member": round(points / 2000)}, indent=1))


if __name__ == "__main__":
    main()
