"""What carrying the event rule's unknowns costs and how much each one widens the intervals.

For a back-analysis folder (its posterior held fixed, not refitted), each field of the
rule is carried alone, then all of them, with ``--rule-draws K`` variants per event:

* the mean width of the 80% predictive interval, ``log10(P90 / P10)``, over the events,
  and its ratio to the fixed rule's;
* the time of one likelihood evaluation of 16 walkers on every event, as a ratio to the
  fixed rule's in the same process (about K: the variants are K times the runs).

A refit with the unknowns carried also changes the posterior (``sigma`` shrinks as the
variants explain part of the scatter); docs/backanalysis.md gives the refitted figures.

    python bench/bench_rule_unknowns.py POSTERIOR_DIR [--draws K] [--n N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from runout.events import EventRule, read_catalogue
from runout.inference import predictive
from runout.inference.outputs import load_posterior
from runout.inference.workflow import problem_from_posterior


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("posterior", help="a folder written by runout backanalyze (on the built-in canada catalogue)")
    ap.add_argument("--draws", type=int, default=8)
    ap.add_argument("--n", type=int, default=400, help="posterior samples of the predictive")
    args = ap.parse_args()
    post = load_posterior(args.posterior)
    if post.settings.get("rule_priors"):
        raise SystemExit("give a back-analysis made with the fixed rule")
    cat = read_catalogue("canada")
    theta = post.samples[np.linspace(0, post.samples.shape[0] - 1, 16).astype(int)]
    rows = []
    for label, fields in [("fixed rule", [])] + [(f, [f]) for f in EventRule.PRIORS] + [("all five", list(EventRule.PRIORS))]:
        post.settings["rule_priors"] = {f: EventRule.PRIORS[f] for f in fields}
        post.settings["rule_draws"] = args.draws if fields else 1
        prob = problem_from_posterior(post, cat)
        prob.pointwise(theta[:2])  # warm up (compiles the first time)
        t0 = time.perf_counter()
        prob.pointwise(theta)
        dt = time.perf_counter() - t0
        L = predictive(post, prob, n=args.n, seed=1)["L_pred"]
        q = np.percentile(np.log10(L), [10, 90], axis=0)
        rows.append((label, float(np.mean(q[1] - q[0])), dt))
    w0, t0 = rows[0][1], rows[0][2]
    print(f"posterior {args.posterior} ({post.settings['model']}), {args.draws} variants per event, {args.n} predictive samples")
    print(f"{'carried':16s}{'80% width [log10]':>19s}{'x fixed':>9s}{'likelihood time':>17s}{'x fixed':>9s}")
    for label, w, dt in rows:
        print(f"{label:16s}{w:19.3f}{w / w0:9.2f}{dt:15.3f} s{dt / t0:9.2f}")


if __name__ == "__main__":
    main()
