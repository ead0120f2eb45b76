"""Batch throughput on 1000-vertex paths against two planes, in the same run.

    python bench/bench_profile.py [--members N] [--repeat R] [--bend-width W] [--paths profile,dem] [--smooth-z K] [--zoom F] [--order 1|3]

Members: the materials of the path's case with e ~ U(0.1, 0.9), d_p ~ U(0.02, 0.15) m,
phi_b ~ U(12, 24) deg.  Paths, each with the centripetal load on:

* ``profile``: 1000 vertices drawn from a smooth curve of the fig8 relief (30 deg at the
  top, curving down to the flat over 1 km, a gentle counter-slope beyond);
* ``dem``: the Frank DEM (20 m) resampled bilinearly to 5 m, the path traced from the
  release as the built-in case does, at 5 m spacing (767 vertices), with Frank's materials and block.

The baseline is the same members on the fig8 two planes (theta 30 deg, flat beyond the toe).
Reported: G-M (and C-M, V-M) members per second of `run_columns` on each path, their
ratio, and the worst deviation of the path members from the single-run engine (LSODA at
rtol 1e-10) on a subsample.  ``--bend-width``: the paths' bend window [m] (default: the
paths' default, docs/paths.md; 0: the turning at the vertices, as before 2026-12-17).
``--zoom F``: the DEM resampled to 20/F m and the path traced at that spacing (default 4;
5 gives 961 vertices); ``--order 3``: resampled by a cubic spline instead of bilinearly.
``--smooth-z K``: the DEM path's ``smooth_z`` (the moving average of its sampled elevations
over K points; default the path's own, :func:`runout.terrain.elevation_window`, which is 5
on this path; 1: none; docs/batch.md).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from bench_batch import best_rate  # noqa: E402  (bench/ is the script's folder)

import tempfile
from dataclasses import replace
from pathlib import Path

from runout import simulate
from runout.batch import run_columns
from runout.casefile import load_toml
from runout.cases import ProfilePath, Scenario, get_case


def smooth_profile(n=1000):
    """x from 0 to 6 km: slope angle 30 deg easing to 0 over the first 2.2 km (the fig8 relief), then rising at 3 deg."""
    x = np.linspace(0.0, 6000.0, n)
    ang = np.where(x < 2200.0, math.radians(30.0) * 0.5 * (1 + np.cos(np.pi * np.clip(x / 2200.0, 0, 1))), -math.radians(3.0) * np.clip((x - 2200.0) / 800.0, 0, 1))
    z = 1500.0 - np.concatenate([[0.0], np.cumsum(np.tan(0.5 * (ang[1:] + ang[:-1])) * np.diff(x))])
    return x, z


def columns(n, seed=0, base=None):
    """``n`` members of ``base`` (a scenario; default paper-fig8) with e, d_p and phi_b drawn."""
    base = base or get_case("paper-fig8").scenario()
    rng = np.random.default_rng(seed)
    return {**base.values, "e": rng.uniform(0.1, 0.9, n), "d_p": rng.uniform(0.02, 0.15, n), "phi_b": rng.uniform(12, 24, n)}


def dem_scenario(folder: Path, smooth_z: int | None = None, f: int = 4, order: int = 1) -> Scenario:
    """The Frank DEM and release resampled to 20/f m (f = 4: 5 m; the DEM by a spline of ``order``, 1 bilinear, 3 cubic; the
    release by nearest cell), traced as the built-in case at that spacing."""
    from scipy.ndimage import zoom

    from runout import cases, terrain

    data = Path(cases.__file__).parent / "data" / "frank-dem"
    dem = terrain.read_grid(data / "Frankslide_topography.asc", "DEM")
    rel = terrain.read_grid(data / "Frankslide_pile.asc", "release")

    def write(name, values, order):
        v = zoom(np.nan_to_num(values, nan=0.0 if order == 0 else float(np.nanmean(values))), f, order=order)
        ny, nx = v.shape
        cell = dem.dx / f
        # the corner of the first cell stays put; cell centres move by a fraction of a coarse cell (a bench, not a survey)
        x0, y_top = dem.x0, dem.y0  # read_grid's origin: the grid's west and north edges
        (folder / name).write_text(f"ncols {nx}\nnrows {ny}\nxllcorner {x0!r}\nyllcorner {y_top - ny * cell!r}\ncellsize {cell!r}\n"
                                   "NODATA_value -9999\n" + "\n".join(" ".join(f"{a:.3f}" for a in row) for row in v) + "\n")

    write("dem.asc", dem.values, order)
    write("release.asc", rel.values, 0)
    (folder / "case.toml").write_text('case = "frank-1903-dem"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "release.asc"\n'
                                      f'spacing = {dem.dx / f!r}\n'
                                     + ('' if smooth_z is None else f'smooth_z = {smooth_z}\n'))
    return load_toml(folder / "case.toml")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--check", type=int, default=20, help="path members checked against the engine")
    ap.add_argument("--bend-width", type=float, default=None, help="bend window of the paths [m] (default: the paths' default)")
    ap.add_argument("--paths", default="profile,dem")
    ap.add_argument("--smooth-z", type=int, default=None,
                    help="the DEM path's smooth_z: a moving average of its elevations over this many points (1: none; default: the path's, 5 here)")
    ap.add_argument("--zoom", type=int, default=4, help="the DEM path's resampling of the 20 m Frank DEM: cells (and spacing) of 20/zoom m "
                                                        "(4: 5 m, 767 vertices; 5: 4 m, 961)")
    ap.add_argument("--order", type=int, default=1, choices=(1, 3), help="the spline that resamples the DEM: 1 bilinear (kinks at the 20 m cells' "
                                                                           "edges), 3 cubic (smooth across them)")
    args = ap.parse_args()
    base = get_case("paper-fig8").scenario()
    x, z = smooth_profile()
    scenarios = {"profile": lambda tmp: Scenario(ProfilePath(tuple(x), tuple(z), 200.0, True), base.params),
                 "dem": lambda tmp: dem_scenario(tmp, args.smooth_z, args.zoom, args.order)}
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.paths.split(","):
            sc = scenarios[name](Path(tmp))
            if args.bend_width is not None:
                sc = Scenario(replace(sc.path, bend_width=args.bend_width), sc.params)
            prof = sc.profile()
            cols = columns(args.members, 2, sc)  # the path's own case: fig8 on the profile, Frank on its DEM
            planes_cols = {**cols, "theta": 30.0, "alpha": 0.0, "L": 1000.0}
            report[name] = {"vertices": int(prof.s.size), "kinks": int(prof.kinks().size), "bend_width": sc.path.bend_width,
                            "smooth_z": getattr(sc.path, "smooth_z", None)}
            print(f"{name}: {prof.s.size} vertices, bend_width {sc.path.bend_width:g} m", flush=True)
            for model in ("general", "coulomb", "voellmy"):
                small = {k: (v[:10] if np.ndim(v) else v) for k, v in cols.items()}
                run_columns(small, model, path=prof)  # compile / load the stepper
                run_columns({**small, "theta": 30.0, "alpha": 0.0, "L": 1000.0}, model)
                r_planes = best_rate(lambda: run_columns(planes_cols, model), args.members, args.repeat)
                r_prof = best_rate(lambda: run_columns(cols, model, path=prof), args.members, args.repeat)
                sub = {k: (v[: args.check] if np.ndim(v) else v) for k, v in cols.items()}
                b = run_columns(sub, model, path=prof)
                worst = 0.0
                for i in range(args.check):
                    e = simulate(sc.replace(e=float(sub["e"][i]), d_p=float(sub["d_p"][i]), phi_b=float(sub["phi_b"][i])), model).summary
                    worst = max(worst, abs(b["travel_m"][i] - e["travel_m"]) / e["travel_m"])
                report[name][model] = {"planes_members_per_s": r_planes, "path_members_per_s": r_prof, "ratio": r_prof / r_planes,
                                       "worst_travel_dev": worst}
                print(f"  {model:8s} planes {r_planes:8.0f}/s   {name} {r_prof:8.0f}/s   ratio {r_prof / r_planes:5.2f}   "
                      f"worst travel deviation from the engine ({args.check} members) {worst:.1e}", flush=True)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
