"""Ensembles: sample uncertain parameters, run the batch solver in chunks, summarise.

A spec (TOML) names a base case, the model(s), the number of members, the sampling and
a distribution for any parameter::

    case = "paper-fig8"
    models = ["general"]
    n = 10000
    sampling = "lhs"          # "mc", "lhs" or "sobol"
    seed = 1
    chunk = 2000              # members per chunk (the unit of work, of output and of resume)
    rtol = 1e-6               # optional: tolerance of the batch solver (default: its own)

    [params.phi_b]
    dist = "normal"           # fixed, uniform, normal, lognormal, triangular
    mean = 18.0
    sd = 2.0

    [sensitivity]             # optional: Sobol indices or Morris screening with SALib
    method = "sobol"          # or "morris"
    n = 512

Every distribution is truncated to the parameter's allowed range (``runout params``).
Member ``i``'s inputs depend only on the spec and ``i``, so chunks can run in any order,
on any worker, and an interrupted ensemble resumes from the chunks already written.
The ensemble is named by a hash of its full spec.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

import numpy as np
from scipy import stats
from scipy.stats import qmc

from .batch import DEFAULT_RTOL, run_columns
from .cases import DEFAULT_CASE, get_case
from .rheology import REGISTRY as MODELS
from .params import ALL_SPECS as SPECS, MemberParameterError, ParameterError, validate_columns

DISTS = {
    "fixed": ("value",),
    "uniform": ("low", "high"),
    "normal": ("mean", "sd"),
    "lognormal": ("median", "sigma_log"),
    "triangular": ("low", "mode", "high"),
}
SAMPLINGS = ("mc", "lhs", "sobol")
# Generation of the sampling and of the batch solver behind a table; part of every spec's
# hash, so that a resumed ensemble never mixes chunks computed by two generations.
# 2: keyed (Feistel) Latin-hypercube permutation, batch solver at rtol 1e-6.
ENSEMBLE_FORMAT = 2
SUMMARY_COLUMNS = ("travel_m", "front_beyond_toe_m", "horizontal_m", "drop_m", "reach_angle_deg", "vmax_ms", "duration_s", "stopped", "never_stops", "energy_residual", "reversals", "s_s_max_m", "handed_off")
OUTPUTS = ("travel_m", "vmax_ms", "duration_s")


@dataclass
class Dist:
    name: str
    kind: str
    args: dict[str, float]
    lo: float
    hi: float

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF of the distribution truncated to ``[lo, hi]`` (``u`` in [0, 1))."""
        if self.kind == "fixed":
            return np.full_like(u, self.args["value"], dtype=float)
        d = self._frozen()
        c_lo, c_hi = d.cdf(self.lo), d.cdf(self.hi)
        if not c_hi > c_lo:
            raise ParameterError(f"distribution of {self.name!r} has no probability inside its allowed range [{self.lo:g}, {self.hi:g}]")
        x = d.ppf(c_lo + np.asarray(u) * (c_hi - c_lo))
        return np.clip(x, self.lo, self.hi)

    def _frozen(self):
        a = self.args
        if self.kind == "uniform":
            return stats.uniform(a["low"], a["high"] - a["low"])
        if self.kind == "normal":
            return stats.norm(a["mean"], a["sd"])
        if self.kind == "lognormal":
            return stats.lognorm(a["sigma_log"], scale=a["median"])
        if self.kind == "triangular":
            width = a["high"] - a["low"]
            return stats.triang((a["mode"] - a["low"]) / width, loc=a["low"], scale=width)
        raise AssertionError(self.kind)


