"""Batch throughput with entrainment on against off, in the same process.

    python bench/bench_entrainment.py [--members N] [--repeat R]

Members: the paper-fig8 case (two planes, theta 30 deg, L 1000 m, flat beyond the toe) with
e ~ U(0.1, 0.9), d_p ~ U(0.02, 0.15) m and phi_b ~ U(12, 24) deg (bench_batch.columns).
"On": one erodible zone from the start to 1500 m beyond it (horizontal), E_s = 3e-4 1/m,
saturated; the same members "off" (no zone).  Reported per model: members per second of
`run_columns` each way (best of --repeat) and their ratio.  Goal of issue 17: on >= 0.8 x off.

Zone counts (issue 32: each run of positive depth in a raster is a zone, so real rasters give
many): ``--zones 1,10,100,1000`` times, for each count, one single-run C-M run (the engine) and
the batch of ``--zone-members`` C-M members, over that many short zones of E_s = 3e-4 1/m
(together half of the 1500 m beyond the start, evenly spread); with ``--compare-with DIR``,
the same in a subprocess on another checkout, and the ratios.

For "off, before and after" (issue 17: unchanged within 5 %), run `bench/bench_batch.py`'s
figure on two checkouts in one process is not possible; instead `--compare-with DIR` times
`run_columns` off here and in a worktree of another commit (its `src` first on the path, in a
subprocess), alternately, and reports the ratio.  With `--compare-on` it times the members
"on" (the zone above; D_s at its default 0, no deposition) the same way: the entrainment path
before and after a change to the mass law (issue 30: the deposition law).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from bench_batch import best_rate, columns  # noqa: E402  (bench/ is the script's folder)

from runout.batch import run_columns
from runout.cases import get_case

MODELS = ("general", "coulomb", "voellmy")


def zone():
    from runout.entrainment import Zone  # not at the top: --compare-with runs this file on a checkout without it

    prof = get_case("paper-fig8").scenario().profile()
    h0 = float(prof.point(prof.start)[0])
    return (Zone(h0 - 1.0, h0 + 1500.0, E_s=3e-4, saturated=True),)


def many_zones(n):
    """``n`` short zones over the 1500 m beyond the start: each ``750 / n`` m long, evenly spread."""
    from runout.entrainment import Zone

    prof = get_case("paper-fig8").scenario().profile()
    h0 = float(prof.point(prof.start)[0])
    w = 1500.0 / n
    return tuple(Zone(h0 + k * w + 0.25 * w, h0 + k * w + 0.75 * w, E_s=3e-4) for k in range(n))


def zone_times(counts, members, engine_max=10**9):
    """Per zone count: seconds of one engine C-M run (up to ``engine_max`` zones) and of the
    batch of ``members`` C-M members."""
    import time
    from dataclasses import replace

    from runout import simulate

    sc = get_case("paper-fig8").scenario()
    cols = columns(members, 2)
    run_columns({k: (v[:4] if hasattr(v, "__len__") and not isinstance(v, str) else v) for k, v in cols.items()}, "coulomb",
                entrainment=many_zones(1))  # compiled (or loaded) before the clock runs
    simulate(replace(sc, entrainment=many_zones(1)), "coulomb")
    out = {}
    for n in counts:
        zones = many_zones(n)
        t0 = time.perf_counter()
        front = simulate(replace(sc, entrainment=zones), "coulomb").summary["front_x_m"] if n <= engine_max else None
        t1 = time.perf_counter()
        b = run_columns(cols, "coulomb", entrainment=zones)
        t2 = time.perf_counter()
        out[str(n)] = {"engine_s": round(t1 - t0, 3) if front is not None else None, "batch_s": round(t2 - t1, 3),
                       "front_x_m": front, "batch_front_x_m": b["front_x_m"].tolist()}
        print(f"{n:5d} zones: engine {t1 - t0:8.3f} s   batch ({members} members) {t2 - t1:8.3f} s", file=sys.stderr, flush=True)
    return out


def zone_report(args):
    counts = [int(c) for c in args.zones.split(",")]
    here = zone_times(counts, args.zone_members, args.engine_max_zones)
    report = {"here": here}
    if args.compare_with:
        env = {**os.environ, "PYTHONPATH": os.path.abspath(os.path.join(args.compare_with, "src"))}
        out = subprocess.run([sys.executable, __file__, "--zones", args.zones, "--zone-members", str(args.zone_members), "--zones-only",
                              "--engine-max-zones", str(args.engine_max_zones)],
                             env=env, capture_output=True, text=True, check=True, cwd=os.path.dirname(os.path.abspath(__file__)))
        there = json.loads(out.stdout.strip().splitlines()[-1])
        report["there"] = there
        for n in map(str, counts):
            e = there[n]["engine_s"] / here[n]["engine_s"] if here[n]["engine_s"] else float("nan")
            b = there[n]["batch_s"] / here[n]["batch_s"]
            same = there[n]["front_x_m"] == here[n]["front_x_m"] and there[n]["batch_front_x_m"] == here[n]["batch_front_x_m"]
            print(f"{n:>5s} zones: engine there/here {e:6.2f}x   batch there/here {b:6.2f}x   front_x_m identical: {same}", flush=True)
    print(json.dumps(report))


def off_rate(model, n, repeat):
    cols = columns(n, 1)
    run_columns({k: (v[:10] if hasattr(v, "__len__") and not isinstance(v, str) else v) for k, v in cols.items()}, model)
    return best_rate(lambda: run_columns(cols, model), n, repeat)


def on_rate(model, n, repeat):
    cols = columns(n, 1)
    run_columns({k: (v[:10] if hasattr(v, "__len__") and not isinstance(v, str) else v) for k, v in cols.items()}, model, entrainment=zone())
    return best_rate(lambda: run_columns(cols, model, entrainment=zone()), n, repeat)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--compare-with", default=None, help="a worktree of another commit: time 'off' there too")
    ap.add_argument("--off-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--compare-on", action="store_true", help="with --compare-with, time 'on' (one zone, D_s = 0) there and here instead of 'off'")
    ap.add_argument("--zones", default=None, help="zone counts, e.g. 1,10,100,1000: time the engine and the batch over that many zones")
    ap.add_argument("--zone-members", type=int, default=2000, help="members of the batch in --zones")
    ap.add_argument("--zones-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--engine-max-zones", type=int, default=10**9, help="in --zones, time the engine only up to this many zones")
    args = ap.parse_args()
    if args.zones:
        if args.zones_only:
            print(json.dumps(zone_times([int(c) for c in args.zones.split(",")], args.zone_members, args.engine_max_zones)))
        else:
            zone_report(args)
        return
    if args.off_only:
        rate = on_rate if args.compare_on else off_rate
        print(json.dumps({m: rate(m, args.members, args.repeat) for m in MODELS}))
        return
    cols = columns(args.members, 1)
    report = {m: {} for m in MODELS}
    for model in () if args.compare_on else MODELS:
        small = {k: (v[:10] if hasattr(v, "__len__") and not isinstance(v, str) else v) for k, v in cols.items()}
        run_columns(small, model)
        run_columns(small, model, entrainment=zone())
        r_off = best_rate(lambda: run_columns(cols, model), args.members, args.repeat)
        r_on = best_rate(lambda: run_columns(cols, model, entrainment=zone()), args.members, args.repeat)
        report[model] = {"off_members_per_s": round(r_off), "on_members_per_s": round(r_on), "on_over_off": round(r_on / r_off, 3)}
        print(f"{model:8s} off {r_off:8.0f}/s  on {r_on:8.0f}/s  ratio {r_on / r_off:5.2f}", flush=True)
    if args.compare_with:
        here = os.path.dirname(os.path.abspath(__file__))
        rounds = {"here": [], "there": []}
        for _ in range(2):
            for name, src in (("here", os.path.join(here, "..", "src")), ("there", os.path.join(args.compare_with, "src"))):
                env = {**os.environ, "PYTHONPATH": os.path.abspath(src)}
                out = subprocess.run([sys.executable, __file__, "--off-only", "--members", str(args.members), "--repeat", str(args.repeat)]
                                     + (["--compare-on"] if args.compare_on else []),
                                     env=env, capture_output=True, text=True, check=True, cwd=here)
                rounds[name].append(json.loads(out.stdout.strip().splitlines()[-1]))
        what = "on" if args.compare_on else "off"
        for model in MODELS:
            h = max(r[model] for r in rounds["here"])
            t = max(r[model] for r in rounds["there"])
            report[model].update({f"{what}_here": round(h), f"{what}_there": round(t), f"{what}_here_over_there": round(h / t, 3)})
            print(f"{model:8s} {what} here {h:8.0f}/s  there {t:8.0f}/s  ratio {h / t:5.3f}", flush=True)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
