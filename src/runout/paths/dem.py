"""A profile cut from a DEM along a plan path (:mod:`runout.terrain`) as a path kind."""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from pathlib import Path as FsPath

import numpy as np

from .. import terrain
from ..geometry import Profile
from ..params import ParameterError
from .profile import ProfilePath
from .protocol import DemCut
from .tables import bend_width_of, check_keys, curvature_of, erodible_saturated_of


def on_grid_of(grid, dem) -> None:
    """Refuse a raster that does not share the DEM's cells, naming how they differ.

    Parameters
    ----------
    grid : runout.terrain.Grid
        The raster (release, erodible depth).
    dem : runout.terrain.Grid
        The DEM.

    Raises
    ------
    runout.params.ParameterError
        Another shape, origin, cell size or CRS (:meth:`runout.terrain.Grid.same_grid`).
    """
    if grid.same_grid(dem):
        return
    crs = lambda g: "no CRS" if g.crs is None else g.crs.to_string()  # noqa: E731
    raise ParameterError(f"{grid.source} is on another grid than {dem.source}: shape {grid.values.shape} against {dem.values.shape}, "
                         f"origin ({grid.x0:.10g}, {grid.y0:.10g}) against ({dem.x0:.10g}, {dem.y0:.10g}), "
                         f"cell {grid.dx:g} x {grid.dy:g} against {dem.dx:g} x {dem.dy:g} m, {crs(grid)} against {crs(dem)} "
                         f"(it must share the DEM's cells: the same CRS, cell size and origin to a thousandth of a cell)")


def erodible_grid(file, dem):
    """The erodible-depth raster of a DEM case, on the DEM's grid.

    Nodata cells have no erodible material (0 m); a negative depth is refused.

    Parameters
    ----------
    file : path
        The raster file.
    dem : runout.terrain.Grid
        The DEM.

    Returns
    -------
    runout.terrain.Grid
        The erodible depth [m], nodata as 0.

    Raises
    ------
    runout.params.ParameterError
        An unreadable raster, another grid than the DEM's, or a negative depth.
    """
    g = terrain.read_grid(file, "erodible-depth raster")
    on_grid_of(g, dem)
    from ..entrainment import DEPTH_MAX

    v = g.values
    bad = np.argwhere(~np.isnan(v) & ~((v >= 0.0) & (v <= DEPTH_MAX)))  # negative, infinite or deeper than any zone's cap
    if bad.size:
        r, c = (int(a) for a in bad[0])
        raise ParameterError(f"{g.source}: erodible depth {v[r, c]:g} m at row {r + 1}, column {c + 1}; depths must be finite, "
                             f"in [0, {DEPTH_MAX:g}] m (nodata: none)")
    return dc_replace(g, values=np.nan_to_num(v, nan=0.0))


def erodible_from_dod(file, dem, release):
    """The erodible depth of a DEM case from a DEM of difference: its erosion outside the release.

    A DEM of difference (after minus before [m]) is negative where the ground was eroded or
    where the release left; outside the release cells its erosion ``max(-dod, 0)`` is the
    depth of the material the mass took, which is the erodible depth of a back-analysis of
    that event.  Nodata cells have none.

    Parameters
    ----------
    file : path
        The DEM of difference.
    dem : runout.terrain.Grid
        The DEM.
    release : runout.terrain.Grid or None
        The release thickness [m] (its cells with a positive thickness are the source).

    Returns
    -------
    runout.terrain.Grid
        The erodible depth [m].

    Raises
    ------
    runout.params.ParameterError
        An unreadable raster, another grid than the DEM's, or an erosion deeper than the
        largest erodible depth.
    """
    g = terrain.read_grid(file, "DEM of difference")
    on_grid_of(g, dem)
    from ..entrainment import DEPTH_MAX

    depth = np.maximum(-np.nan_to_num(g.values, nan=0.0), 0.0)
    if release is not None:
        depth[np.nan_to_num(release.values, nan=0.0) > 0.0] = 0.0
    if not np.all(np.isfinite(depth) & (depth <= DEPTH_MAX)):
        raise ParameterError(f"{g.source}: an erosion deeper than {DEPTH_MAX:g} m or not finite; the erodible depth must lie in [0, {DEPTH_MAX:g}] m")
    return dc_replace(g, values=depth)