@dataclass
class Spec:
    case: str
    models: list[str]
    n: int
    sampling: str
    seed: int
    chunk: int
    dists: list[Dist]
    sensitivity: dict | None = None
    raw: dict = field(default_factory=dict)
    rtol: float = DEFAULT_RTOL  # relative tolerance of the batch solver

    @property
    def sampled(self) -> list[Dist]:
        return [d for d in self.dists if d.kind != "fixed"]

    @property
    def name(self) -> str:
        """Short hash of the canonical spec: the ensemble's name."""
        text = json.dumps(self.raw, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    @property
    def n_chunks(self) -> int:
        return math.ceil(self.n / self.chunk)


def _range(name: str, base) -> tuple[float, float]:
    spec = SPECS[name]
    if name == "d_w":
        return base.derived()["d_w_min"], base.H
    lo = -math.inf if spec.lo is None else spec.lo
    hi = math.inf if spec.hi is None else spec.hi
    eps = 1e-12 * max(1.0, abs(lo), abs(hi)) if math.isfinite(lo) and math.isfinite(hi) else 1e-12
    return (lo + eps if spec.lo_open else lo), (hi - eps if spec.hi_open else hi)


def parse_spec(data: dict[str, Any]) -> Spec:
    """Validate a spec mapping (from TOML); unknown keys and bad values are errors."""
    allowed = {"case", "model", "models", "n", "sampling", "seed", "chunk", "params", "sensitivity", "rtol"}
    for key in data:
        if key not in allowed:
            raise ParameterError(f"unknown ensemble key {key!r}; allowed: {', '.join(sorted(allowed))}")
    case = data.get("case", DEFAULT_CASE)
    base = get_case(case).scenario()
    models = data.get("models", [data["model"]] if "model" in data else ["general"])
    if isinstance(models, str):
        models = [models]
    for m in models:
        if m not in MODELS:
            raise ParameterError(f"unknown model {m!r} in the ensemble; choose from {', '.join(MODELS)}")
    sampling = data.get("sampling", "mc")
    if sampling not in SAMPLINGS:
        raise ParameterError(f"sampling = {sampling!r}; choose one of {', '.join(SAMPLINGS)}")
    ints = {}
    for key, default, lo in (("n", 1000, 1), ("seed", 0, 0), ("chunk", 2000, 1)):
        v = data.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ParameterError(f"ensemble {key!r} must be an integer >= {lo}; got {v!r}")
        ints[key] = v
    # the tolerance actually used is part of the spec (and of its hash), so that a changed
    # default never mixes chunks computed at two tolerances
    rtol = data.get("rtol", DEFAULT_RTOL)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not (0.0 < rtol < 1e-2):
        raise ParameterError(f"ensemble 'rtol' must be a number in (0, 1e-2); got {rtol!r}")
    dists = []
    for name, d in (data.get("params") or {}).items():
        if name not in SPECS:
            raise ParameterError(f"unknown parameter {name!r} in [params]; known parameters: {', '.join(SPECS)}")
        if not isinstance(d, dict) or "dist" not in d:
            raise ParameterError(f"[params.{name}] needs dist = one of {', '.join(DISTS)}")
        kind = d["dist"]
        if kind not in DISTS:
            raise ParameterError(f"[params.{name}] dist = {kind!r}; choose one of {', '.join(DISTS)}")
        keys = set(d) - {"dist"}
        if keys != set(DISTS[kind]):
            raise ParameterError(f"[params.{name}] dist = {kind!r} takes {', '.join(DISTS[kind])}; got {', '.join(sorted(keys)) or 'nothing'}")
        args = {}
        for k in DISTS[kind]:
            v = d[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"[params.{name}] {k} must be a finite number; got {v!r}")
            args[k] = float(v)
        if kind in ("normal",) and args["sd"] <= 0 or kind == "lognormal" and (args["sigma_log"] <= 0 or args["median"] <= 0):
            raise ParameterError(f"[params.{name}] {kind} needs a positive spread (and median)")
        if kind in ("uniform", "triangular") and not args["low"] < args["high"]:
            raise ParameterError(f"[params.{name}] needs low < high")
        if kind == "triangular" and not args["low"] <= args["mode"] <= args["high"]:
            raise ParameterError(f"[params.{name}] needs low <= mode <= high")
        lo, hi = _range(name, base)
        if kind == "fixed":
            base.replace(**{name: args["value"]})  # validates the value
        dists.append(Dist(name, kind, args, lo, hi))
    sens = data.get("sensitivity")
    if sens is not None:
        if set(sens) - {"method", "n"} or sens.get("method") not in ("sobol", "morris"):
            raise ParameterError("[sensitivity] takes method = 'sobol' or 'morris' and n (an integer)")
        if not isinstance(sens.get("n", 256), int) or sens.get("n", 256) < 2:
            raise ParameterError("[sensitivity] n must be an integer >= 2")
    raw = {"case": case, "models": models, "n": ints["n"], "sampling": sampling, "seed": ints["seed"], "chunk": ints["chunk"],
           "params": {d.name: {"dist": d.kind, **d.args} for d in dists}, "sensitivity": sens, "rtol": float(rtol),
           "format": ENSEMBLE_FORMAT}
    spec = Spec(case, models, ints["n"], sampling, ints["seed"], ints["chunk"], dists, sens, raw, float(rtol))
    if sens is None and len(spec.sampled) == 0:
        raise ParameterError("the ensemble samples no parameter: give [params.NAME] with a distribution")
    return spec


def load_spec(path) -> Spec:
    path = FsPath(path)
    try:
        return parse_spec(tomllib.loads(path.read_text()))
    except FileNotFoundError:
        raise ParameterError(f"ensemble spec {str(path)!r} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"ensemble spec {str(path)!r} is not valid TOML: {exc}") from None


# --------------------------------------------------------------------------------------
# sampling: member i's unit-cube point depends only on (spec, i)
# --------------------------------------------------------------------------------------
def unit_sample(spec: Spec, start: int, stop: int) -> np.ndarray:
    """Points in [0, 1)^d for members ``start .. stop-1``."""
    d = len(spec.sampled)
    m = stop - start
    if d == 0:
        return np.zeros((m, 0))
    if spec.sampling == "mc":
        return _chunked_uniform(spec, start, stop, d, stream=0)
    if spec.sampling == "sobol":
        eng = qmc.Sobol(d, scramble=True, seed=spec.seed)
        if start:
            eng.fast_forward(start)
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return eng.random(m)
    # Latin hypercube: one stratum of n per member and dimension, strata permuted per
    # dimension by a keyed permutation evaluated member by member (memory and time per
    # chunk do not grow with n)
    jitter = _chunked_uniform(spec, start, stop, d, stream=1)
    out = np.empty((m, d))
    idx = np.arange(start, stop, dtype=np.int64)
    for j in range(d):
        out[:, j] = (keyed_permutation(idx, spec.n, [spec.seed, 2, j]) + jitter[:, j]) / spec.n
    return out


_FEISTEL_ROUNDS = 6


def _mix64(z: np.ndarray) -> np.ndarray:
    """The SplitMix64 finaliser (Steele, Lea & Flood 2014): a bijective mixing of uint64 arrays."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def keyed_permutation(idx: np.ndarray, n: int, key) -> np.ndarray:
    """``pi(idx)`` for a pseudo-random permutation ``pi`` of ``range(n)`` chosen by ``key``.

    A balanced Feistel network on the smallest even number of bits that holds ``n - 1``
    (any round function gives a bijection), restricted to ``range(n)`` by cycle walking
    (Black & Rogaway 2002): values that land at or above ``n`` are permuted again.  The
    domain is below ``4 n``, so fewer than four passes are needed on average.
    """
    bits = max(2, int(n - 1).bit_length())
    bits += bits % 2
    half = np.uint64(bits // 2)
    mask = np.uint64((1 << (bits // 2)) - 1)
    keys = np.random.default_rng(key).integers(0, 2**63, size=_FEISTEL_ROUNDS, dtype=np.uint64)
    out = np.asarray(idx, dtype=np.uint64).copy()
    todo = np.ones(out.shape, dtype=bool)
    while todo.any():
        y = out[todo]
        left, right = y >> half, y & mask
        for k in keys:
            left, right = right, left ^ (_mix64(right ^ k) & mask)
        y = (left << half) | right
        out[todo] = y
        todo[todo] = y >= np.uint64(n)
    return out.astype(np.int64)


def _chunked_uniform(spec: Spec, start: int, stop: int, d: int, stream: int) -> np.ndarray:
    """Uniform numbers for members ``start .. stop-1``, drawn chunk by chunk from seeds
    ``(seed, stream, chunk)``, so that they do not depend on how the range is split."""
    out = np.empty((stop - start, d))
    for c in range(start // spec.chunk, (stop - 1) // spec.chunk + 1):
        block = np.random.default_rng([spec.seed, stream, c]).random((spec.chunk, d))
        lo, hi = max(start, c * spec.chunk), min(stop, (c + 1) * spec.chunk)
        out[lo - start : hi - start] = block[lo - c * spec.chunk : hi - c * spec.chunk]
    return out


def members_for(spec: Spec, unit: np.ndarray, offset: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Parameter columns from unit-cube points: ``(every parameter, the sampled ones)``.

    Every member is validated (:func:`runout.params.validate_columns`); an error names the
    member (``offset`` + its row) and its sampled values.
    """
    base = get_case(spec.case).scenario()
    fixed = {d.name: d.args["value"] for d in spec.dists if d.kind == "fixed"}
    base = base.replace(**fixed) if fixed else base
    sampled = {d.name: d.ppf(unit[:, j]) for j, d in enumerate(spec.sampled)}
    try:
        cols = validate_columns({**base.values, **sampled})
    except MemberParameterError as exc:
        i = exc.member
        raise ParameterError(f"ensemble member {offset + i} ({', '.join(f'{k}={v[i]:.6g}' for k, v in sampled.items())}): {exc.detail}") from None
    return cols, sampled


def run_chunk(spec: Spec, c: int) -> dict[str, np.ndarray]:
    """Chunk ``c`` of the ensemble: its inputs and every model's summary, as columns."""
    start, stop = c * spec.chunk, min(spec.n, (c + 1) * spec.chunk)
    cols, sampled = members_for(spec, unit_sample(spec, start, stop), offset=start)
    table: dict[str, np.ndarray] = {"member": np.arange(start, stop)}
    table.update(sampled)
    for model in spec.models:
        res = run_columns(cols, model, rtol=spec.rtol)
        label = MODELS[model].column_prefix  # gm, cm, vm
        for key in SUMMARY_COLUMNS:
            table[f"{label}_{key}"] = np.asarray(res[key])
    return table


# --------------------------------------------------------------------------------------
# running, writing, resuming
# --------------------------------------------------------------------------------------
class Progress:
    def __init__(self, total: int, done: int = 0, stream=sys.stderr):
        self.total, self.done, self.t0, self.stream, self.start_done = total, done, time.perf_counter(), stream, done

    def update(self, n: int):
        self.done += n
        el = time.perf_counter() - self.t0
        rate = (self.done - self.start_done) / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * self.done / self.total)
        if self.done == self.start_done:  # nothing run yet (or nothing left on a resume)
            tail = "all already computed" if self.done >= self.total else "starting"
        else:
            tail = f"{rate:,.0f}/s, {left:,.0f} s left"
        print(f"\r[{bar:30s}] {self.done}/{self.total} members, {tail}", end="", file=self.stream, flush=True)
        if self.done >= self.total:
            print(file=self.stream)


def _write_chunk(table: dict, path: FsPath):
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".tmp")
    pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), tmp)
    tmp.replace(path)  # atomic: a chunk file exists only when complete


