"""The mass balance along a path: eroded and deposited volume per length of path, and the deposit.

Two sides of one comparison (docs/entrainment.md, the S-1000 case):

* **modelled** (:func:`modelled_along`): from a run's time series.  The volumes eroded and
  deposited so far are functions of the end of the eroded ground ``x_f`` (the furthest
  centroid position, :mod:`runout.entrainment`), so they are read at the bins' edges of
  ``x_f``; the block at rest is the last deposit, its final volume spread evenly over its
  length ``l`` about its centroid.  Positions are the centroid's path coordinates.
* **observed** (:func:`observed_along`): from a DEM of difference (after minus before [m]):
  each cell outside the source is given the path coordinate of the path's vertex nearest
  to it in plan; its erosion (``dod < 0``) and its deposit (``dod > 0``) times the cell's area
  are added up per bin.

:func:`deposit_grid` lays the modelled deposit on a DEM's cells: along the path, over the
strip of the block's width ``Omega / l`` that it swept, the thickness is the volume left
per metre of path over that width.
"""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np


def modelled_along(result, edges) -> tuple[np.ndarray, np.ndarray]:
    """The volumes a run eroded and deposited in each bin of path coordinate.

    Parameters
    ----------
    result : runout.solver.Result
        The run (its series ``x``, ``V``, ``Vdep`` and its scenario's ``l`` and ``V``).
    edges : array_like
        The bins' edges, path coordinates of the centroid [m], increasing.

    Returns
    -------
    eroded, deposited : numpy.ndarray
        Per bin [m^3]; ``deposited`` includes the block at rest (if it came to rest),
        spread evenly over ``[x_end - l/2, x_end + l/2]``.
    """
    edges = np.asarray(edges, dtype=float)
    x, V, Vdep = (np.asarray(result.series[k], dtype=float) for k in ("x", "V", "Vdep"))
    V0 = float(result.scenario.si().V)
    x_f = np.maximum.accumulate(x)
    eroded_so_far = V - V0 + Vdep  # V = V0 + eroded - deposited
    ends, first = np.unique(x_f, return_index=True)  # both are functions of x_f, which only grows
    cum_e = np.interp(edges, ends, eroded_so_far[first], left=0.0, right=eroded_so_far[-1])
    cum_d = np.interp(edges, ends, Vdep[first], left=0.0, right=Vdep[-1])
    eroded, deposited = np.diff(cum_e), np.diff(cum_d)
    if result.summary.get("stopped"):
        deposited = deposited + at_rest(edges, x[-1], float(result.scenario.si().l), V[-1])
    return eroded, deposited


def at_rest(edges, x_end: float, l: float, V_end: float) -> np.ndarray:
    """The block at rest as the last deposit: its volume spread evenly over its length.

    Parameters
    ----------
    edges : array_like
        The bins' edges, path coordinates [m], increasing.
    x_end : float
        The centroid at rest [m].
    l : float
        The block's length [m].
    V_end : float
        Its volume at rest [m^3].

    Returns
    -------
    numpy.ndarray
        Per bin [m^3]: ``V_end`` times the share of ``[x_end - l/2, x_end + l/2]`` in the bin.
    """
    edges = np.asarray(edges, dtype=float)
    lo, hi = x_end - 0.5 * l, x_end + 0.5 * l
    overlap = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)
    return V_end * overlap / l


def along_from_table(Z, V0: float, x_f: float, x_end: float, V_end: float, l: float, stopped: bool, edges) -> tuple[np.ndarray, np.ndarray]:
    """:func:`modelled_along` from a member's zone table instead of its time series (the batch).

    The volumes eroded and deposited up to a position are those of the zone table at that
    end of the eroded ground (:func:`runout.entrainment.exchanged_along`), read at the bins'
    edges up to the furthest position reached ``x_f``; the block at rest is added by
    :func:`at_rest`.

    Parameters
    ----------
    Z : numpy.ndarray
        The member's zone table (:func:`runout.entrainment.zone_table`; no columns: a constant mass).
    V0 : float
        The initial volume [m^3].
    x_f, x_end : float
        The furthest centroid position reached and the centroid at the end [m].
    V_end : float
        The volume at the end [m^3].
    l : float
        The block's length [m].
    stopped : bool
        Whether it came to rest (the block is then the last deposit).
    edges : array_like
        The bins' edges [m], increasing.

    Returns
    -------
    eroded, deposited : numpy.ndarray
        Per bin [m^3].
    """
    from .entrainment import exchanged_along

    edges = np.asarray(edges, dtype=float)
    cum_e, cum_d = exchanged_along(Z, np.minimum(edges, x_f))
    eroded, deposited = float(V0) * np.diff(cum_e), float(V0) * np.diff(cum_d)
    if stopped:
        deposited = deposited + at_rest(edges, x_end, l, V_end)
    return eroded, deposited


