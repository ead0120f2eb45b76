"""Running an ensemble: chunks in this process or on Dask workers, progress, resume."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path as FsPath

import numpy as np

from .. import io
from ..batch import run_columns
from ..rheology import REGISTRY as MODELS
from .sampling import members_for, unit_sample
from .sensitivity import sensitivity
from .spec import SUMMARY_COLUMNS, Spec
from .statistics import finalize


def run_chunk(spec: Spec, c: int) -> dict[str, np.ndarray]:
    """Chunk ``c`` of the ensemble: its inputs and every model's summary, as columns."""
    start, stop = c * spec.chunk, min(spec.n, (c + 1) * spec.chunk)
    cols, sampled = members_for(spec, unit_sample(spec, start, stop), offset=start)
    table: dict[str, np.ndarray] = {"member": np.arange(start, stop)}
    table.update(sampled)
    for model in spec.models:
        res = run_columns(cols, model, rtol=spec.rtol, path=spec.shared_path())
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
                io.write_chunk(table, chunks_dir / f"chunk_{c:06d}.parquet")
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
    import numba
    from dask.distributed import get_worker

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
            io.write_chunk(table, chunks_dir / f"chunk_{c:06d}.parquet")
            if bar:
                bar.update(len(table["member"]))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
