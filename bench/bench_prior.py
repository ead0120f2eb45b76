"""The prior's cost in a back-analysis: scipy distributions frozen once (runout.distributions._frozen)
against frozen on every call (the code before 2026-12-20), in the same process.

    python bench/bench_prior.py [--steps N]

Times ``log_prior`` of the V-M Canadian problem (16 walkers' rows) and one short
``backanalyze`` each way (the batch compiled first), and checks that both give the same numbers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from runout import distributions as D
from runout.events import read_catalogue
from runout.inference import backanalyze, make_problem


def per_call(prob, theta, n=2000):
    t = time.perf_counter()
    for _ in range(n):
        prob.log_prior(theta)
    return (time.perf_counter() - t) / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    args = ap.parse_args()
    prob = make_problem(read_catalogue("canada"), "voellmy", ["phi_b", "xi"])
    theta = np.array([[15.0, 500.0, 0.12]] * 16)
    cached = D._frozen
    every_call = lambda kind, a: D.KINDS[kind].scipy(*a)  # noqa: E731  (the baseline)
    backanalyze(prob, nwalkers=16, nsteps=5, burn=0, seed=0, progress=False)  # compile
    out = {}
    for name, fn in (("every call", every_call), ("once", cached), ("every call", every_call), ("once", cached)):
        D._frozen = fn
        t = time.perf_counter()
        post = backanalyze(prob, nwalkers=16, nsteps=args.steps, burn=0, seed=0, progress=False)
        dt = time.perf_counter() - t
        out.setdefault(name, []).append((per_call(prob, theta), dt, np.asarray(post.samples)))
    D._frozen = cached
    same = np.array_equal(out["once"][0][2], out["every call"][0][2])
    for name, rows in out.items():
        print(f"{name:10s}  log_prior {min(r[0] for r in rows) * 1e3:6.3f} ms   backanalyze {args.steps} steps {min(r[1] for r in rows):6.1f} s")
    print(f"ratio (every call / once): log_prior {min(r[0] for r in out['every call']) / min(r[0] for r in out['once']):.1f}x, "
          f"backanalyze {min(r[1] for r in out['every call']) / min(r[1] for r in out['once']):.2f}x; same samples: {same}")


if __name__ == "__main__":
    main()
