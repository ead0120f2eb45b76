"""Hazard maps: the probability that a runout reaches each cell of a DEM (``runout map``).

Each member of a map is one block on one path (docs/maps.md):

1. its start is drawn in the release area, weighted by thickness (a uniform point in the
   drawn cell), or is the case's start when the case has no release raster;
2. its plan path is routed from there (:func:`runout.maps.route.route`: Holmgren's
   multiple-flow-direction weights with a persistence term, seeded), or is the case's
   own steepest-descent path (``--paths steepest``);
3. behind the start, the path goes on straight up-slope for half the block and two cells,
   so the block's rear lies on terrain; the path is then smoothed and resampled as a DEM
   case's is (:func:`runout.terrain.transect`);
4. the block (the case's ``l``, ``H``, ``Omega``) moves along it through
   :func:`runout.batch.run_columns` with the member's materials: every rheology, pore
   pressure and the centripetal load as in ``runout run``;
5. its footprint is its plan rectangle (``l`` along the path, ``Omega / l`` across) swept
   from the rearmost to the furthest position it reached; its deposit is the rectangle
   at rest (:func:`runout.maps.route.stamp`).

The rasters count members per cell, chunk by chunk: a chunk's counts are written to the
output folder as they are done, so a killed run resumes, and memory holds one chunk.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path as FsPath

import numpy as np

from ..flow.case import H_REACH, T_END
from ..params import ParameterError
from .bins import ARRIVAL, SPEED

MAP_FORMAT = 4  # the chunk files' layout; part of the map's name (4: histograms of the reached cells only, checksummed)
HIST_DTYPE = np.uint16  # a chunk's histogram bins: at most its members (MapSettings.BOUNDS["chunk"] < 2**16)


@dataclass(frozen=True)
class MapSettings:
    """The ``[map]`` table of a case file (defaults here, each documented in docs/maps.md).

    Parameters
    ----------
    exponent : float, optional
        Holmgren's exponent ``x`` of ``tan(beta)^x`` [-] (1: divergent; large: steepest
        descent), in ``BOUNDS["exponent"]``.
    persistence : float, optional
        Weight ``p`` of the direction of travel in ``max(0, 1 + p cos(gamma))`` [-].
    chunk : int, optional
        Members per chunk [-] (held in memory at once; one file each).
    sample_paths : int, optional
        Member paths written to ``paths.gpkg`` [-].
    levels : tuple of float, optional
        The ``p_reach`` levels [-] of ``zones.gpkg``, each in (0, 1].
    max_points : int, optional
        Longest routed walk [points].
    h_min : float, optional
        A flow map's thickness at which a cell counts as reached, ``h_max >= h_min`` [m]
        (default :data:`runout.flow.case.H_REACH`), in ``(0, BOUNDS["h_min"][1]]``.
    t_end : float, optional
        A flow map's longest simulated time of a member [s] (default ``runout flow``'s,
        :data:`runout.flow.case.T_END`), in ``(0, BOUNDS["t_end"][1]]``.

    References
    ----------
    .. [1] P. Holmgren (1994), Multiple flow direction algorithms for runoff modelling in
       grid based elevation models: an empirical evaluation, Hydrological Processes 8,
       327-334 (the exponent).
    """

    exponent: float = 4.0  # Holmgren's exponent x of tan(beta)^x (1: divergent; large: steepest descent)
    persistence: float = 1.0  # weight of the direction of travel, p in max(0, 1 + p cos(gamma))
    chunk: int = 1000  # members per chunk (held in memory at once; one file each)
    sample_paths: int = 200  # member paths written to paths.gpkg
    levels: tuple = (0.1, 0.5, 0.9)  # the p_reach levels of zones.gpkg
    max_points: int = 20000  # longest routed walk [points]
    h_min: float = H_REACH  # a flow map: a cell is reached where h_max >= h_min [m]
    t_end: float = T_END  # a flow map: the longest simulated time of a member [s]

    BOUNDS = {"exponent": (0.0, 50.0), "persistence": (0.0, 10.0), "chunk": (1, 20000), "sample_paths": (0, 10000), "max_points": (10, 10**6),
              "h_min": (0.0, 1000.0), "t_end": (0.0, 86400.0)}
    OPEN_BELOW = ("h_min", "t_end")  # their lower bound is excluded: a value must be above it

    @classmethod
    def from_table(cls, table: dict | None, where: str) -> "MapSettings":
        """The settings of a case file's ``[map]`` table, each key checked.

        Parameters
        ----------
        table : dict or None
            The ``[map]`` table (None or empty: the defaults).
        where : str
            What the table came from (the case), for the messages.

        Returns
        -------
        MapSettings
            The settings; a key the table lacks keeps its default.

        Raises
        ------
        runout.params.ParameterError
            An unknown key, ``levels`` not a non-empty list of probabilities in (0, 1], or
            a value that is not a number (an integer for ``chunk``, ``sample_paths``,
            ``max_points``) in its range of :attr:`BOUNDS` (above the lower bound for
            :attr:`OPEN_BELOW`).
        """
        table = dict(table or {})
        known = {f for f in cls.__dataclass_fields__}
        for k in table:
            if k not in known:
                raise ParameterError(f"{where} [map]: unknown key {k!r}; a [map] table takes {', '.join(sorted(known))}")
        out = {}
        for k, v in table.items():
            if k == "levels":
                if not (isinstance(v, list) and v and all(isinstance(q, (int, float)) and not isinstance(q, bool) and 0 < q <= 1 for q in v)):
                    raise ParameterError(f"{where} [map]: levels must be a list of probabilities in (0, 1]; got {v!r}")
                out[k] = tuple(sorted(float(q) for q in v))
                continue
            lo, hi = cls.BOUNDS[k]
            integer = isinstance(getattr(cls, k), int)
            above = k in cls.OPEN_BELOW
            ok = not isinstance(v, bool) and isinstance(v, int if integer else (int, float)) and (lo < v if above else lo <= v) and v <= hi
            if not ok:
                raise ParameterError(f"{where} [map]: {k} must be {'an integer' if integer else 'a number'} in {'(' if above else '['}{lo:g}, {hi:g}]; got {v!r}")
            out[k] = int(v) if integer else float(v)
        return cls(**out)


def _case_table(case: str) -> dict | None:
    """The ``[map]`` table of a case file (None for a built-in case)."""
    if not str(case).endswith(".toml"):
        return None
    from ..io import read_toml

    return read_toml(FsPath(case), "case file").get("map")


@dataclass
class _Member:
    profile: object
    E: np.ndarray
    N: np.ndarray
    route_end: int
    zones: tuple = ()  # its erodible zones (runout.entrainment), from the case's erodible-depth raster along its path


class MapRun:
    """A map request, checked before anything runs (every refusal names the fault).

    Parameters
    ----------
    case : str
        A DEM case: a case file with ``kind = "dem"`` or a built-in DEM case; its ``[map]``
        table gives the :class:`MapSettings`.
    model : str, optional
        A name of the rheology registry.
    n : int, optional
        Members [-], in [1, 1e7].
    seed : int, optional
        Seed of the members' draws and routes.
    paths : {"routed", "steepest"}, optional
        Each member's path routed from its start (:func:`runout.maps.route.route`), or
        the case's own steepest-descent path for every member.
    posterior : str or pathlib.Path, optional
        A back-analysis's posterior whose draws give the materials (fitted with ``model``);
        not with ``spec``.
    spec : str or pathlib.Path, optional
        An ensemble spec file whose ``[params]``, ``sampling``, ``rtol`` and ``posterior``
        give the materials; not with ``posterior``.
    overrides : dict, optional
        The ``--set`` values, fixed for every member (user units, as in
        :data:`runout.params.PARAMETERS`).
    between_site : bool, optional
        With a posterior: the map is a posterior predictive, each member's runout carrying
        the observation error ``sigma`` and the between-site term ``tau`` of a new site
        (:func:`runout.inference.backanalysis.predictive_errors`); False: ``sigma`` only.
    tau : float, optional
        The between-site term, given [log10 units] (default: drawn from its prior).
    """

    SOLVER = "routed"  # runout map --solver
    QUANTITIES = (SPEED, ARRIVAL)  # the histograms of each cell (runout.maps.bins) and their percentile rasters
    MEANINGS = {"p_reach": "fraction of members whose block covered the cell", "p_deposit": "fraction of members whose block at rest covers the cell",
                "speed": "the block's speed when its front reached it", "arrival": "the time its front first reached it"}
    DEFAULTS: dict = {}  # [map] defaults of this solver that differ from MapSettings'
    WORKER_BYTES_PER_CELL = 0  # what a worker's solver holds per cell of the DEM beyond the map's own arrays [bytes] (memory_estimate)

    def __init__(self, case: str, model: str = "general", n: int = 1000, seed: int = 0, paths: str = "routed", posterior=None, spec=None,
                 overrides: dict | None = None, between_site: bool = True, tau: float | None = None):
        if paths not in ("routed", "steepest"):
            raise ParameterError(f"--paths must be routed or steepest; got {paths!r}")
        self.paths = paths
        self._setup(case, model, n, seed, posterior, spec, overrides)
        self.check_block(self.scenario.values["l"], self.scenario.values["Omega"])
        self._predictive(between_site, tau)

    def _predictive(self, between_site: bool, tau: float | None) -> None:
        """With a posterior, the predictive's between-site term (``self.between_site``) and the
        samples with their error model (``self.posterior``; the spec's are the parameters')."""
        self.between_site = self.posterior = None
        if self.spec.posterior is None:
            if tau is not None or not between_site:
                raise ParameterError("--tau and --no-between-site apply to a map from a posterior (--posterior, or a --spec with one)")
            return
        from ..inference.backanalysis import NEW_SITE, BetweenSite
        from ..inference.outputs import load_posterior

        self.between_site = (NEW_SITE if tau is None else BetweenSite(tau)) if between_site else None
        self.posterior = load_posterior(self.spec_raw["posterior"])

    def _setup(self, case, model, n, seed, posterior, spec, overrides) -> None:
        """What every solver's map checks and holds: the case, its DEM, release and
        settings, and the members' materials (:meth:`_materials`)."""
        from .. import rheology, terrain
        from ..cases import resolve
        from ..paths import dem_cut_of

        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10**7:
            raise ParameterError(f"--n must be an integer in [1, 1e7]; got {n!r}")
        if posterior is not None and spec is not None:
            raise ParameterError("give --posterior or --spec, not both")
        rheology.get(model)
        self.case, self.model, self.n, self.seed = str(case), model, n, seed
        self.overrides = dict(overrides or {})
        self.scenario = resolve(self.case, overrides or None)
        rheology.refuse_unread([model], self.overrides, self.scenario.params.values)  # as runout run: a --set the model does not read changes nothing
        path = self.scenario.path
        self.cut = cut = dem_cut_of(path)  # the DEM the case's path was cut from, and how
        if cut is None:
            raise ParameterError(f"runout map needs a DEM case (a case file with kind = \"dem\", or frank-1903-dem); {self.case!r} is a {path.kind!r} path")
        made = dict(cut.built_from)  # the [path] table, files absolute: the release's sign and a DEM of difference as the case read them
        if self.scenario.entrainment and not (cut.erodible_depth or made.get("erodible_dod")):
            raise ParameterError(f"{case}: its [[entrainment]] zones are positions along its own path; the routed paths of a map "
                                 "have others, so give the erodible ground as an erodible_depth raster in [path] instead (docs/entrainment.md)")
        table = _case_table(self.case)
        self.settings = MapSettings.from_table({**self.DEFAULTS, **(table or {})}, repr(self.case))
        self.dem = terrain.read_grid(cut.dem, "DEM")
        from ..paths.dem import erodible_from_dod, erodible_grid, release_of

        self.release = release_of(made, repr(self.case), cut.release or None, self.dem)  # release_sign = -1: a depth negative down
        if cut.erodible_depth or made.get("erodible_dod"):  # each routed path samples it (the case's own path has its zones already)
            self.erodible = (erodible_grid(cut.erodible_depth, self.dem) if cut.erodible_depth
                             else erodible_from_dod(made["erodible_dod"], self.dem, self.release))  # the DoD's erosion outside the release
            self.erodible_saturated = cut.erodible_saturated
        else:
            self.erodible = None
        self.spacing, self.smooth, self.smooth_z, self.runup = cut.spacing, cut.smooth, cut.smooth_z, cut.runup  # as the case's path resolved them
        if self.release is not None:
            t = np.nan_to_num(self.release.values, nan=0.0)
            if not (t > 0).any():
                raise ParameterError(f"{self.release.source}: no cell with a positive thickness (an empty release)")
            self.release_cells = np.flatnonzero(t.reshape(-1) > 0)
            w = t.reshape(-1)[self.release_cells]
            self.release_cdf = np.cumsum(w) / w.sum()
        self._materials(posterior, spec, overrides)

    def _materials(self, posterior, spec, overrides) -> None:
        """The members' materials as an ensemble spec (``self.spec``, ``self.spec_raw``): the
        fixed ``--set`` values, a posterior, or a spec file's distributions."""
        from ..ensemble import parse_spec
        from ..io import read_toml

        model, n, seed = self.model, self.n, self.seed
        case_ref = str(FsPath(self.case).resolve()) if self.case.endswith(".toml") else self.case  # not relative to a --spec file's folder
        data = {"case": case_ref, "models": [model], "n": n, "seed": seed, "chunk": min(n, self.settings.chunk)}
        fixed = {}
        if overrides:
            given = self.scenario.values
            fixed = {k: {"dist": "fixed", "value": given[k]} for k in overrides}
        if spec is not None:
            raw = read_toml(FsPath(spec), "ensemble spec")
            for key in ("case", "model", "models", "n", "seed", "chunk"):
                if key in raw:
                    raise ParameterError(f"--spec {str(spec)!r}: {key!r} comes from the map command (the case, --model, --n, --seed), not the spec")
            extra = set(raw) - {"params", "sampling", "rtol", "posterior"}
            if extra:
                raise ParameterError(f"--spec {str(spec)!r}: a map takes only [params], sampling, rtol and posterior from a spec; not {', '.join(sorted(extra))}")
            data.update(raw)
            if "posterior" in raw:
                data["posterior"] = str((FsPath(spec).parent / raw["posterior"]).resolve())
        if posterior is not None:
            data["posterior"] = str(posterior)
        data["params"] = {**(data.get("params") or {}), **fixed}
        self.spec = parse_spec(data, FsPath(spec) if spec is not None else None, fixed_ok=True)
        if self.spec.posterior is not None and self.spec.posterior.settings["model"] != model:
            raise ParameterError(f"the posterior was fitted with --model {self.spec.posterior.settings['model']}; "
                                 f"this map runs --model {model}: give --model {self.spec.posterior.settings['model']}")
        if self.spec.posterior is not None:
            from ..inference.workflow import warn_materials

            warn_materials(self.spec.posterior, self.scenario)  # as predict does: the case's materials against the calibration's
        self.spec_raw = data

    def draw(self, c: int) -> tuple[np.ndarray, dict, np.ndarray | None]:
        """The members of chunk ``c`` and their materials: the one draw of every solver's map.

        Parameters
        ----------
        c : int
            The chunk's number [-]; it holds members ``c * chunk`` up to the next chunk's
            first (or ``n``).

        Returns
        -------
        m_ids : numpy.ndarray
            The members' numbers [-].
        cols : dict
            Each parameter's column over them, in user units (a scalar where every member
            has the same value; :func:`runout.ensemble.sampling.members_for`).
        draws : numpy.ndarray or None
            With a posterior, each member's sample [-]; else None.
        """
        from ..distributions import POSTERIOR_DRAW
        from ..ensemble.sampling import members_for, unit_sample

        spec = self.spec
        start, stop = c * spec.chunk, min(spec.n, (c + 1) * spec.chunk)
        cols, sampled = members_for(spec, unit_sample(spec, start, stop), offset=start)
        m_ids = np.arange(start, stop)
        draws = np.asarray(sampled[POSTERIOR_DRAW]).astype(np.int64) if POSTERIOR_DRAW in sampled else None
        return m_ids, {k: (np.broadcast_to(np.asarray(v), m_ids.shape) if np.ndim(v) else v) for k, v in cols.items()}, draws

    def say_compiling(self, enabled: bool) -> None:
        """Tell on stderr that the stepper compiles, where it will (:func:`runout.progress.say_compiling`).

        Parameters
        ----------
        enabled : bool
            False: nothing (``--quiet``).
        """
        from ..progress import say_compiling

        say_compiling([self.model], self.erodible is not None, enabled)

    def failed(self, rows: dict) -> np.ndarray:
        """Which members ran and failed (their forces became non-finite): no footprint, not counted.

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

        return (rows["end_code"] >= 0) & ((rows["end_code"] == outcome.FAILED) | ~np.isfinite(rows["travel_m"]))

    @property
    def label(self) -> str:
        """What the members are, for the figure's title and the provenance: on which paths."""
        return f"on {self.paths} paths"

    def takes_rate(self) -> tuple[bool, str]:
        """Whether the members' paths take the rate ``E_s``, and why not where they do not.

        A routed walk's zones come from the case's erodible raster only; the case's own path
        (``--paths steepest``) has the case's zones (:func:`runout.entrainment.takes_rate`).

        Returns
        -------
        tuple
            ``(taken, why)``: a bool, and what the map lacks (for :meth:`rate_note`).
        """
        from ..entrainment import takes_rate

        if self.paths == "routed":
            return self.erodible is not None, "the case has no erodible_depth or erodible_dod raster, from which a routed walk takes its zones"
        return takes_rate(self.scenario.entrainment), "the case's path has no erodible zone that takes it"

    def rate_note(self) -> list[str]:
        """map.json's note where the members' ``E_s`` is given and no path takes it (:func:`runout.entrainment.unused_rate`).

        Returns
        -------
        list of str
            The note, or nothing.
        """
        from ..entrainment import RATE, unused_rate

        taken, why = self.takes_rate()
        note = None if taken else unused_rate(self.draw(0)[1].get(RATE), taken, why)
        return [note] if note else []

    def outputs(self, out, rows: dict, why: dict, sample: list, failed: np.ndarray, crs) -> tuple:
        """The routed map's own files and map.json's entries (:func:`runout.maps.outputs.routed_outputs`).

        Parameters
        ----------
        out : Path
            The map's folder.
        rows, why, sample :
            As :meth:`run_chunk` gives them, over every chunk.
        failed : numpy.ndarray of bool
            The members that ran and failed (:meth:`failed`).
        crs : str or None
            The DEM's CRS as WKT.

        Returns
        -------
        tuple
            ``(files, entries, notes)``.
        """
        from .outputs import routed_outputs

        return routed_outputs(self, out, rows, why, sample, failed, crs)

    def check_block(self, l, Omega) -> None:
        """Refuse blocks that do not fit the DEM.

        The length ``l`` and the width ``Omega / l`` must each be at most the grid's extent
        (its diagonal); a footprint is stamped cell by cell, so a block 1e8 m wide
        (``l = 0.001``) would take seconds per member.

        Parameters
        ----------
        l : float or array_like
            The blocks' lengths [m].
        Omega : float or array_like
            Their basal areas [m2].

        Raises
        ------
        ParameterError
            One line naming ``l`` and ``Omega`` and the allowed range of ``l``.
        """
        ny, nx = self.dem.values.shape
        extent = math.hypot(nx * self.dem.dx, ny * self.dem.dy)
        l, Omega = np.broadcast_arrays(np.asarray(l, float), np.asarray(Omega, float))
        bad = ~((l <= extent) & (Omega / l <= extent))
        if bad.any():
            k = int(np.flatnonzero(bad.reshape(-1))[0])
            lk, Ok = float(l.reshape(-1)[k]), float(Omega.reshape(-1)[k])
            raise ParameterError(f"l = {lk:g} m and Omega = {Ok:g} m2 make a block {lk:g} m long and {Ok / lk:g} m wide (Omega / l); on this DEM "
                                 f"(extent {extent:.6g} m) each must be at most the extent: l in [{Ok / extent:.4g}, {extent:.6g}] m for this Omega")

    @property
    def name(self) -> str:
        """Hash of everything that decides the result: the map's folder of chunks."""
        digest = hashlib.sha256()
        for f in self.scenario.path.files():  # the DEM, release, polyline and erodible-depth files
            if f:
                digest.update(FsPath(f).read_bytes())
        what = {"format": MAP_FORMAT, "solver": self.SOLVER, "spec": self.spec.name, "paths": self.paths, "settings": asdict(self.settings),
                "path": sorted((k, str(v)) for k, v in self.cut.built_from), "params": self.scenario.values}
        if getattr(self, "posterior", None) is not None:  # the routed map's predictive errors (a map without a posterior has none)
            what["predictive"] = {"errors": 1, "between_site": None if self.between_site is None else self.between_site.text()}
        text = json.dumps(what, sort_keys=True, default=str)
        digest.update(text.encode())
        return digest.hexdigest()[:12]

    # -- one chunk ---------------------------------------------------------------------
    def _starts(self, members: np.ndarray) -> np.ndarray:
        """Start points ``(E, N)`` of the members: drawn in the release by thickness, or the case's start."""
        if self.release is None or self.paths == "steepest":
            prof = self.scenario.profile()
            hh = float(prof.point(np.array([prof.start]))[0][0])
            E0, N0 = float(np.interp(hh, prof.h, self.cut.E)), float(np.interp(hh, prof.h, self.cut.N))
            return np.tile([E0, N0], (members.size, 1))
        out = np.empty((members.size, 2))
        ny, nx = self.release.values.shape
        for i, m in enumerate(members):
            u = np.random.default_rng([self.seed, 7, int(m)]).random(3)
            k = int(self.release_cells[min(int(np.searchsorted(self.release_cdf, u[0], side="right")), self.release_cells.size - 1)])
            r, c = divmod(k, nx)
            out[i] = (self.dem.x0 + (c + u[1]) * self.dem.dx, self.dem.y0 - (r + u[2]) * self.dem.dy)
        return out

    def _member_path(self, m: int, E0: float, N0: float, l: float, bufE, bufN):
        """The member's routed path as a :class:`_Member` (or a str: why it has none)."""
        from .. import terrain
        from ..geometry import Profile
        from .route import route

        g = self.dem
        seed = int(np.random.default_rng([self.seed, 5, m]).integers(0, 2**31 - 1))
        n_pts, end = route(g.values, g.x0, g.y0, g.dx, g.dy, E0, N0, self.settings.exponent, self.settings.persistence,
                           self.runup[1], self.runup[0], seed, bufE, bufN)
        if n_pts < 2:
            return "no lower neighbour at the start"
        E, N = bufE[:n_pts].copy(), bufN[:n_pts].copy()
        # behind the start: straight on up-slope, against the first moves, for l/2 and two cells
        k = min(4, n_pts - 1)
        dE, dN = E[0] - E[k], N[0] - N[k]
        norm = math.hypot(dE, dN)
        dE, dN = dE / norm, dN / norm
        j = np.arange(int(math.ceil((0.5 * l + 2 * g.cell) / g.cell)), 0, -1, dtype=float)
        Eq, Nq = E0 + j * g.cell * dE, N0 + j * g.cell * dN
        inside = g.fractional_index(Eq, Nq)[2]
        first = int(np.argmax(inside)) if inside.any() else j.size  # the far points off the grid are dropped
        Eb, Nb = np.concatenate([Eq[first:], E]), np.concatenate([Nq[first:], N])
        h_start = float(j[first] * g.cell) if first < j.size else 0.0
        try:
            tr = terrain.transect(g, Eb, Nb, self.spacing, self.smooth, self.smooth_z)
        except ParameterError as exc:
            return str(exc)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(tr.h), np.diff(tr.z)))])
        start = min(max(float(np.interp(h_start, tr.h, s)), 0.5 * l), float(s[-1]) - 0.5 * l)  # on the path (moved down-path at the grid's edge)
        if not 0.5 * l <= start:
            return "path shorter than the block"
        prof = Profile.from_points(tr.h, tr.z, start=start, curvature=self.cut.curvature, bounded=True, bend_width=self.cut.bend_width)
        zones = ()
        if self.erodible is not None:
            from ..entrainment import zones_from_depth

            zones = zones_from_depth(tr.h, tr.z, self.erodible.sample(tr.E, tr.N, "the path"), self.erodible_saturated, self.erodible.source)
            h0 = float(np.interp(start, s, tr.h))  # the block's initial centroid: it takes only fresh ground ahead of it
            zones = tuple(z for z in zones if z.end > h0)  # a run of erodible cells wholly behind it (a walk's start): ground it never crosses
        return _Member(prof, np.asarray(tr.E), np.asarray(tr.N), int(end), zones)

    def _predictive_shift(self, c: int, draws: np.ndarray | None, idx: np.ndarray, L: np.ndarray) -> np.ndarray:
        """How far the posterior predictive moves each run member's front along its path [m].

        With a posterior, a member's horizontal runout from the crown ``L`` becomes
        ``L 10^eps`` (:func:`runout.inference.backanalysis.observed_runout`), ``eps`` its
        sample's observation error with the between-site term
        (:func:`runout.inference.backanalysis.predictive_errors`, seeded by the chunk): the
        front, and the deposit, move by ``L (10^eps - 1)`` horizontally along the path; this
        is ``runout predict``'s rule on a map. Without a posterior, nothing moves.

        Parameters
        ----------
        c : int
            The chunk [-].
        draws : ndarray or None
            The posterior sample of each member of the chunk (:meth:`draw`).
        idx : ndarray of int
            The chunk's members that have a path.
        L : ndarray
            Their horizontal runouts, crown to front [m].

        Returns
        -------
        ndarray
            The move of each of ``idx`` [m] (0 without a posterior).
        """
        post = self.posterior
        if post is None:
            return np.zeros(idx.size)
        from ..inference.backanalysis import observed_runout, predictive_errors

        eps = predictive_errors(post, draws, 1, int(np.random.default_rng([self.seed, 11, c]).integers(2**31)), self.between_site)[idx, 0]
        with np.errstate(invalid="ignore"):
            return np.where(np.isfinite(L), observed_runout(L, eps) - L, 0.0)

    def run_chunk(self, c: int) -> dict:
        """Chunk ``c``: its members' counts on the grid and a row per member.

        Parameters
        ----------
        c : int
            The chunk's number [-]; it holds members ``c * chunk`` up to the next chunk's
            first (or ``n``).

        Returns
        -------
        dict
            ``reach`` and ``deposit``: members per cell of the DEM whose footprint, and
            whose deposit, cover it [-]; ``cells``: the flat indices of the cells reached,
            with their histograms ``hist_v`` (speed bins of ``SPEED.edges`` [m/s]) and
            ``hist_t`` (arrival-time bins of ``ARRIVAL.edges`` [s]); ``rows``: per member
            its start (``start_E``, ``start_N`` [m]), ``route_end``, ``end_code``,
            ``travel_m`` [m], front (``front_E``, ``front_N`` [m]), ``vmax_ms`` [m/s],
            ``stopped`` and ``entrained_m3`` [m3]; ``why``: why a member has no path, by
            member; ``sample``: (member, E [m], N [m]) of the sampled paths.
        """
        from .. import outcome
        from ..batch import run_columns
        from .route import LATTICE, bins_of, stamp, stamp_counts

        spec = self.spec
        start, stop = c * spec.chunk, min(spec.n, (c + 1) * spec.chunk)
        m_ids, ncol, draws = self.draw(c)
        l_all = np.asarray(np.broadcast_to(np.asarray(ncol["l"], float), m_ids.shape))
        self.check_block(l_all, np.broadcast_to(np.asarray(ncol["Omega"], float), m_ids.shape))  # drawn blocks too
        starts = self._starts(m_ids)
        bufE, bufN = np.empty(self.settings.max_points), np.empty(self.settings.max_points)
        members, why = [], {}
        if self.paths == "steepest":
            sc = self.scenario
            members = [_Member(sc.profile(), np.asarray(self.cut.E), np.asarray(self.cut.N), -1, tuple(sc.entrainment))] * m_ids.size
        else:
            for i, m in enumerate(m_ids):
                res = self._member_path(int(m), float(starts[i, 0]), float(starts[i, 1]), float(l_all[i]), bufE, bufN)
                if isinstance(res, str):
                    why[int(m)] = res
                    members.append(None)
                else:
                    members.append(res)
        ok = np.array([mb is not None for mb in members], dtype=bool)
        shape = self.dem.values.shape
        reach, deposit = np.zeros(shape, np.int32), np.zeros(shape, np.int32)
        # the histograms only of the cells the chunk reaches (a row each, taken as they are
        # reached: runout.maps.route.stamp); a bin counts at most the chunk's members
        slot, used = np.full(shape, -1, np.int64), np.zeros(1, np.int64)
        hist_v = np.zeros((1024, SPEED.bins), HIST_DTYPE)
        hist_t = np.zeros((1024, ARRIVAL.bins), HIST_DTYPE)
        ds = LATTICE * self.dem.cell
        rows = {"member": m_ids, "start_E": starts[:, 0], "start_N": starts[:, 1], "route_end": np.full(m_ids.size, -1, np.int64),
                "end_code": np.full(m_ids.size, -1, np.int64), "travel_m": np.full(m_ids.size, np.nan), "front_E": np.full(m_ids.size, np.nan),
                "front_N": np.full(m_ids.size, np.nan), "vmax_ms": np.full(m_ids.size, np.nan), "stopped": np.zeros(m_ids.size, bool),
                "entrained_m3": np.zeros(m_ids.size)}
        if ok.any():
            idx = np.flatnonzero(ok)
            sub = {k: (np.asarray(v)[idx] if np.ndim(v) else v) for k, v in ncol.items()}
            profiles = [members[i].profile for i in idx]
            # the centroid positions at which the front reaches each line of the footprint lattice
            lines = [np.interp(np.arange(int(pr.h[-1] // ds) + 1) * ds, pr.h, pr.s) - 0.5 * float(l_all[i]) for pr, i in zip(profiles, idx)]
            zone_sets = [members[i].zones for i in idx]
            out = run_columns(sub, self.model, rtol=spec.rtol, path=profiles, path_index=np.arange(idx.size), passages=lines,
                              entrainment=zone_sets if any(zone_sets) else None)
            v0 = np.broadcast_to(np.asarray(sub["v0"], float), idx.shape)
            mark_r, mark_d = np.full(shape, -1, np.int64), np.full(shape, -1, np.int64)
            Omega = np.broadcast_to(np.asarray(sub["Omega"], float), idx.shape)
            failed = (np.asarray(out["end_code"]) == outcome.FAILED) | ~np.isfinite(np.asarray(out["travel_m"], float))
            shift = self._predictive_shift(c, draws, idx, np.asarray(out["crown_to_front_horizontal_m"], float))
            for j, i in enumerate(idx):
                if failed[j]:  # a run that could not be followed has no footprint: not stamped, counted apart
                    continue
                mb, prof, l = members[i], profiles[j], float(l_all[i])
                x0 = prof.start
                h_of = lambda s: float(np.interp(s, prof.s, prof.h))  # noqa: E731
                x_end = x0 + float(out["travel_m"][j])
                width = float(Omega[j]) / l
                # the front's first arrival at each lattice line, and the block's speed then (lines
                # under the block at the start: t = 0, v = v0; lines never reached: none)
                t_line, v_line = out["passages"][0][j].copy(), out["passages"][1][j].copy()
                ahead = lines[j] <= x0
                t_line[ahead], v_line[ahead] = 0.0, abs(float(v0[j]))
                v_line[np.isnan(t_line)] = np.nan
                rear, d = h_of(x0 + float(out["rearmost_m"][j]) - 0.5 * l), shift[j]  # d: the predictive's move of the front [m]
                _, hist_v, hist_t = stamp(reach, mark_r, int(m_ids[i]), mb.E, mb.N, prof.h, rear,
                                          max(h_of(x0 + float(out["furthest_m"][j]) + 0.5 * l) + d, rear), width, self.dem.x0, self.dem.y0,
                                          self.dem.dx, self.dem.dy, bins_of(v_line, SPEED.edges), bins_of(t_line, ARRIVAL.edges), slot, hist_v, hist_t, used)
                stamp_counts(deposit, mark_d, int(m_ids[i]), mb.E, mb.N, prof.h, h_of(x_end - 0.5 * l) + d, h_of(x_end + 0.5 * l) + d, width,
                             self.dem.x0, self.dem.y0, self.dem.dx, self.dem.dy)
                hf = h_of(x_end + 0.5 * l) + d
                rows["front_E"][i], rows["front_N"][i] = float(np.interp(hf, prof.h, mb.E)), float(np.interp(hf, prof.h, mb.N))
                rows["route_end"][i] = mb.route_end
            for key in ("end_code", "travel_m", "vmax_ms", "stopped", "entrained_m3"):
                rows[key][idx] = np.nan_to_num(np.asarray(out[key]), nan=0.0) if key == "entrained_m3" else np.asarray(out[key])
        n_sample = max(0, min(self.settings.sample_paths - start, stop - start))
        sample = [(int(m_ids[i]), members[i].E, members[i].N) for i in range(n_sample) if members[i] is not None]
        cells = np.flatnonzero(slot.reshape(-1) >= 0)
        rows_of = slot.reshape(-1)[cells]
        return {"reach": reach, "deposit": deposit, "cells": cells, "hist_v": hist_v[rows_of], "hist_t": hist_t[rows_of], "rows": rows, "why": why,
                "sample": sample}


def _save_chunk(path: FsPath, res: dict) -> None:
    """A chunk's results, written under a temporary name and renamed, with its SHA-256 beside
    it (:func:`runout.io.write_checksummed`, as an ensemble's chunks): a killed run leaves no
    half file, and a damaged one is found and computed again.

    Parameters
    ----------
    path : Path
        The chunk file (``.npz``).
    res : dict
        :meth:`MapRun.run_chunk`'s result.
    """
    from ..io import write_checksummed

    sample = res["sample"]
    arrays = dict(reach=res["reach"], deposit=res["deposit"], cells=res["cells"], **{k: v for k, v in res.items() if k.startswith("hist_")},
                  **{f"row_{k}": v for k, v in res["rows"].items()}, why=np.array(json.dumps(res["why"])),
                  sample_ids=np.array([s[0] for s in sample], np.int64), sample_len=np.array([len(s[1]) for s in sample], np.int64),
                  sample_E=np.concatenate([s[1] for s in sample]) if sample else np.zeros(0),
                  sample_N=np.concatenate([s[2] for s in sample]) if sample else np.zeros(0))

    def write(fh):
        np.savez_compressed(fh, **arrays)

    write_checksummed(path, write)


def _load_chunk(path: FsPath, hists: bool = False) -> dict:
    """A chunk file's counts, member rows, no-path reasons and sample paths (``hists``: only
    its reached cells and their histogram rows)."""
    with np.load(path) as f:
        if hists:
            return {"cells": f["cells"], **{k: f[k] for k in f.files if k.startswith("hist_")}}
        rows = {k[4:]: f[k] for k in f.files if k.startswith("row_")}
        lens = f["sample_len"]
        cuts = np.concatenate([[0], np.cumsum(lens)])
        sample = [(int(f["sample_ids"][i]), f["sample_E"][cuts[i]:cuts[i + 1]], f["sample_N"][cuts[i]:cuts[i + 1]]) for i in range(lens.size)]
        return {"reach": f["reach"], "deposit": f["deposit"], "rows": rows, "why": json.loads(str(f["why"])), "sample": sample}


#: runout map --solver: the request class of each solver (module:class, imported when asked for)
SOLVERS = {"routed": "runout.maps:MapRun", "flow": "runout.maps.flowmap:FlowMapRun"}


def map_request(solver: str, case: str, model: str = "general", **kw) -> MapRun:
    """The map request of a solver (:data:`SOLVERS`), checked before anything runs.

    Parameters
    ----------
    solver : str
        ``routed`` (:class:`MapRun`) or ``flow`` (:class:`runout.maps.flowmap.FlowMapRun`).
    case : str
        A DEM case.
    model : str
        A name of the rheology registry.
    **kw
        The request's other arguments (``n``, ``seed``, ``paths``, ``posterior``, ``spec``,
        ``overrides``); one that is None takes the solver's default.

    Returns
    -------
    MapRun
        The request.

    Raises
    ------
    ParameterError
        An unknown solver (one line naming ``--solver`` and its choices), or the request's refusals.
    """
    import importlib

    if solver not in SOLVERS:
        raise ParameterError(f"--solver must be one of {', '.join(SOLVERS)}; got {solver!r}")
    module, name = SOLVERS[solver].split(":")
    cls = getattr(importlib.import_module(module), name)
    return cls(case, model, **{k: v for k, v in kw.items() if v is not None})


def _worker_init(parent: int | None = None):
    """A map worker process: one thread for the compiled stepper (the processes share the
    cores), and it dies with its parent (:func:`die_with_parent`).

    Parameters
    ----------
    parent : int, optional
        The process id of the map's process.
    """
    import numba

    die_with_parent(parent)
    numba.set_num_threads(1)


def die_with_parent(parent: int | None) -> None:
    """Have this process killed when its parent dies.

    On Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: a map killed by SIGKILL leaves no workers
    (each holds the DEM and a chunk) and no open pipes; if the parent is already gone, exit.
    Elsewhere nothing (the parent's SIGTERM handler still ends the workers, :func:`run_map`).

    Parameters
    ----------
    parent : int, optional
        The parent's process id, checked after the call (it may have died before it).
    """
    import os
    import signal

    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if parent is not None and os.getppid() != parent:
        os._exit(1)


def _chunk_on_worker(request: "MapRun", c: int) -> dict:
    """:meth:`MapRun.run_chunk` on a Dask worker; the client writes the chunk."""
    from ..ensemble.execute import worker_threads

    worker_threads()
    return request.run_chunk(c)


def _chunk_job(request: "MapRun", c: int, path: str) -> int:
    res = request.run_chunk(c)
    _save_chunk(FsPath(path), res)
    return len(res["rows"]["member"])


def available_memory() -> int | None:
    """The memory this machine has available now.

    Returns
    -------
    int or None
        Linux's ``MemAvailable``, elsewhere the free physical pages [bytes]; None where unknown.
    """
    import os

    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def memory_estimate(request: "MapRun") -> dict:
    """An upper bound of the memory of a map, per worker and in the combining process.

    Per cell of the DEM, a worker holds the grids (8 bytes each: the DEM, the release and
    erodible-depth rasters), what its solver holds per cell (``WORKER_BYTES_PER_CELL``: none
    for the routed map), a chunk's counts and marks (32 bytes) and, at most (a chunk that
    reaches every cell), the chunk's histogram rows twice over (the bins of
    ``request.QUANTITIES``, 2 x 48 for the routed map, of 2 bytes: 384 bytes); the combining
    process holds the grids, the summed counts (24 bytes), the summed histograms of every
    cell reached (4 bytes a bin: 384 bytes for the routed map) and the output rasters (64
    bytes).

    Parameters
    ----------
    request : MapRun
        The map.

    Returns
    -------
    dict
        ``worker`` and ``main`` [bytes], and ``cells``.
    """
    cells = int(request.dem.values.size)
    grids = 8 * (1 + (request.release is not None) + (request.erodible is not None))
    bins = sum(q.bins for q in request.QUANTITIES)
    worker = cells * (grids + request.WORKER_BYTES_PER_CELL + 32 + 2 * bins * np.dtype(HIST_DTYPE).itemsize)
    main = cells * (grids + 24 + bins * 4 + 64)
    return {"worker": worker, "main": main, "cells": cells}


def fit_memory(request: "MapRun", workers: int, local: bool = True, available: int | None = None) -> int:
    """The workers that fit the machine's memory (:func:`memory_estimate`).

    ``workers``, or fewer; a map that does not fit with one is refused with one line.

    Parameters
    ----------
    request : MapRun
        The map.
    workers : int
        The processes asked for (1: the chunks run in this process).
    local : bool
        The chunks run on this machine (False: on a Dask cluster, only the combining here).
    available : int, optional
        The memory available [bytes] (default :func:`available_memory`).

    Returns
    -------
    int
        The workers to run.

    Raises
    ------
    ParameterError
        A map that does not fit with one worker.
    """
    avail = available_memory() if available is None else available
    if avail is None:
        return workers
    est = memory_estimate(request)
    need = lambda w: est["main"] + (est["worker"] * w if local else 0)  # noqa: E731 (1 worker: in this process)
    fits = max((w for w in range(1, workers + 1) if need(w) <= avail), default=0)
    if fits == 0:
        ny, nx = request.dem.values.shape
        raise ParameterError(f"{request.dem.source}: a map of {ny} x {nx} cells needs up to {need(1) / 2**30:.3g} GiB (the histograms of "
                             f"{', '.join(q.stem for q in request.QUANTITIES)}: {sum(q.bins for q in request.QUANTITIES)} bins, of every cell); this machine has {avail / 2**30:.3g} GiB available: "
                             "crop the DEM to the area the runouts can reach, or coarsen its cells (gdalwarp -tr)")
    if fits < workers:
        print(f"runout: {fits} worker(s) instead of {workers}: each needs up to {est['worker'] / 2**30:.3g} GiB for a map of "
              f"{est['cells']} cells, and {avail / 2**30:.3g} GiB are available", file=sys.stderr)
    return fits


class _Terminated(Exception):
    """SIGTERM reached the map's process."""


def _run_pool(request: "MapRun", todo: list, chunk_file, workers: int, bar) -> None:
    """The chunks ``todo`` on ``workers`` spawned processes.  The workers die with this process
    (:func:`die_with_parent`); on SIGTERM this process ends them, then exits with 143."""
    import multiprocessing
    import os
    import signal
    import threading
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")  # not fork: the parent may hold Numba's threads
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),))
    main = threading.current_thread() is threading.main_thread()

    def on_term(signum, frame):
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, on_term) if main else None
    try:
        jobs = [pool.submit(_chunk_job, request, c, str(chunk_file(c))) for c in todo]
        for job in as_completed(jobs):
            bar.update(job.result())
        pool.shutdown(wait=True)
    except BaseException as exc:
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        if isinstance(exc, _Terminated):
            print("\nrunout: map terminated (SIGTERM); its workers were ended; the same command resumes from the chunks done", file=sys.stderr)
            raise SystemExit(143) from None
        raise
    finally:
        if main:
            signal.signal(signal.SIGTERM, old)


