"""Time of `runout map` on the Frank DEM, and the share of path routing in it; or a flow map.

    python bench/bench_map.py [--n 10000] [--model general] [--workers W]
    python bench/bench_map.py --solver flow [--n 200] [--model coulomb] [--spec SPEC.toml] [--t-end S] [--workers W] [--out DIR]

Routed (the default): one warm-up map of 200 members first (Numba's compilation or its disk
cache).  Then, in the same process: the whole map of ``--n`` members (seconds, members per
second), and the routing alone for 2000 members (the compiled walk, without smoothing, the
physics or footprints), as JSON.  Goal of issue 16: 10,000 members in under 20 s on 2 cores.

``--solver flow``: the map of ``--n`` depth-averaged flows (issue 28; goal: 200 members in
15 min), no warm-up (each worker compiles the flow's kernels once, counted), with
``[map] t_end`` from ``--t-end``; then the routed map of 10,000 members with the same model
and materials, and both maps' ``p_reach`` side by side (:func:`footprint`): the area with
``p_reach >= 0.5``, the farthest cell at ``p_reach >= 0.1`` and ``>= 0.5`` from the
release's crown and its azimuth, and the azimuth of the ``p_reach``-weighted centre of the
cells reached, from the crown.  The per-member time is the map's time times the workers
over the members, and the projection to 200 members follows from it.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from runout.maps import MapRun, map_request, run_map
from runout.maps.route import route


def footprint(request, out) -> dict:
    """A map's ``p_reach`` summarised from the crown of its release (the release's highest cell).

    Parameters
    ----------
    request : runout.maps.MapRun
        The map (its DEM and release).
    out : str or Path
        Its folder (``p_reach.tif``).

    Returns
    -------
    dict
        ``area_p50_km2`` [km2]; ``reach_p10_m``, ``reach_p50_m`` [m] and their azimuths
        [deg from north] (the farthest cell with ``p_reach`` at least 0.1, 0.5); the
        azimuth of the ``p_reach``-weighted centre of the cells reached [deg].
    """
    import rasterio

    with rasterio.open(Path(out) / "p_reach.tif") as ds:
        p = ds.read(1, masked=True).filled(np.nan)
    dem = request.dem
    ny, nx = p.shape
    E = dem.x0 + (np.arange(nx) + 0.5) * dem.dx
    N = dem.y0 - (np.arange(ny) + 0.5) * dem.dy
    z = np.where(np.nan_to_num(request.release.values) > 0, dem.values, -np.inf)
    jc, ic = np.unravel_index(np.argmax(z), z.shape)
    dE, dN = np.broadcast_arrays(E[None, :] - E[ic], N[:, None] - N[jc])
    dist = np.hypot(dE, dN)
    az = lambda e, n: round(math.degrees(math.atan2(e, n)) % 360.0, 1)  # noqa: E731
    res = {"area_p50_km2": round(float(np.nansum(p >= 0.5)) * dem.dx * dem.dy / 1e6, 3)}
    for level in (0.1, 0.5):
        d = np.where(np.nan_to_num(p) >= level, dist, -1.0)
        j, i = np.unravel_index(np.argmax(d), d.shape)
        res[f"reach_p{round(level * 100)}_m"] = round(float(d[j, i]), 1)
        res[f"reach_p{round(level * 100)}_azimuth_deg"] = az(dE[j, i], dN[j, i])
    w = np.nan_to_num(p)
    res["weighted_centre_azimuth_deg"] = az(float((w * dE).sum()), float((w * dN).sum()))
    return res


def flow_bench(args) -> dict:
    """The flow map of ``--n`` members and the routed map beside it (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "frank.toml"
        case.write_text(f'case = "frank-1903-dem"\n[map]\nt_end = {args.t_end}\n')
        out = Path(args.out or tmp)
        req = map_request("flow", str(case), args.model, n=args.n, seed=0, spec=args.spec)
        t = time.perf_counter()
        res = run_map(req, out / "flow-map", progress=not args.quiet, workers=args.workers)
        total = time.perf_counter() - t
        workers = res["timings"]["workers"]
        per_member = total * workers / max(res["timings"]["chunks_run"], 1)
        routed = MapRun(str(case), args.model, n=10000, seed=0, spec=args.spec)
        t = time.perf_counter()
        run_map(routed, out / "routed-map", progress=False, workers=args.workers)
        t_routed = time.perf_counter() - t
        return {"model": args.model, "n": args.n, "t_end_s": args.t_end, "workers": workers, "map_seconds": round(total, 1),
                "seconds_per_member_per_worker": round(per_member, 1), "projected_200_members_min": round(200 * per_member / workers / 60, 1),
                "members_run": res["members_run"], "failed": res["failed"], "stopped": res["stopped"], "still_moving": res["still_moving"],
                "members_p10_p50_p90": res["members_p10_p50_p90"], "notes": res["notes"],
                "flow_map": footprint(req, out / "flow-map"), "routed_map_10000": {**footprint(routed, out / "routed-map"), "seconds": round(t_routed, 1)}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--solver", default="routed", choices=["routed", "flow"])
    ap.add_argument("--n", type=int, default=None, help="members (default 10000 routed, 200 flow)")
    ap.add_argument("--model", default=None, help="rheology (default general routed, coulomb flow)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--spec", default=None, help="flow: an ensemble spec of the materials (default: the case's)")
    ap.add_argument("--t-end", type=float, default=100.0, help="flow: [map] t_end [s] (default 100, issue 28's Frank flow)")
    ap.add_argument("--out", default=None, help="flow: keep the two maps' folders here")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    if args.solver == "flow":
        args.n, args.model = args.n or 200, args.model or "coulomb"
        print(json.dumps(flow_bench(args), indent=1))
        return
    args.n, args.model = args.n or 10000, args.model or "general"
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