def run_ensemble(spec: Spec, out="runout-ensemble", workers: int | None = None, scheduler: str | None = None, csv: bool = False, progress: bool = True, plots: bool = True) -> dict:
    """Run (or resume) the ensemble; write the member table, the summary and the plots."""
    root = FsPath(out) / spec.name
    chunks_dir = root / "chunks"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    (root / "spec.json").write_text(json.dumps(spec.raw, indent=2, sort_keys=True))
    todo = [c for c in range(spec.n_chunks) if not (chunks_dir / f"chunk_{c:06d}.parquet").exists()]
    already = spec.n - sum(min(spec.chunk, spec.n - c * spec.chunk) for c in todo)
    bar = Progress(spec.n, already) if progress else None
    if todo:
        if workers or scheduler:
            _run_dask(spec, todo, chunks_dir, bar, workers, scheduler)
        else:
            for c in todo:
                table = run_chunk(spec, c)
                _write_chunk(table, chunks_dir / f"chunk_{c:06d}.parquet")
                if bar:
                    bar.update(len(table["member"]))
    elif bar:
        bar.update(0)
    result = finalize(spec, root, csv=csv, plots=plots)
    if spec.sensitivity:
        result["sensitivity"] = sensitivity(spec, root)
    (root / "summary.json").write_text(json.dumps(result, indent=2, default=float))
    return result