def nearest_vertex(E, N, cE, cN) -> tuple[np.ndarray, np.ndarray]:
    """For each point ``(cE, cN)``, the path vertex nearest to it in plan and its distance.

    Parameters
    ----------
    E, N : array_like
        The path's vertices [m].
    cE, cN : array_like
        The points [m] (e.g. cell centres), of one shape.

    Returns
    -------
    index : numpy.ndarray of int
        The nearest vertex of each point.
    distance : numpy.ndarray
        Its plan distance [m].
    """
    from scipy.spatial import cKDTree

    tree = cKDTree(np.column_stack([np.asarray(E, float), np.asarray(N, float)]))
    d, k = tree.query(np.column_stack([np.ravel(cE), np.ravel(cN)]))
    return k.reshape(np.shape(cE)), d.reshape(np.shape(cE))


def observed_along(dod, source, E, N, s, edges) -> tuple[np.ndarray, np.ndarray]:
    """The volumes a DEM of difference shows eroded and deposited in each bin of path coordinate.

    Parameters
    ----------
    dod : runout.terrain.Grid
        The DEM of difference, after minus before [m] (NaN: nodata).
    source : numpy.ndarray of bool
        The source cells (left out: their change is the release), shaped like ``dod.values``.
    E, N, s : array_like
        The path's vertices in plan [m] and their path coordinates [m].
    edges : array_like
        The bins' edges [m], increasing.

    Returns
    -------
    eroded, deposited : numpy.ndarray
        Per bin [m^3], both >= 0: ``sum max(-dod, 0) dx dy`` and ``sum max(dod, 0) dx dy`` over
        the cells whose nearest vertex lies in the bin.
    """
    v = np.nan_to_num(dod.values, nan=0.0)
    keep = (v != 0.0) & ~np.asarray(source, dtype=bool)
    cE, cN = dod.centres()
    k, _d = nearest_vertex(E, N, cE[keep], cN[keep])
    at = np.asarray(s, dtype=float)[k]
    area = dod.dx * dod.dy
    edges = np.asarray(edges, dtype=float)
    eroded = np.histogram(at, edges, weights=np.maximum(-v[keep], 0.0) * area)[0]
    deposited = np.histogram(at, edges, weights=np.maximum(v[keep], 0.0) * area)[0]
    return eroded, deposited


def deposit_grid(result, path, dem) -> np.ndarray:
    """The thickness a run left on a DEM's cells [m]: along the path and at rest.

    The volume left per metre of path at each vertex (:func:`modelled_along` on the vertices'
    cells) is spread over the strip of the block's width ``w = Omega / l`` about the path:
    a cell whose centre lies within ``w / 2`` (in plan) of its nearest vertex gets the
    thickness ``q / w`` times ``ds / dh`` (per metre of plan).  On a raster of cells larger
    than ``w / 2`` some of the strip falls between centres: the volume on the grid is then
    not the modelled one (the docs give both).

    Parameters
    ----------
    result : runout.solver.Result
        The run.
    path : runout.paths.dem.DemPath
        Its DEM path (plan coordinates of the vertices ``E``, ``N``).
    dem : runout.terrain.Grid
        The DEM.

    Returns
    -------
    numpy.ndarray
        The thickness [m], shaped like ``dem.values`` (0 where nothing was left).
    """
    prof = result.scenario.profile()
    p = result.scenario.si()
    s = np.asarray(prof.s, dtype=float)
    mid = 0.5 * (s[1:] + s[:-1])
    cells = np.concatenate([[s[0] - 0.5 * (s[1] - s[0])], mid, [s[-1] + 0.5 * (s[-1] - s[-2])]])  # one bin per vertex
    _e, dep = modelled_along(result, cells)
    dh = np.gradient(np.asarray(prof.h, dtype=float))
    per_plan_m = dep / np.maximum(np.diff(cells) * np.abs(dh) / np.gradient(s), 1e-12)  # m^3 per metre of plan
    w = float(p.Omega) / float(p.l)
    cE, cN = dem.centres()
    k, d = nearest_vertex(path.E, path.N, cE, cN)
    return np.where(d <= 0.5 * w, per_plan_m[k] / w, 0.0)