def _check_chunks(chunks_dir: FsPath, n_chunks: int) -> list[int]:
    """The chunks already done: those whose file matches the checksum written with it
    (:func:`runout.io.chunk_ok`, as for an ensemble); a damaged one is named, removed and
    computed again."""
    from ..io import chunk_ok

    done = []
    for c in range(n_chunks):
        f = chunks_dir / f"chunk-{c:06d}.npz"
        if not f.exists():
            continue
        if chunk_ok(f):
            done.append(c)
            continue
        print(f"runout: map chunk {c} ({f.name}) does not match its checksum; computing it again", file=sys.stderr)
        f.unlink(missing_ok=True)
        f.with_name(f.name + ".sha256").unlink(missing_ok=True)
    return done


def run_map(request: MapRun, out, progress: bool = True, workers: int | None = None, scheduler: str | None = None) -> dict:
    """Run (or resume) the map ``request`` into the folder ``out``; returns ``map.json``'s content.

    A chunk counts as done only if it matches the checksum written with it; a damaged one is
    named and computed again.  The memory the map needs is estimated first
    (:func:`memory_estimate`): the workers are fewer where it would not fit, and the map is
    refused where one would not.

    Parameters
    ----------
    request : MapRun
        The map.
    out : str or Path
        Its output folder.
    progress : bool
        A progress bar on stderr.
    workers : int, optional
        Processes that run chunks side by side (default: the cores, at most the chunks left;
        1 runs them in this process).  Each writes its own chunk files; they die with this
        process.
    scheduler : str, optional
        The address of a Dask scheduler whose workers run the chunks (through the ensembles'
        driver, :func:`runout.ensemble.execute.run_on_dask`); this process writes them.

    Returns
    -------
    dict
        ``map.json``'s content, and ``written``: the files written.

    Raises
    ------
    ParameterError
        Bad ``workers``, or a map that the machine's memory cannot hold.
    """
    import os

    from ..progress import Progress

    out = FsPath(out)
    chunks_dir = out / f"chunks-{request.name}"
    chunks_dir.mkdir(parents=True, exist_ok=True)
    n_chunks = request.spec.n_chunks
    chunk_file = lambda c: chunks_dir / f"chunk-{c:06d}.npz"  # noqa: E731
    done = _check_chunks(chunks_dir, n_chunks)
    todo = [c for c in range(n_chunks) if c not in done]
    if todo:
        request.say_compiling(progress)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ParameterError(f"--workers must be a positive integer; got {workers!r}")
    workers = min(workers or os.cpu_count() or 1, max(len(todo), 1))
    workers = fit_memory(request, workers, scheduler is None)
    bar = Progress(request.n, done=sum(min(request.n, (c + 1) * request.spec.chunk) - c * request.spec.chunk for c in done), enabled=progress,
                   unit="members", min_interval=0.2)
    t0 = time.perf_counter()
    timings = {"chunks_run": len(todo), "workers": workers}
    if scheduler:
        from ..ensemble.execute import run_on_dask

        def write(c, res):
            _save_chunk(chunk_file(c), res)
            bar.update(len(res["rows"]["member"]))

        timings["workers"] = "dask"
        run_on_dask(_chunk_on_worker, request, todo, write, None, scheduler)
    elif workers == 1:
        for c in todo:
            bar.update(_chunk_job(request, c, str(chunk_file(c))))
    else:
        _run_pool(request, todo, chunk_file, workers, bar)
    if progress:
        print(file=sys.stderr)
    t_run = time.perf_counter() - t0
    timings.update({"run_s": round(t_run, 3), "resumed_chunks": len(done), "chunks": n_chunks})
    return _combine(request, out, [chunk_file(c) for c in range(n_chunks)], timings)