def _run_chunk_on_worker(spec: Spec, c: int) -> dict[str, np.ndarray]:
    """:func:`run_chunk` on a Dask worker, its compiled loop on as many threads as the worker
    has (Numba would otherwise start one thread per core in every worker process)."""
    from dask.distributed import get_worker

    import numba

    try:
        n = get_worker().state.nthreads
    except (ValueError, AttributeError):  # not on a worker, or an older distributed
        n = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))
    return run_chunk(spec, c)


def _run_dask(spec, todo, chunks_dir, bar, workers, scheduler):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {client.submit(_run_chunk_on_worker, spec, c, retries=5, pure=False): c for c in todo}
        for fut in as_completed(futures):
            c = futures[fut]
            table = fut.result()
            _write_chunk(table, chunks_dir / f"chunk_{c:06d}.parquet")
            if bar:
                bar.update(len(table["member"]))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def read_table(root: FsPath, columns=None):
    import pyarrow.parquet as pq

    files = sorted((FsPath(root) / "chunks").glob("chunk_*.parquet"))
    import pyarrow as pa

    return pa.concat_tables([pq.read_table(f, columns=columns) for f in files])


def finalize(spec: Spec, root: FsPath, csv: bool = False, plots: bool = True) -> dict:
    """Summary statistics (P10/P50/P90), the combined table, CSV on request, plots."""
    import pyarrow.parquet as pq

    files = sorted((root / "chunks").glob("chunk_*.parquet"))
    writer = None
    for f in files:  # stream the chunks into one table, never all in memory at once
        t = pq.read_table(f)
        if writer is None:
            writer = pq.ParquetWriter(root / "members.parquet", t.schema)
        writer.write_table(t)
    if writer:
        writer.close()
    if csv:
        import pyarrow.csv as pcsv

        with pcsv.CSVWriter(root / "members.csv", pq.read_schema(root / "members.parquet")) as w:
            for f in files:
                w.write_table(pq.read_table(f))
    result = {"name": spec.name, "n": spec.n, "models": {}, "table": str(root / "members.parquet")}
    for model in spec.models:
        lab = MODELS[model].column_prefix
        cols = [f"{lab}_{k}" for k in ("front_beyond_toe_m", "stopped", "never_stops") + OUTPUTS]
        t = read_table(root, cols).to_pydict()
        stopped = np.asarray(t[f"{lab}_stopped"], bool)
        never = np.asarray(t[f"{lab}_never_stops"], bool)
        stats_m = {"stopped": int(stopped.sum()), "never_stops": int(never.sum()), "other_unfinished": int((~stopped & ~never).sum())}
        for key in OUTPUTS + ("front_beyond_toe_m",):
            vals = np.asarray(t[f"{lab}_{key}"], float)[stopped]
            stats_m[key] = {f"P{q}": float(np.percentile(vals, q)) for q in (10, 50, 90)} if vals.size else None
        result["models"][MODELS[model].label] = stats_m
        if plots:
            _plots(spec, root, lab, MODELS[model].label, t, stopped, never)
    return result


