"""Batch throughput on a 1000-vertex profile against two planes, in the same run.

    python bench/bench_profile.py [--members N] [--repeat R]

Members: the paper-fig8 materials with e ~ U(0.1, 0.9), d_p ~ U(0.02, 0.15) m,
phi_b ~ U(12, 24) deg.  Paths: the fig8 two planes (theta 30 deg, flat beyond the toe), and
a profile of 1000 vertices drawn from a smooth curve of the same relief (30 deg at the top,
curving down to the flat over 1 km, a gentle counter-slope beyond), with the centripetal
load on.  Reported: G-M (and C-M, V-M) members per second of `run_columns` on each path,
their ratio, and the worst deviation of the profile members from the single-run engine
(LSODA at rtol 1e-10) on a subsample.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from bench_batch import best_rate  # noqa: E402  (bench/ is the script's folder)

from runout import simulate
from runout.batch import run_columns
from runout.cases import ProfilePath, Scenario, get_case


def smooth_profile(n=1000):
    """x from 0 to 6 km: slope angle 30 deg easing to 0 over the first 2.2 km (the fig8 relief), then rising at 3 deg."""
    x = np.linspace(0.0, 6000.0, n)
    ang = np.where(x < 2200.0, math.radians(30.0) * 0.5 * (1 + np.cos(np.pi * np.clip(x / 2200.0, 0, 1))), -math.radians(3.0) * np.clip((x - 2200.0) / 800.0, 0, 1))
    z = 1500.0 - np.concatenate([[0.0], np.cumsum(np.tan(0.5 * (ang[1:] + ang[:-1])) * np.diff(x))])
    return x, z


def columns(n, seed=0):
    base = get_case("paper-fig8").scenario()
    rng = np.random.default_rng(seed)
    return {**base.params.values, "e": rng.uniform(0.1, 0.9, n), "d_p": rng.uniform(0.02, 0.15, n), "phi_b": rng.uniform(12, 24, n)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--check", type=int, default=20, help="profile members checked against the engine")
    args = ap.parse_args()
    x, z = smooth_profile()
    base = get_case("paper-fig8").scenario()
    sc = Scenario(ProfilePath(tuple(x), tuple(z), 200.0, True), base.params)
    prof = sc.profile()
    cols = columns(args.members, 2)
    planes_cols = {**cols, "theta": 30.0, "alpha": 0.0, "L": 1000.0}
    report = {"vertices": int(prof.s.size), "kinks": int(prof.kinks().size)}
    for model in ("general", "coulomb", "voellmy"):
        run_columns(columns(10), model, path=prof)  # compile / load the stepper
        run_columns({**columns(10), "theta": 30.0}, model)
        r_planes = best_rate(lambda: run_columns(planes_cols, model), args.members, args.repeat)
        r_prof = best_rate(lambda: run_columns(cols, model, path=prof), args.members, args.repeat)
        sub = {k: (v[: args.check] if np.ndim(v) else v) for k, v in cols.items()}
        b = run_columns(sub, model, path=prof)
        worst = 0.0
        for i in range(args.check):
            e = simulate(sc.replace(e=float(sub["e"][i]), d_p=float(sub["d_p"][i]), phi_b=float(sub["phi_b"][i])), model).summary
            worst = max(worst, abs(b["travel_m"][i] - e["travel_m"]) / e["travel_m"])
        report[model] = {"planes_members_per_s": r_planes, "profile_members_per_s": r_prof, "ratio": r_prof / r_planes, "worst_travel_dev": worst}
        print(f"{model:8s} planes {r_planes:8.0f}/s   profile (1000 vertices) {r_prof:8.0f}/s   ratio {r_prof / r_planes:5.2f}   "
              f"worst travel deviation from the engine ({args.check} members) {worst:.1e}", flush=True)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