def write_deposit(result, path, out: FsPath) -> FsPath:
    """Write ``deposit_<model>.tif``: :func:`deposit_grid` as a GeoTIFF on the DEM's grid.

    Parameters
    ----------
    result : runout.solver.Result
        The run.
    path : runout.paths.dem.DemPath
        Its DEM path.
    out : path
        The file.

    Returns
    -------
    pathlib.Path
        The file written (the DEM's CRS, none where the DEM has none).
    """
    from . import terrain
    from .io import write_geotiff

    dem = terrain.read_grid(path.dem, "DEM")
    return write_geotiff(FsPath(out), deposit_grid(result, path, dem), dem, "m",
                         f"thickness deposited by the {result.label} along the path and at rest (runout.balance)")


BIN_M = 50.0  # m: the length of path of one bin of the along-path balance (issue #30)


def observed_event(dem, dod, release, path, profile, bin_m: float = BIN_M) -> dict:
    """What a DEM of difference shows of an event: its runout, volumes and along-path balance.

    Each figure is measured from the grids as follows (the source: the cells where the
    release raster has a positive thickness; every volume is a sum of cells times the cell's
    area, outside the source):

    * ``crown_to_front_horizontal_m``: from the crown (the source's highest DEM cell) to the
      distal toe (the cell with a deposit, ``dod > 0``, farthest from the crown in plan), the
      horizontal distance between their centres [m];
    * ``fall_height_m``: the crown's elevation less the toe's [m];
    * ``entrained_m3``: the erosion, ``sum max(-dod, 0)``; ``deposited_m3``: the deposit,
      ``sum max(dod, 0)`` [m^3];
    * ``along_path_eroded_m3``, ``along_path_deposited_m3``: the same per bin of ``bin_m`` of
      the path's coordinate (:func:`observed_along`), from the path's first vertex, with the
      bins' edges in ``along_path_edges_m``.

    Parameters
    ----------
    dem, dod, release : runout.terrain.Grid
        The DEM [m], the DEM of difference [m] and the release thickness [m], on one grid.
    path : runout.paths.dem.DemPath
        The path (its vertices in plan, ``E``, ``N``).
    profile : runout.geometry.Profile
        Its profile (the vertices' path coordinates).
    bin_m : float, optional
        The bins' length along the path [m].

    Returns
    -------
    dict
        The figures above, by key (lists for the per-bin ones).
    """
    source = np.nan_to_num(release.values, nan=0.0) > 0.0
    v = np.nan_to_num(dod.values, nan=0.0)
    z = dem.values
    cE, cN = dem.centres()
    crown = int(np.argmax(np.where(source, z, -np.inf)))
    dist = np.hypot(cE - cE.flat[crown], cN - cN.flat[crown])
    toe = int(np.argmax(np.where((v > 0.0) & ~source, dist, -1.0)))
    area = dod.dx * dod.dy
    s = np.asarray(profile.s, dtype=float)
    edges = s[0] + bin_m * np.arange(int(np.ceil((s[-1] - s[0]) / bin_m)) + 1)
    ero, dep = observed_along(dod, source, path.E, path.N, s, edges)
    return {"crown_to_front_horizontal_m": float(dist.flat[toe]), "fall_height_m": float(z.flat[crown] - z.flat[toe]),
            "entrained_m3": float(np.sum(np.maximum(-v, 0.0)[~source]) * area), "deposited_m3": float(np.sum(np.maximum(v, 0.0)[~source]) * area),
            **dict(zip(BALANCE_KEYS, (edges.tolist(), ero.tolist(), dep.tolist())))}