def release_of(table: dict, where: str, file, dem):
    """The release raster of a DEM case, on the DEM's grid, with its ``release_sign`` applied.

    ``release_sign = -1`` reads a failure depth given negative down (a DEM of difference of the
    failure, such as Landlab's ``landslide_depth``) as the thickness ``-value``.

    Parameters
    ----------
    table : dict
        The ``[path]`` table.
    where : str
        Where the table stands, for messages.
    file : pathlib.Path or None
        The release raster, resolved.
    dem : runout.terrain.Grid
        The DEM.

    Returns
    -------
    runout.terrain.Grid or None
        The release thickness [m], or None without ``release``.

    Raises
    ------
    runout.params.ParameterError
        A ``release_sign`` other than 1 or -1, or one without a release raster.
    """
    sign = table.get("release_sign", 1)
    if isinstance(sign, bool) or sign not in (1, -1):
        raise ParameterError(f"{where}: release_sign must be 1 or -1 (a release raster negative down); got {sign!r}")
    if file is None:
        if "release_sign" in table:
            raise ParameterError(f"{where}: release_sign is given without a release raster")
        return None
    release = terrain.read_grid(file, "release raster")
    on_grid_of(release, dem)
    return release if sign == 1 else dc_replace(release, values=-release.values)


@dataclass(frozen=True)
class DemPath(ProfilePath):
    """A profile cut from a DEM along a plan path.

    It keeps the plan coordinates of its vertices, the files it came from and the ``[path]``
    table it was built from (for the map, the vector outputs and ``inputs.toml``); the
    profile's own fields are those of :class:`~runout.paths.profile.ProfilePath`.

    Parameters
    ----------
    x, z, start, curvature, toe, source, bend_width, depth, erodible_saturated
        As :class:`~runout.paths.profile.ProfilePath` ([m]).
    E : tuple of float, optional
        Eastings of the vertices [m] (the DEM's CRS).
    N : tuple of float, optional
        Northings of the vertices [m].
    dem : str, optional
        The DEM file (absolute).
    release : str, optional
        The release-thickness raster, ``""`` for none.
    crs : str, optional
        The DEM's CRS, None when it has none.
    built_from : tuple, optional
        The ``[path]`` table, as (key, value) pairs, file names absolute.
    spacing : float, optional
        The resampling of the path [m], as resolved.
    smooth : int, optional
        Points of the plan path's moving average.
    smooth_z : int, optional
        Points of the elevations' moving average.
    runup : tuple of (float, float), optional
        ``(runup_length, runup_height)`` [m].
    """

    E: tuple = ()
    N: tuple = ()
    dem: str = ""
    release: str = ""
    crs: str | None = None
    built_from: tuple = ()  # the [path] table, as (key, value) pairs, file names absolute
    spacing: float = 0.0  # the resampling [m], smoothing of the plan and of the elevations [points], as resolved (defaults applied)
    smooth: int = terrain.SMOOTH
    smooth_z: int = 1
    runup: tuple = (terrain.RUNUP_LENGTH, terrain.RUNUP_HEIGHT)  # runup_length, runup_height [m]
    kind = "dem"
    DATA_KEY = None  # a DEM path always names its kind
    KEYS = ("dem", "release", "start", "polyline", "spacing", "smooth", "smooth_z", "curvature", "bend_width", "runup_length", "runup_height", "toe",
            "erodible_depth", "erodible_saturated", "release_sign", "erodible_dod")
    outputs = ("profile.csv", "profile.png", "map.png", "path.gpkg", "path.geojson", "deposit_<model>.tif")
    FILE_KEYS = ("dem", "release", "polyline", "erodible_depth", "erodible_dod")  # the keys that name files (absolute in built_from)

    @classmethod
    def from_table(cls, table: dict, where: str, root: FsPath, base) -> tuple["DemPath", dict]:
        """A DEM path from a ``[path]`` table of kind ``dem``, and the block a release raster gives.

        Its keys: ``dem`` (a raster), and ``release`` (a thickness raster on the same grid) or
        ``start = [E, N]``; optional ``polyline`` (a CSV of ``E,N``), ``spacing`` [m] (default
        twice the cell size, never finer than it), ``smooth`` (points of the moving average of
        the plan path, default 5), ``smooth_z`` (points of the moving average of the sampled
        elevations, default :func:`runout.terrain.elevation_window`), ``curvature`` (default
        true), ``bend_width`` [m], ``runup_length`` and ``runup_height`` [m] (how far the traced
        path goes on up the opposite side, default 5000 and 300), ``toe`` [m],
        ``erodible_depth`` (a raster of the depth of erodible material [m] on the DEM's grid;
        sampled along the transect, it gives the path's erodible zones), or ``erodible_dod``
        (a DEM of difference whose erosion outside the release is that depth,
        :func:`erodible_from_dod`), ``erodible_saturated`` (default false) and
        ``release_sign`` (-1: the release raster is a depth negative down, :func:`release_of`).

        Parameters
        ----------
        table : dict
            The ``[path]`` table, without ``kind``.
        where : str
            Where the table stands, for messages.
        root : path
            The folder that relative file names start from (the case file's).
        base : object
            The base case's path.

        Returns
        -------
        path : DemPath
            The path.
        block : dict
            The block parameters a release raster gives (``H`` [m], ``Omega`` [m^2], ``l`` [m]),
            else ``{}``.

        Raises
        ------
        runout.params.ParameterError
            An unknown or missing key, a bad value, an unreadable raster, rasters on other grids,
            or a path that leaves the DEM or crosses nodata.
        """
        check_keys(table, cls.KEYS, where, cls.kind)
        root = FsPath(root)

        def file_of(key):
            v = table.get(key)
            if v is None:
                return None
            if not isinstance(v, str):
                raise ParameterError(f"{where}: {key} must be a file name; got {v!r}")
            return (root / v).resolve()

        def number(key, default, lo=None):
            v = table.get(key, default)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or (lo is not None and v < lo):
                raise ParameterError(f"{where}: {key} must be a finite number{'' if lo is None else f' >= {lo:g}'}; got {v!r}")
            return float(v)

        if file_of("dem") is None:
            raise ParameterError(f"{where}: dem (a raster file) is required")
        dem = terrain.read_grid(file_of("dem"), "DEM")
        release = release_of(table, where, file_of("release"), dem)
        if file_of("erodible_depth") and file_of("erodible_dod"):
            raise ParameterError(f"{where}: give the erodible depth one way: erodible_depth (a depth raster) or erodible_dod (a DEM of difference)")
        erodible = erodible_grid(file_of("erodible_depth"), dem) if file_of("erodible_depth") else None
        if file_of("erodible_dod"):
            erodible = erodible_from_dod(file_of("erodible_dod"), dem, release)
        curvature = curvature_of(table, where)
        bend_width = bend_width_of(table, where)
        spacing = None if table.get("spacing") is None else number("spacing", 0.0, 0.0)  # None: terrain.transect's default

        def window(key, default, what):
            """An odd whole number of points of a centred moving average (an even one shifts the line by half a point)."""
            v = number(key, default, 1)
            if v != int(v) or int(v) % 2 == 0:
                raise ParameterError(f"{where}: {key} must be an odd whole number of points (a centred window: an even one shifts the "
                                     f"{what} by half a point); got {table[key]!r}")
            return int(v)

        smooth = window("smooth", terrain.SMOOTH, "plan path")
        smooth_z = None if table.get("smooth_z") is None else window("smooth_z", 1, "profile")
        runup = (number("runup_length", terrain.RUNUP_LENGTH, 0.0), number("runup_height", terrain.RUNUP_HEIGHT, 0.0))
        E, N = _plan_path(table, where, file_of("polyline"), dem, release, runup)
        tr = terrain.transect(dem, E, N, spacing, smooth, smooth_z)
        prof = Profile.from_points(tr.h, tr.z)
        block = {}
        if release is not None:
            rb = terrain.release_block(release, dem, tr, lambda h: np.interp(h, prof.h, prof.s))
            block = {"H": rb.H, "Omega": rb.Omega, "l": rb.l}
            start = rb.start
            if not (prof.s[0] <= start - 0.5 * rb.l and start + 0.5 * rb.l <= prof.s[-1]):
                end = "first" if start - 0.5 * rb.l < prof.s[0] else "last"
                raise ParameterError(f"{release.source}: the block it gives (l = {rb.l:.6g} m, centroid {start:.6g} m along the path) "
                                     f"does not fit on the path traced over {dem.source} ({prof.s[-1]:.6g} m long): it passes the path's "
                                     f"{end} point, where the trace {'met the grid edge or the release top' if end == 'first' else 'ended'}; "
                                     "is the release at the grid's edge?")
        else:
            start = None
        if start is None:  # no release: the start is given
            st = table.get("start")
            if isinstance(st, list):  # [E, N]: the path's point nearest to it
                k = int(np.argmin((np.asarray(tr.E) - float(st[0])) ** 2 + (np.asarray(tr.N) - float(st[1])) ** 2))
                start = float(prof.s[k])
            elif isinstance(st, (int, float)) and not isinstance(st, bool):
                start = float(st)
            else:
                raise ParameterError(f"{where}: without a release raster, give start: [E, N] in m, or the path coordinate of the initial "
                                     "centroid along the polyline [m]")
        toe = table.get("toe")
        absolute = {k: (str(file_of(k)) if k in cls.FILE_KEYS else tuple(v) if isinstance(v, list) else v)
                    for k, v in table.items() if k != "kind"}
        depth = () if erodible is None else tuple(erodible.sample(tr.E, tr.N, "the path"))
        path = cls(tuple(tr.h), tuple(tr.z), float(start), curvature, None if toe is None else number("toe", 0.0), str(file_of("dem")),
                   bend_width=bend_width, depth=depth, erodible_saturated=erodible_saturated_of(table, where, erodible is not None),
                   E=tuple(tr.E), N=tuple(tr.N), dem=str(file_of("dem")), release=str(file_of("release") or ""),
                   crs=None if dem.crs is None else dem.crs.to_string(), built_from=tuple(sorted(absolute.items())),
                   spacing=tr.spacing, smooth=smooth, smooth_z=tr.smooth_z, runup=runup)
        return path, block

    @property
    def depth_source(self) -> str:
        """What the erodible depth came from (messages): the raster."""
        table = dict(self.built_from)
        return table.get("erodible_depth", table.get("erodible_dod", self.kind))

    def table(self) -> dict:
        """The ``[path]`` table that builds this path again (``inputs.toml``).

        Returns
        -------
        dict
            Its ``kind`` and keys as resolved (the table it was built from, with the resampling, smoothing and run-up as resolved).
        """
        t = {"kind": self.kind, **{k: list(v) if isinstance(v, tuple) else v for k, v in self.built_from}}
        t["curvature"] = self.curvature
        t["bend_width"] = self.bend_width
        # the resampling, the smoothing and the run-up as resolved, so every default is visible in inputs.toml (smooth_z's
        # depends on the spacing and the cell: terrain.elevation_window)
        t.update(spacing=self.spacing, smooth=self.smooth, smooth_z=self.smooth_z, runup_length=self.runup[0], runup_height=self.runup[1])
        return t

    def files(self) -> list[str]:
        """The input files it was read from (their SHA-256 go into ``provenance.json``).

        Returns
        -------
        list of str
            Absolute file names (the DEM, release, polyline and erodible-depth files).
        """
        return [v for k, v in self.built_from if k in self.FILE_KEYS]

    def dem_cut(self) -> DemCut:
        """How this path was cut from its DEM (the protocol's optional member, for ``runout map``).

        Returns
        -------
        DemCut
            The DEM, release and erodible-depth files, the resampling [m] and smoothing
            [points] as resolved, the run-up [m], the bend settings, the plan coordinates of
            the vertices [m] and the table the path was built from.
        """
        table = dict(self.built_from)
        return DemCut(self.dem, self.release, table.get("erodible_depth", ""), self.erodible_saturated, self.spacing, self.smooth, self.smooth_z,
                      self.runup, self.curvature, self.bend_width, self.E, self.N, self.crs, self.built_from)

    def write_outputs(self, results, out: FsPath, title: str) -> list[FsPath]:
        """Write its own files of ``runout run --out`` (the profile's, ``map.png``, the path as vectors: ``path.gpkg``, and ``path.geojson`` in WGS84 when the DEM has a CRS, and per model ``deposit_<model>.tif``, :func:`runout.balance.write_deposit`).

        Parameters
        ----------
        results : sequence of runout.solver.Result
            The runs on this path.
        out : path
            The output folder.
        title : str
            The figures' title.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        from .. import io, plots

        from ..balance import write_deposit

        written = super().write_outputs(results, out, title)
        written.append(plots.plot_map(results, results[0].scenario, FsPath(out) / "map.png", title))
        written += [write_deposit(r, self, FsPath(out) / f"deposit_{r.model}.tif") for r in results]
        written += io.write_path_vectors(results[0].scenario, results, FsPath(out))
        return written


def _plan_path(table: dict, where: str, polyline, dem, release, runup: tuple[float, float]):
    """The plan path of a DEM path: a given polyline, else traced down the DEM from its start.

    The start is ``start = [E, N]``, else the thickness-weighted centre of the release raster.

    Parameters
    ----------
    table : dict
        The ``[path]`` table.
    where : str
        Where the table stands, for messages.
    polyline : pathlib.Path or None
        The polyline's CSV of ``E,N``, resolved.
    dem : runout.terrain.Grid
        The DEM.
    release : runout.terrain.Grid or None
        The release thickness raster [m].
    runup : tuple of (float, float)
        How far the trace goes on up the opposite side: length and height [m].

    Returns
    -------
    E, N : ndarray
        The plan path's eastings and northings [m].

    Raises
    ------
    runout.params.ParameterError
        A bad start, a release with no positive thickness, or neither start, release nor polyline.
    """
    if polyline is not None:
        from ..io import read_polyline

        E, N = read_polyline(polyline)
    else:
        st = table.get("start")
        if st is not None:
            if not (isinstance(st, list) and len(st) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in st)):
                raise ParameterError(f"{where}: start must be [E, N] in m; got {st!r}")
            E0, N0 = float(st[0]), float(st[1])
        elif release is not None:
            t = np.nan_to_num(release.values, nan=0.0)
            Ec, Nc = release.centres()
            if not (t > 0).any():
                raise ParameterError(f"{release.source}: no cell with a positive thickness")
            E0, N0 = float((Ec * t).sum() / t.sum()), float((Nc * t).sum() / t.sum())
        else:
            raise ParameterError(f"{where}: give release (a thickness raster), start = [E, N] or polyline")
        E, N = terrain.trace(dem, E0, N0, release, *runup)
    return E, N
