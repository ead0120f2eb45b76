"""A hazard map whose members are depth-averaged flows (``runout map CASE --solver flow``).

Each member is one :func:`runout.flow.case.flow_case` on the case's DEM from its whole
release raster, with the member's materials drawn as the routed map draws them
(:meth:`runout.maps.MapRun.draw`: the case's values, ``--set``, a posterior or a spec).  A
cell counts as reached by a member where its ``h_max >= [map] h_min`` (default 1 m,
:data:`runout.flow.case.H_REACH`), and as covered by its deposit where its final thickness
is; over the members that reach a cell, the map keeps histograms of the largest speed along
the bed ``v_max`` [m/s], the impact pressure ``rho_b v_max^2`` [Pa] and the first time
``h >= h_min`` [s] (:mod:`runout.maps.bins`).  The chunks, their files, resume, workers,
Dask, the memory estimate and the outputs are the routed map's (:func:`runout.maps.run_map`).
"""

from __future__ import annotations

import dataclasses

import sys

import numpy as np

from ..flow.case import BYTES_PER_CELL, OUTPUTS, TEXT_OUTPUTS
from ..params import ParameterError
from . import HIST_DTYPE, MapRun
from .bins import ARRIVAL, PRESSURE, SPEED

#: the member rows of a flow map: the flow's summary quantities (runout.flow.case.OUTPUTS) that are numbers
ROWS = tuple(k for k in OUTPUTS if k not in TEXT_OUTPUTS)


