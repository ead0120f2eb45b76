"""The member table combined, P10/P50/P90 of every output, the exceedance curve."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from .. import io
from ..rheology import REGISTRY as MODELS
from .spec import OUTPUTS, Spec


def finalize(spec: Spec, root: FsPath, csv: bool = False, plots: bool = True) -> dict:
    """Summary statistics (P10/P50/P90), the combined table, CSV on request, plots."""
    io.combine_chunks(root, root / "members.parquet", root / "members.csv" if csv else None, rows=spec.n)
    result = {"name": spec.name, "n": spec.n, "models": {}, "table": str(root / "members.parquet")}
    for model in spec.models:
        lab = MODELS[model].column_prefix
        cols = [f"{lab}_{k}" for k in ("front_beyond_toe_m", "stopped", "never_stops") + OUTPUTS]
        t = io.read_chunks(root, cols).to_pydict()
        stopped = np.asarray(t[f"{lab}_stopped"], bool)
        never = np.asarray(t[f"{lab}_never_stops"], bool)
        stats_m = {"stopped": int(stopped.sum()), "never_stops": int(never.sum()), "other_unfinished": int((~stopped & ~never).sum())}
        for key in OUTPUTS + ("front_beyond_toe_m",):
            vals = np.asarray(t[f"{lab}_{key}"], float)[stopped]
            stats_m[key] = {f"P{q}": float(np.percentile(vals, q)) for q in (10, 50, 90)} if vals.size else None
        result["models"][MODELS[model].label] = stats_m
        if plots:
            from ..plots import plot_ensemble

            names = [d.name for d in spec.sampled if d.kind != "posterior"] + (spec.posterior.fit if spec.posterior is not None else [])
            inputs = io.read_chunks(root, names).to_pydict() if names else {}
            plot_ensemble(root, lab, MODELS[model].label, spec.n, t, stopped, never, inputs)
    return result


def exceedance(front: np.ndarray, stopped: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``P[front beyond x]``: a member that never stops counts as beyond every ``x``."""
    f = np.where(stopped, front, np.inf)
    return (f[None, :] > x[:, None]).mean(axis=1)