# The along-path balance as an observation (a case's [observed] table, a catalogue event's keys):
# the bins' edges [m], the eroded and the deposited volume per bin [m^3], in this order.
BALANCE_KEYS = ("along_path_edges_m", "along_path_eroded_m3", "along_path_deposited_m3")
# The default error scale of one bin's volume [m^3] (--balance-sigma): 0.1 m of thickness, the
# order of a lidar DEM of difference's vertical error, over 5,000 m^2 (50 m of path by a 100 m
# wide flow).  A stated judgement, not fitted (docs/entrainment.md, the balance's likelihood).
BALANCE_SIGMA = 500.0


def check_balance(edges, eroded, deposited, where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An observed along-path balance, checked.

    Parameters
    ----------
    edges, eroded, deposited : sequence of float
        The bins' edges [m] (increasing, finite) and the volumes per bin [m^3] (finite, >= 0),
        one fewer than the edges.
    where : str
        What holds them (named in a message).

    Returns
    -------
    tuple of numpy.ndarray
        ``(edges, eroded, deposited)``.

    Raises
    ------
    runout.params.ParameterError
        A list that is not of numbers, edges that do not increase, lengths that do not match or
        a negative volume; the message names the key.
    """
    from .params import ParameterError

    out = []
    for key, v in zip(BALANCE_KEYS, (edges, eroded, deposited)):
        ok = isinstance(v, (list, tuple, np.ndarray)) and len(v) > 0 and all(isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool) for x in v)
        a = np.asarray(v, dtype=float) if ok else np.zeros(0)
        if not ok or not np.all(np.isfinite(a)):
            raise ParameterError(f"{where}: {key} must be a list of finite numbers; got {v!r:.80}")
        out.append(a)
    e, ero, dep = out
    if e.size < 2 or np.any(np.diff(e) <= 0.0):
        raise ParameterError(f"{where}: {BALANCE_KEYS[0]} must be at least two increasing path coordinates [m]")
    for key, a in zip(BALANCE_KEYS[1:], (ero, dep)):
        if a.size != e.size - 1:
            raise ParameterError(f"{where}: {key} has {a.size} values for {e.size - 1} bins (one fewer than {BALANCE_KEYS[0]})")
        if np.any(a < 0.0):
            raise ParameterError(f"{where}: {key} must be volumes >= 0 m3; got {a.min():g}")
    return e, ero, dep


def balance_loglik(obs_eroded, obs_deposited, eroded, deposited, sigma: float) -> np.ndarray:
    """The log likelihood of an observed along-path balance given a modelled one.

    Each bin's eroded and deposited volume is observed with an independent normal error of
    scale ``sigma`` about the model's,

        log L = sum_j [ log N(e_j^obs; e_j, sigma) + log N(d_j^obs; d_j, sigma) ],

    over the ``n`` bins (``2 n`` terms): ``-n log(2 pi sigma^2) - sum (r^2) / (2 sigma^2)``.

    Parameters
    ----------
    obs_eroded, obs_deposited : array_like
        The observed volumes per bin, ``(bins,)`` [m^3].
    eroded, deposited : array_like
        The modelled ones, ``(..., bins)`` [m^3] (NaN: no likelihood).
    sigma : float
        The error scale of one bin's volume [m^3], > 0.

    Returns
    -------
    numpy.ndarray
        The log likelihood, of the leading shape of ``eroded`` [-].
    """
    r2 = (np.asarray(eroded, float) - np.asarray(obs_eroded, float)) ** 2 + (np.asarray(deposited, float) - np.asarray(obs_deposited, float)) ** 2
    n = np.shape(obs_eroded)[-1]
    return -n * np.log(2.0 * np.pi * sigma * sigma) - 0.5 * np.sum(r2, axis=-1) / (sigma * sigma)
