"""What a back-analysis writes, and reading it back for ``runout predict``.

A back-analysis folder holds ``posterior.parquet`` (the kept samples: fitted parameters,
``sigma``, walker, step, log posterior), ``posterior.json`` (settings, diagnostics, the
ArviZ summary, the events' predictions), ``predictions.csv``, ``corner.png`` and
``observed_vs_predicted.png``.
"""

from __future__ import annotations

import csv
from pathlib import Path as FsPath

import numpy as np

from ..distributions import SAMPLES, SETTINGS
from ..io import json_text
from .backanalysis import Posterior


def write_posterior(out: FsPath, post: Posterior, summary: dict, events: list[dict]) -> list[FsPath]:
    """Write a back-analysis: samples (Parquet), settings and summary (JSON), predictions (CSV).

    Parameters
    ----------
    out : path
        The folder (created if needed).
    post : Posterior
        The samples.
    summary : dict
        The ArviZ summary (:func:`runout.inference.backanalysis.arviz_summary`).
    events : list of dict
        One row per event for ``predictions.csv`` (and the JSON).

    Returns
    -------
    list of pathlib.Path
        ``posterior.parquet``, ``posterior.json`` and ``predictions.csv``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    steps, walkers, _ = post.chain.shape
    table = {n: post.samples[:, j] for j, n in enumerate(post.names)}
    table["walker"] = np.tile(np.arange(walkers), steps)
    table["step"] = np.repeat(np.arange(steps) + post.settings["burn"], walkers)
    table["log_prob"] = post.log_prob.reshape(-1)
    tmp = out / (SAMPLES + ".tmp")
    pq.write_table(pa.table(table), tmp)
    tmp.replace(out / SAMPLES)
    doc = {"names": post.names, "settings": post.settings, "diagnostics": post.diagnostics, "summary": summary, "events": events}
    (out / SETTINGS).write_text(json_text(doc, indent=2))  # strict JSON: a NaN (autocorr_steps of a short chain) is null
    with open(out / "predictions.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(events[0]))
        w.writeheader()
        w.writerows(events)
    return [out / SAMPLES, out / SETTINGS, out / "predictions.csv"]


def load_posterior(folder) -> Posterior:
    """A :class:`~runout.inference.backanalysis.Posterior` from a back-analysis folder.

    Read by :meth:`runout.distributions.Samples.read`, the one reader of posterior samples.

    Parameters
    ----------
    folder : path
        A folder written by ``runout backanalyze --out``.

    Returns
    -------
    Posterior
        The samples, settings and diagnostics.

    Raises
    ------
    runout.params.ParameterError
        Not a back-analysis folder, unreadable files, or incomplete or non-finite samples
        (the message names the folder).
    """
    return Posterior.read(folder)
