"""Cost of the single-run engine against the number of vertices of a noisy profile.

    python bench/bench_long_profile.py [--sizes 500,1000,2000,5000,10000] [--models general,coulomb,voellmy]

The profile: 6 km, a 31 deg slope onto a 2 % fall, every vertex displaced by noise of 5 %
of the spacing (so every vertex is a kink, most of more than a degree): the hostile case of
issue 18 #3.  The block: the paper-fig8 materials, dry, l = 200 m, H = 25 m.  One warm-up run
(Numba's import and its disk cache) comes first.  Printed as JSON per model: seconds per
run at each size, and the ratio of each to the 1000-vertex run in the same process (a
linear cost gives ratios near size / 1000).  Goal of issue 18: under 10 s at 10,000.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from runout import simulate
from runout.cases import ProfilePath, Scenario, get_case


def noisy(n, seed=1):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 6000.0, n)
    z = np.where(x < 2000.0, 1200.0 - 0.6 * x, np.maximum(0.0, -0.02 * (x - 2000.0))) + rng.normal(0.0, 0.05, n) * (6000.0 / n)
    params = get_case("paper-fig8").scenario().params.replace(l=200.0, H=25.0, Omega=2e4, d_w="dry")
    return Scenario(ProfilePath(tuple(x), tuple(z - z.min()), 100.0, False), params)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="500,1000,2000,5000,10000")
    ap.add_argument("--models", default="general,coulomb,voellmy")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    simulate(noisy(1500), "coulomb")  # warm-up: Numba's import and cache
    out = {}
    for model in args.models.split(","):
        row = {}
        for n in sizes:
            sc = noisy(n)
            t = time.perf_counter()
            s = simulate(sc, model).summary
            row[n] = {"seconds": round(time.perf_counter() - t, 3), "end_code": s["end_code"], "energy_residual": s["energy_residual"]}
        base = row.get(1000, row[sizes[0]])["seconds"]
        for n in sizes:
            row[n]["ratio_to_1000"] = round(row[n]["seconds"] / base, 2)
        out[model] = row
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
