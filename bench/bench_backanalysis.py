"""Speed of the back-analysis: a pooled posterior of the Canadian catalogue (24 events, 2
parameters plus sigma) per model, and optionally the whole leave-one-out.

Each timing is given with a ratio to a baseline run in the same process: the same number
of model runs as one sampler step makes, done by one ``run_columns`` call (the batch's
own cost, without the sampler).  Compilation is done before timing (the first batch run
of a rheology compiles it, about 20 s, cached on disk).

Goals (issue 10): the pooled back-analysis under a minute on 2 cores, the whole
leave-one-out under 15 minutes.

    python bench/bench_backanalysis.py [--loo] [--models general,coulomb,voellmy]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from runout.events import read_catalogue
from runout.inference import backanalyze, make_problem
from runout.inference.workflow import crossvalidate

FITS = {"general": ["phi_b", "d_p"], "coulomb": ["phi_b"], "voellmy": ["phi_b", "xi"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", default="general,coulomb,voellmy")
    ap.add_argument("--loo", action="store_true", help="also time the whole leave-one-out (minutes)")
    args = ap.parse_args()
    cat = read_catalogue("canada")
    print(f"{'model':10s}{'fit':>14s}{'seconds':>10s}{'runs/s':>10s}{'batch-only runs/s':>20s}{'ratio':>8s}")
    for model in args.models.split(","):
        prob = make_problem(cat, model, FITS[model])
        theta = np.column_stack([prob.priors[n].sample(np.random.default_rng(0), 8) for n in prob.fit])
        prob.run(theta)  # compile and warm up
        t0 = time.perf_counter()
        reps = 20
        for _ in range(reps):
            prob.run(theta)
        base_rate = reps * theta.shape[0] * len(cat) / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        post = backanalyze(prob, 16, 1500, 500, seed=0, progress=False)
        dt = time.perf_counter() - t0
        rate = post.diagnostics["model_runs"] / dt
        print(f"{model:10s}{','.join(FITS[model]):>14s}{dt:10.1f}{rate:10.0f}{base_rate:20.0f}{rate / base_rate:8.2f}")
        if args.loo:
            t0 = time.perf_counter()
            crossvalidate(cat, model, FITS[model], progress=False)
            print(f"{'':10s}leave-one-out (24 back-analyses, 800 steps): {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