def _combine(request: MapRun, out: FsPath, files: list, timings: dict) -> dict:
    """The chunks summed and every output written (:func:`runout.maps.outputs.write_outputs`):
    the counts first, then the histograms of the cells any member reached (a row each)."""
    from .outputs import write_outputs

    shape = request.dem.values.shape
    reach, deposit = np.zeros(shape, np.int64), np.zeros(shape, np.int64)
    rows: dict[str, list] = {}
    why: dict = {}
    sample = []
    for f in files:
        res = _load_chunk(f)
        reach += res["reach"]
        deposit += res["deposit"]
        for k, v in res["rows"].items():
            rows.setdefault(k, []).append(v)
        why.update(res["why"])
        sample += res["sample"]
    rows = {k: np.concatenate(v) for k, v in rows.items()}
    cells = np.flatnonzero(reach.reshape(-1) > 0)
    row_of = np.full(reach.size, -1, np.int64)
    row_of[cells] = np.arange(cells.size)
    hists = {q.key: np.zeros((cells.size, q.bins), np.uint32) for q in request.QUANTITIES}  # a bin counts at most n <= 1e7 members
    for f in files:
        res = _load_chunk(f, hists=True)
        k = row_of[res["cells"]]  # each cell once in a chunk
        for key, h in hists.items():
            h[k] += res[f"hist_{key}"]
    return write_outputs(request, out, reach, deposit, (cells, hists), rows, why, sample, timings)