class FlowMapRun(MapRun):
    """A flow map request, checked before anything runs (every refusal names the fault).

    Parameters
    ----------
    case : str
        A DEM case with a release raster (a case file with ``kind = "dem"``, or a built-in
        DEM case); its ``[map]`` table gives the :class:`runout.maps.MapSettings` (``h_min``,
        ``t_end``, ``chunk``, ``levels``).
    model : str, optional
        A name of the rheology registry.
    n : int, optional
        Members [-], in [1, 1e7].
    seed : int, optional
        Seed of the members' draws.
    paths : None
        Not taken: every member starts from the case's release raster (a routed map's
        ``--paths`` is refused with one line).
    posterior, spec, overrides :
        The materials, as :class:`runout.maps.MapRun` takes them.
    threads : int, optional
        Numba threads of each flow in this process (:func:`runout.flow.solver.run`; the
        map's worker processes run one each).
    between_site, tau : None
        Refused when given: a flow map carries no observation error, so neither the
        between-site term of the routed map's predictive (:class:`runout.maps.MapRun`).

    Raises
    ------
    runout.params.ParameterError
        ``--paths`` given, a case without a release raster, a rheology the flow cannot take
        (:func:`runout.flow.basal.basal_law` on the case's materials), and every refusal of
        :class:`runout.maps.MapRun`.
    """

    SOLVER = "flow"
    QUANTITIES = (SPEED, PRESSURE, ARRIVAL)
    MEANINGS = {"p_reach": "fraction of members whose flow had h_max >= h_min in the cell",
                "p_deposit": "fraction of members whose deposit (the flow at rest, and what its deposition law left along the path) is at least h_min thick in the cell",
                "speed": "the flow's largest speed along the bed in the cell", "pressure": "the flow's largest impact pressure rho_b v^2 in the cell",
                "arrival": "the time the flow first reached h_min in the cell"}
    SETTINGS = ("chunk", "levels", "h_min", "t_end")  # the [map] settings a flow map reads (map.json)
    DEFAULTS = {"chunk": 1}  # a flow takes seconds: each member is a chunk of its own, resumed and shown as it ends
    WORKER_BYTES_PER_CELL = BYTES_PER_CELL + 8 * 6  # the solver's arrays, and the member's rasters turned north-up

    def __init__(self, case: str, model: str = "general", n: int = 200, seed: int = 0, paths=None, posterior=None, spec=None,
                 overrides: dict | None = None, threads: int | None = None, between_site=None, tau=None):
        from ..flow import basal
        from ..flow.solver import check_threads

        if paths is not None:
            raise ParameterError(f"--paths {paths} is for --solver routed: the members of a flow map all start from the case's release raster")
        if between_site is not None or tau is not None:
            raise ParameterError("--tau and --no-between-site are for --solver routed: a flow map's members are depth-averaged flows, "
                                 "with no one front to move by an observation error (docs/maps.md)")
        self.paths = None
        self.threads = threads if threads is None else check_threads(threads)  # refused here, not as every member failing
        self._setup(case, model, n, seed, posterior, spec, overrides)
        if self.release is None:
            raise ParameterError(f"runout map --solver flow needs the case's release raster ([path] release = a thickness raster); {self.case!r} has none")
        # an erodible_depth raster: every member's flow entrains from it at the member's E_s (runout.flow.mass)
        basal.basal_law(model, self.scenario.params, self.dem.dx * self.dem.dy)  # a rheology the flow cannot take: refused here, not per member
        if self.erodible is not None:  # a raster without a rate: refused here in one line (exit 2), not as every member failing
            from ..flow.case import mass_law

            mass_law(self._params(self.draw(0)[1], 0).si(), self.erodible.values, self.dem.values.shape)

    @property
    def name(self) -> str:
        """Hash of everything that decides the result, the flow solver's source files too.

        The routed map's (:attr:`MapRun.name`: the case's files, the materials, the
        settings) and the files of :mod:`runout.flow`, so that a changed solver computes
        its chunks afresh instead of resuming old ones.
        """
        import hashlib
        from pathlib import Path

        from .. import flow

        digest = hashlib.sha256(MapRun.name.fget(self).encode())
        for f in sorted(Path(flow.__file__).parent.glob("*.py")):
            digest.update(f.read_bytes())
        return digest.hexdigest()[:12]

    @property
    def label(self) -> str:
        """What the members are, for the figure's title and the provenance: flows, and their settings."""
        return f"as flows (h_min {self.settings.h_min:g} m, t_end {self.settings.t_end:g} s)"

    def takes_rate(self) -> tuple[bool, str]:
        """Whether the members' flows take the rate ``E_s`` (an erodible raster), and why not.

        Returns
        -------
        tuple
            ``(taken, why)`` (:meth:`runout.maps.MapRun.rate_note`).
        """
        return self.erodible is not None, "the case has no erodible_depth or erodible_dod raster"

    #: a member that runs longer than this [s of wall time] shows its own progress (simulated time
    #: against ``[map] t_end``) on stderr, beside the map's bar of members
    LONG_MEMBER_S = 30.0
    member_progress = False

    def say_compiling(self, enabled: bool) -> None:
        """Nothing to compile (the flow's kernels are cached on disk); remembers whether progress is shown.

        :func:`runout.maps.run_map` calls it before the chunks run: with ``enabled``, a member
        longer than :attr:`LONG_MEMBER_S` shows its own progress (:meth:`member`).

        Parameters
        ----------
        enabled : bool
            Whether the map shows its progress.
        """
        self.member_progress = bool(enabled)
        note = self.no_spread()
        if enabled and note:
            print(f"note: {note}", file=sys.stderr, flush=True)

    def no_spread(self) -> str | None:
        """A note when every member would be the same flow, else None.

        A flow is deterministic: with no posterior and no sampled parameter (the case's own
        materials, or only ``--set`` values), the members differ in nothing, so ``p_reach``
        is 0 or 1 and the map is one flow run ``n`` times.

        Returns
        -------
        str or None
            The note, naming the way to give the materials a spread.
        """
        if self.spec.posterior is not None or self.spec.sampled:
            return None
        return (f"the materials have no spread (no --posterior, no distribution in a --spec): the {self.n} members are one "
                "flow run again and again, and p_reach is 0 or 1; give --posterior DIR or --spec SPEC.toml for a hazard map")

    def failed(self, rows: dict) -> np.ndarray:
        """Which members failed: their flow raised or gave a non-finite ``h_max`` (end code FAILED).

        Parameters
        ----------
        rows : dict
            The member rows of :meth:`run_chunk`.

        Returns
        -------
        numpy.ndarray of bool
            Per member.
        """
        from .. import outcome

        return rows["end_code"] == outcome.FAILED

    def member(self, cols: dict, i: int):
        """The flow of member ``i`` of a chunk's columns (:func:`runout.flow.case.flow_case`).

        Parameters
        ----------
        cols : dict
            The chunk's columns (:meth:`draw`).
        i : int
            The member's row in them.

        Returns
        -------
        runout.flow.case.FlowRun
            The flow, with ``arrival`` at ``[map] h_min``.
        """
        from ..flow.case import flow_case

        scenario = dataclasses.replace(self.scenario, params=self._params(cols, i))
        ids = getattr(self, "_chunk_ids", None)  # the members' numbers of the chunk that run_chunk runs
        label = f"member {int(ids[i])}" if ids is not None and i < len(ids) else f"member {i} of its chunk"
        progress = _MemberProgress(label, self.LONG_MEMBER_S) if self.member_progress else None
        return flow_case(scenario, self.model, None, self.settings.t_end, threads=self.threads, h_arrival=self.settings.h_min,
                         progress=progress)

    @staticmethod
    def _params(cols: dict, i: int):
        """The parameters (:class:`runout.params.Params`) of member ``i`` of a chunk's columns (:meth:`draw`)."""
        from ..params import member_params

        return member_params({k: np.atleast_1d(v[i] if np.ndim(v) else v) for k, v in cols.items()}, 0)

    def run_chunk(self, c: int) -> dict:
        """Chunk ``c``: its members' flows counted on the grid, and a row per member.

        Parameters
        ----------
        c : int
            The chunk's number [-] (members ``c * chunk`` to the next chunk's first).

        Returns
        -------
        dict
            ``reach`` and ``deposit``: members per cell of the DEM (north-up) whose ``h_max``,
            and whose final thickness with what the deposition law left there
            (:mod:`runout.flow.mass`), is at least ``h_min`` [-]; ``cells``: the flat indices
            of the cells reached, with their histograms ``hist_v`` (``v_max`` [m/s]),
            ``hist_p`` (``rho_b v_max^2`` [Pa]) and ``hist_t`` (arrival [s]); ``rows``: per
            member ``member``, ``end_code`` (held at the start where no cell moved, rest, t_max
            or failed) and :data:`ROWS`; ``why``:
            why a member failed, by member; ``sample``: none (a flow has no path).
        """
        from .. import outcome
        from .route import bins_of

        m_ids, cols, _ = self.draw(c)
        self._chunk_ids = m_ids
        shape = self.dem.values.shape
        h_min = self.settings.h_min
        reach, deposit = np.zeros(shape, np.int32), np.zeros(shape, np.int32)
        rows = {"member": m_ids, "end_code": np.full(m_ids.size, -1, np.int64), **{k: np.full(m_ids.size, np.nan) for k in ROWS}}
        why, hits = {}, []
        for i, m in enumerate(m_ids):
            try:
                run = self.member(cols, i)
            except (ParameterError, ArithmeticError, ValueError) as exc:  # counted (end code FAILED, its reason in map.json), not dropped
                run, why[int(m)] = None, f"{type(exc).__name__}: {exc}".splitlines()[0]
            if run is not None:
                r = run.result
                h_max, h_end, v_max, arrival = (np.asarray(a)[::-1] for a in (r.h_max, r.h, r.v_max, r.arrival))  # north-up, as the DEM
                if r.deposited is not None:  # the deposition law's material left along the path is deposit too (normal to the bed)
                    h_end = h_end + (run.cos * r.deposited)[::-1]
                if not (np.isfinite(h_max).all() and np.isfinite(v_max).all()):
                    run, why[int(m)] = None, "its thickness or speed became non-finite"
            if run is None:
                rows["end_code"][i] = outcome.FAILED
                continue
            rows["end_code"][i] = outcome.START_HELD if not run.moved else outcome.REST if run.summary["stopped"] else outcome.T_MAX
            for k in ROWS:
                rows[k][i] = np.nan if run.summary[k] is None else float(run.summary[k])  # None: not measurable (runout.flow.case)
            hit = np.flatnonzero(h_max.reshape(-1) >= h_min)
            reach.reshape(-1)[hit] += 1
            deposit += h_end >= h_min
            v = v_max.reshape(-1)[hit]
            hits.append((hit, {SPEED.key: v, PRESSURE.key: run.rho * v * v, ARRIVAL.key: arrival.reshape(-1)[hit]}))
        cells = np.flatnonzero(reach.reshape(-1) > 0)
        res = {"reach": reach, "deposit": deposit, "cells": cells, "rows": rows, "why": why, "sample": []}
        row_of = np.full(reach.size, -1, np.int64)
        row_of[cells] = np.arange(cells.size)
        for q in self.QUANTITIES:
            hist = np.zeros((cells.size, q.bins), HIST_DTYPE)  # a bin counts at most the chunk's members
            for hit, values in hits:
                k = bins_of(values[q.key], q.edges)
                np.add.at(hist, (row_of[hit[k >= 0]], k[k >= 0]), 1)  # a cell reached between two arrival checks has no arrival time
            res[f"hist_{q.key}"] = hist
        return res

    def outputs(self, out, rows: dict, why: dict, sample: list, failed: np.ndarray, crs) -> tuple:
        """The flow map's entries and notes of map.json (no files of its own: a flow has no path).

        Parameters
        ----------
        out : Path
            The map's folder.
        rows, why, sample :
            As :meth:`run_chunk` gives them, over every chunk.
        failed : numpy.ndarray of bool
            The members that failed (:meth:`failed`).
        crs : str or None
            The DEM's CRS as WKT (unused).

        Returns
        -------
        tuple
            ``([], entries, notes)``.
        """
        from .. import outcome
        from .outputs import held_at_start

        ok = (rows["end_code"] >= 0) & ~failed
        codes = rows["end_code"][ok]
        moving = int(np.sum(codes == outcome.T_MAX))
        left = int(np.sum(rows["outflow_m3"][ok] > 0))
        notes = [n for n in (self.no_spread(),) if n]
        held, note = held_at_start(codes, "the release raster", f"runout flow {self.case} --model {self.model}")
        notes += note
        if moving:
            notes.append(f"{moving} members were still moving at t_end = {self.settings.t_end:g} s: p_reach beyond their fronts "
                         "is a lower bound (raise [map] t_end)")
        if left:
            notes.append(f"{left} members lost mass over the grid's edge (outflow): p_reach near the edge is a lower bound")
        if failed.any():
            notes.append(f"{int(failed.sum())} members failed (their reasons are in map.json 'failed_why'): they reached no cell "
                         "and are not counted in the fractions")
        spread = {k: [float(v) for v in np.percentile(rows[k][ok], [10, 50, 90])] if ok.any() else None
                  for k in ("reach_m", "com_travel_m", "com_azimuth_deg", "area_reached_m2", "v_max_m_s", "duration_s")}
        changed = [k for k in ("entrained_m3", "deposited_m3") if ok.any() and np.any(rows[k][ok] > 0)]  # the mass law acted (runout.flow.mass)
        spread.update({k: [float(v) for v in np.percentile(rows[k][ok], [10, 50, 90])] for k in changed})
        entries = {"stopped": int(np.sum(np.isin(codes, outcome.REST_CODES))), "not_started": held, "still_moving": moving, "lost_over_edge": left,
                   "failed_why": {str(k): v for k, v in sorted(why.items())[:50]},
                   "members_p10_p50_p90": spread,
                   "settings": {k: getattr(self.settings, k) for k in self.SETTINGS},
                   "materials": self.spec_raw}
        return [], entries, notes


class _MemberProgress:
    """A flow's ``progress(t, t_end)`` that shows nothing for the first ``after`` seconds of
    wall time, then a :class:`runout.progress.Progress` bar of the simulated time (per mille
    of ``t_end``) labelled with the member."""

    def __init__(self, label: str, after: float):
        import time

        self.label, self.after, self.t0, self.bar, self.done = label, after, time.perf_counter(), None, 0

    def __call__(self, t: float, t_end: float) -> None:
        import sys
        import time

        from ..progress import Progress

        if self.bar is None:
            if time.perf_counter() - self.t0 < self.after:
                return
            self.bar = Progress(1000, stream=sys.stderr, unit=f"per mille of {self.label}'s t_end", min_interval=1.0)
        done = min(int(1000 * t / t_end), 1000)
        if done > self.done:
            self.bar.update(done - self.done)
            self.done = done