def exceedance(front: np.ndarray, stopped: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``P[front beyond x]``: a member that never stops counts as beyond every ``x``."""
    f = np.where(stopped, front, np.inf)
    return (f[None, :] > x[:, None]).mean(axis=1)


def _plots(spec, root, lab, label, t, stopped, never):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    front = np.asarray(t[f"{lab}_front_beyond_toe_m"], float)
    xs = np.linspace(min(0.0, np.nanmin(front)), np.nanmax(front) * 1.05 + 1.0, 400)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    ax.plot(xs, exceedance(front, stopped, xs))
    ax.set_xlabel("distance of the front beyond the toe x [m]"), ax.set_ylabel("P[front beyond x] [-]")
    ax.set_title(f"{label}: exceedance probability of the front, {spec.n} members ({int(never.sum())} never stop)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout(), fig.savefig(root / f"exceedance_{lab}.png", dpi=100), plt.close(fig)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, key, xl in zip(axes, OUTPUTS, ("centroid travel [m]", "maximum speed [m/s]", "duration [s]")):
        ax.hist(np.asarray(t[f"{lab}_{key}"], float)[stopped], bins=50)
        ax.set_xlabel(xl), ax.set_ylabel("members"), ax.grid(alpha=0.3)
    fig.suptitle(f"{label}: members at rest", fontsize=10)
    fig.tight_layout(), fig.savefig(root / f"histograms_{lab}.png", dpi=100), plt.close(fig)
    names = [d.name for d in spec.sampled]
    if names:
        inp = read_table(root, names).to_pydict()
        fig, axes = plt.subplots(1, len(names), figsize=(4.5 * len(names), 4), squeeze=False)
        travel = np.asarray(t[f"{lab}_travel_m"], float)
        sel = np.flatnonzero(stopped)[:20000]
        for ax, nm in zip(axes[0], names):
            ax.plot(np.asarray(inp[nm])[sel], travel[sel], ".", ms=2, alpha=0.4)
            ax.set_xlabel(f"{nm} [{SPECS[nm].unit}]"), ax.set_ylabel("centroid travel [m]"), ax.grid(alpha=0.3)
        fig.tight_layout(), fig.savefig(root / f"travel_vs_inputs_{lab}.png", dpi=100), plt.close(fig)


# --------------------------------------------------------------------------------------
# sensitivity (SALib)
# --------------------------------------------------------------------------------------
def sensitivity(spec: Spec, root: FsPath) -> dict:
    """Sobol indices (first order and total, with 95% confidence) or Morris screening of
    travel, vmax and duration, on the SALib design mapped through the input distributions."""
    from SALib.analyze import morris as morris_a
    from SALib.analyze import sobol as sobol_a
    from SALib.sample import morris as morris_s
    from SALib.sample import sobol as sobol_s

    dists = spec.sampled
    if len(dists) < 2:
        raise ParameterError("sensitivity needs at least two sampled parameters")
    problem = {"num_vars": len(dists), "names": [d.name for d in dists], "bounds": [[0.0, 1.0]] * len(dists)}
    method, n = spec.sensitivity["method"], spec.sensitivity.get("n", 256)
    if method == "sobol":
        U = sobol_s.sample(problem, n, calc_second_order=False, seed=spec.seed)
    else:
        U = morris_s.sample(problem, n, num_levels=4, seed=spec.seed)
    U = np.clip(U, 0.0, 1.0 - 1e-12)
    cols, _ = members_for(spec, U)
    out = {"method": method, "n_runs": int(U.shape[0])}
    for model in spec.models:
        res = run_columns(cols, model, rtol=spec.rtol)
        label = MODELS[model].label
        unfinished = int(np.sum(~res["stopped"]))
        if unfinished:
            out[label] = {"error": f"{unfinished} of {U.shape[0]} members did not come to rest; indices need every member to stop"}
            continue
        out[label] = {}
        for key in OUTPUTS:
            Y = np.asarray(res[key], dtype=float)
            if method == "sobol":
                Si = sobol_a.analyze(problem, Y, calc_second_order=False, seed=spec.seed)
                out[label][key] = {nm: {"S1": float(Si["S1"][j]), "S1_conf": float(Si["S1_conf"][j]), "ST": float(Si["ST"][j]), "ST_conf": float(Si["ST_conf"][j])} for j, nm in enumerate(problem["names"])}
            else:
                Si = morris_a.analyze(problem, U, Y, num_levels=4, seed=spec.seed)
                out[label][key] = {nm: {"mu_star": float(Si["mu_star"][j]), "mu_star_conf": float(Si["mu_star_conf"][j]), "sigma": float(Si["sigma"][j])} for j, nm in enumerate(problem["names"])}
    (root / f"sensitivity_{method}.json").write_text(json.dumps(out, indent=2))
    return out
