"""The files of a hazard map: GeoTIFF rasters, zones and paths as GeoPackages, a figure, map.json."""

from __future__ import annotations

import warnings
from pathlib import Path as FsPath

import numpy as np

from .. import outcome
from ..io import RASTER_NODATA, json_text, write_geotiff
from .route import END_EDGE, END_FLOOR, END_NODATA, END_STEPS, END_WORDS

NODATA = RASTER_NODATA


def _write_raster(path: FsPath, values: np.ndarray, dem, units: str, meaning: str) -> FsPath:
    """A float32 GeoTIFF on the DEM's grid and CRS, LZW-compressed, ``nodata`` set, units in its tags (:func:`runout.io.write_geotiff`)."""
    return write_geotiff(path, values, dem, units, meaning, NODATA)


def zone_polygons(p: np.ndarray, dem, levels) -> list[tuple[float, object]]:
    """Polygons of ``p >= level`` for each level, as shapely geometries.

    Made with ``rasterio.features.shapes`` on the DEM's cells.

    Parameters
    ----------
    p : ndarray
        The probability of reach of each cell [-], on the DEM's grid.
    dem : runout.terrain.Grid
        The DEM (its transform).
    levels : sequence of float
        The probabilities of the zones' edges [-], in (0, 1].

    Returns
    -------
    list of tuple
        ``(level, geometry)`` pairs, the geometry in the DEM's CRS [m].
    """
    import shapely
    from rasterio import features
    from rasterio.transform import from_origin

    transform = from_origin(dem.x0, dem.y0, dem.dx, dem.dy)
    out = []
    for level in levels:
        mask = np.isfinite(p) & (p >= level)
        if not mask.any():
            continue
        polys = [shapely.geometry.shape(geom) for geom, v in features.shapes(mask.astype(np.uint8), mask=mask, transform=transform) if v == 1]
        out.append((float(level), shapely.union_all(polys)))
    return out


def percentile_of_histogram(hist: np.ndarray, edges: np.ndarray, q: float) -> np.ndarray:
    """The ``q``-th percentile of values binned in histograms, linear within its bin.

    Bin ``k`` of ``hist[..., k]`` runs from ``edges[k]`` to ``edges[k + 1]``.

    Parameters
    ----------
    hist : ndarray
        The counts, the bins on the last axis.
    edges : ndarray
        The bins' edges (the values' unit: [m/s], [s]).
    q : float
        The percentile [%], 0-100.

    Returns
    -------
    ndarray
        The percentile of each histogram (the values' unit); NaN where a histogram is empty.
    """
    n = hist.sum(axis=-1)
    cum = np.cumsum(hist, axis=-1)
    target = q / 100.0 * n
    k = np.minimum((cum < target[..., None]).sum(axis=-1), hist.shape[-1] - 1)
    below = np.take_along_axis(cum, k[..., None], axis=-1)[..., 0] - np.take_along_axis(hist, k[..., None], axis=-1)[..., 0]
    inside = np.take_along_axis(hist, k[..., None], axis=-1)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.clip(np.where(inside > 0, (target - below) / inside, 0.0), 0.0, 1.0)
    value = edges[k] + f * (edges[k + 1] - edges[k])
    return np.where(n > 0, value, np.nan)


def percentile_raster(shape, cells: np.ndarray, hist: np.ndarray, edges: np.ndarray, q: float, block: int = 1 << 16) -> np.ndarray:
    """A percentile raster from the histogram rows of some cells.

    :func:`percentile_of_histogram` of the rows ``hist`` of the flat cells ``cells``, as a
    raster of ``shape`` (NaN elsewhere), a block of rows at a time (so its temporaries stay
    small on a large grid).

    Parameters
    ----------
    shape : tuple
        The grid's shape.
    cells : numpy.ndarray
        Flat indices of the cells with a histogram row.
    hist : numpy.ndarray
        Their histograms, a row each (members per bin).
    edges : numpy.ndarray
        The bins' edges [the values' unit].
    q : float
        The percentile, 0 to 100.
    block : int
        Rows at a time.

    Returns
    -------
    numpy.ndarray
        The percentile per cell [the values' unit], NaN where no member reached it.
    """
    out = np.full(int(np.prod(shape)), np.nan)
    for a in range(0, cells.size, block):
        out[cells[a:a + block]] = percentile_of_histogram(hist[a:a + block], edges, q)
    return out.reshape(shape)


def write_outputs(request, out: FsPath, reach, deposit, hists, rows, why, sample, timings) -> dict:
    """Every output of the map in ``out`` (docs/maps.md); returns map.json's content.

    The rasters every solver's map writes (``p_reach``, ``p_deposit`` and the percentiles of
    ``request.QUANTITIES``), the zones, the figure, map.json and the provenance; the solver's
    own files and map.json's entries come from ``request.outputs``.

    Parameters
    ----------
    request : runout.maps.MapRun
        The map.
    out : Path
        Its folder.
    reach, deposit : numpy.ndarray
        Members that reached each cell, on the way and at rest [-].
    hists : tuple
        ``(cells, by_key)``: the flat cells any member reached, and the histogram of each
        quantity of ``request.QUANTITIES`` by its key (a row per cell).
    rows : dict
        A column per member output (``end_code`` -1: did not run).
    why : dict
        Each member that did not run (a routed map: got no path) or failed (a flow map): why.
    sample : list
        ``(member, E, N)`` of the paths written to paths.gpkg.
    timings : dict
        The run's timings.

    Returns
    -------
    dict
        map.json's content, and ``written``.
    """
    import shapely
    from pyogrio.raw import write

    dem = request.dem
    ran = rows["end_code"] >= 0
    failed = request.failed(rows)  # not counted in the fractions
    n_run = int(np.sum(ran & ~failed))
    with np.errstate(invalid="ignore", divide="ignore"):
        p_reach = np.where(np.isfinite(dem.values), reach / n_run if n_run else np.nan, np.nan)
        p_deposit = np.where(np.isfinite(dem.values), deposit / n_run if n_run else np.nan, np.nan)
    written = [
        _write_raster(out / "p_reach.tif", p_reach, dem, "1", request.MEANINGS["p_reach"]),
        _write_raster(out / "p_deposit.tif", p_deposit, dem, "1", request.MEANINGS["p_deposit"]),
    ]
    cells, by_key = hists
    shape = dem.values.shape
    for q in request.QUANTITIES:
        for pc in q.percentiles:
            written.append(_write_raster(out / f"{q.stem}_p{pc}.tif", percentile_raster(shape, cells, by_key[q.key], q.edges, pc), dem, q.unit,
                                         f"P{pc} over the members that reach the cell of {request.MEANINGS[q.stem]} (bins of about 15 %)"))
    crs = None if dem.crs is None else dem.crs.to_wkt()
    zones = zone_polygons(p_reach, dem, request.settings.levels)
    gz = out / "zones.gpkg"
    if gz.exists():
        gz.unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a DEM without a CRS gives GeoPackages without one (map.json says so)
        if zones:
            write(gz, shapely.to_wkb(np.array([g for _, g in zones], dtype=object)), [np.array([q for q, _ in zones])], ["p_reach_min"],
                  geometry_type="MultiPolygon" if any(g.geom_type == "MultiPolygon" for _, g in zones) else "Polygon", crs=crs, layer="zones",
                  driver="GPKG", promote_to_multi=True)
        else:
            write(gz, shapely.to_wkb(np.array([], dtype=object)), [np.array([], dtype=float)], ["p_reach_min"], geometry_type="MultiPolygon", crs=crs,
                  layer="zones", driver="GPKG")
    written.append(gz)
    files, entries, notes = request.outputs(out, rows, why, sample, failed, crs)
    written += files
    if request.dem.crs is None:
        notes.insert(0, "the DEM has no CRS: the rasters and GeoPackages carry none (coordinates are the DEM's own, in metres)")
    notes += request.rate_note()
    result = {
        "case": request.case, "model": request.model, "solver": request.SOLVER, **entries.pop("head", {}), "n": request.n, "seed": request.seed,
        "members_run": n_run, "failed": int(failed.sum()), **entries,
        "cells": {"reached_any": int(np.sum(reach > 0)), "shape": list(dem.values.shape), "cell_m": dem.cell},
        "crs": None if dem.crs is None else dem.crs.to_string(), "timings": timings, "notes": notes,
    }
    from ..plots.maps import plot_map

    written.append(plot_map(request, p_reach, zones, out / "map.png"))
    (out / "map.json").write_text(json_text(result, indent=2))
    written += _provenance(request, out)
    written += styled_outputs(request, out, written)
    result["written"] = [str(w) for w in written] + [str(out / "map.json")]
    return result


def styled_outputs(request, out: FsPath, written: list) -> list[FsPath]:
    """The map's outputs that open styled (docs/gis.md): styles in the GeoPackages, ``map.qgz``, ``report.html``.

    The zones' and paths' styles go into their GeoPackages' ``layer_styles``; ``map.qgz`` holds
    the zones, the paths, ``p_reach``, the other rasters (hidden) and the DEM's hillshade at the
    bottom.

    Parameters
    ----------
    request : runout.maps.MapRun
        The map.
    out : Path
        Its folder.
    written : list of Path
        The files written so far (the rasters, GeoPackages, ``map.png``).

    Returns
    -------
    list of Path
        ``map.qgz`` and ``report.html``.
    """
    import json

    from .. import styles
    from ..paths import dem_cut_of

    crs = None if request.dem.crs is None else request.dem.crs.to_wkt()
    names = {FsPath(w).name: FsPath(w) for w in written}
    layers = [styles.vector_layer(out / "zones.gpkg", "zones", "Polygon", styles.zones_renderer(request.settings.levels), crs)]
    if "paths.gpkg" in names:
        layers.append(styles.vector_layer(out / "paths.gpkg", "paths", "Line", styles.lines_renderer(), crs))
    tifs = sorted((w for w in names.values() if w.suffix == ".tif"), key=lambda w: w.stem != "p_reach")
    layers += [styles.raster_layer(t, visible=t.stem == "p_reach") for t in tifs]
    cut = dem_cut_of(request.scenario.path)
    if cut is not None:
        layers.append(styles.raster_layer(cut.dem, hillshade=True))
    files = [styles.write_project(out / "map.qgz", f"runout map {request.case}", layers, crs)]
    info = json.loads((out / "map.json").read_text())
    summary = {k: v for k, v in info.items() if not isinstance(v, (dict, list))}
    sections = {"Summary": summary, **{k.replace("_", " ").capitalize(): v for k, v in info.items() if isinstance(v, dict)},
                "Notes": {str(k + 1): n for k, n in enumerate(info.get("notes", []))}}
    prov = out / "provenance.json"
    if prov.exists():
        sections["Provenance"] = json.loads(prov.read_text())
    files.append(styles.write_report(out / "report.html", f"runout map {request.case}", out / "map.png", sections))
    return files


def routed_outputs(request, out: FsPath, rows, why, sample, failed, crs):
    """The routed map's own outputs: ``paths.gpkg``, and its entries and notes of map.json.

    Parameters
    ----------
    request : runout.maps.MapRun
        The map.
    out : Path
        Its folder.
    rows : dict
        A column per member output (``end_code`` -1: no path).
    why : dict
        Each member without a path: why.
    sample : list
        ``(member, E, N)`` of the paths written to paths.gpkg.
    failed : numpy.ndarray of bool
        The members that ran and failed.
    crs : str or None
        The DEM's CRS as WKT.

    Returns
    -------
    tuple
        ``(files, entries, notes)``: the files written, map.json's entries (``head``: those
        that come after the model) and its notes.
    """
    import shapely
    from pyogrio.raw import write

    gp = out / "paths.gpkg"
    if gp.exists():
        gp.unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a DEM without a CRS gives GeoPackages without one (map.json says so)
        by_member = {int(m): i for i, m in enumerate(rows["member"])}
        lines = [shapely.LineString(np.stack([E, N], axis=1)) for _, E, N in sample]
        codes = np.array([int(rows["end_code"][by_member[m]]) for m, _, _ in sample], dtype=np.int64)
        ends = np.array([END_WORDS.get(int(rows["route_end"][by_member[m]]), "the case's path") for m, _, _ in sample], dtype=object)
        write(gp, shapely.to_wkb(np.array(lines, dtype=object)), [np.array([m for m, _, _ in sample], np.int64), codes, ends],
              ["member", "end_code", "route_end"], geometry_type="LineString", crs=crs, layer="paths", driver="GPKG")
    ran = rows["end_code"] >= 0
    codes = rows["end_code"][ran]
    route_end = rows["route_end"][ran]
    notes = _notes(request, codes, route_end, int(failed.sum()), why)
    held, note = held_at_start(codes[~failed[ran]], "the blocks at their start points on the release",
                               f"runout run {request.case} --model {request.model}, which gives the forces at the start,")
    notes += note
    left_grid = (codes == outcome.OFF_PATH) & np.isin(route_end, [END_EDGE, END_NODATA])
    entries = {
        "head": {"paths": request.paths},
        "no_path": {str(k): v for k, v in sorted(why.items())[:50]}, "no_path_count": len(why),
        "stopped": int(np.sum(rows["stopped"])), "not_started": held,
        "end_codes": {outcome.MESSAGES[int(k)].split(" (")[0] or str(int(k)): int(np.sum(codes == k)) for k in np.unique(codes)},
        "left_grid_unstopped": int(left_grid.sum()),
        "route_ends": {END_WORDS[int(k)]: int(np.sum(route_end == k)) for k in np.unique(route_end) if int(k) in END_WORDS},
        "settings": {**{k: getattr(request.settings, k) for k in request.settings.__dataclass_fields__}, "spacing_m": request.spacing,
                     "smooth": request.smooth, "smooth_z": request.smooth_z, "runup_length_m": request.runup[0], "runup_height_m": request.runup[1]},
        "materials": request.spec_raw, "block": {k: request.scenario.values[k] for k in ("l", "H", "Omega")},
    }
    if request.erodible is not None or request.scenario.entrainment:
        got = rows["entrained_m3"][ran]
        entries["entrainment"] = {"erodible_depth": getattr(request.erodible, "source", None), "saturated": bool(getattr(request, "erodible_saturated", False)),
                                  "members_that_entrained": int(np.sum(got > 0)),
                                  "entrained_m3_p10_p50_p90": [float(q) for q in np.percentile(got, [10, 50, 90])] if got.size else None}
    return [gp], entries, notes


def held_at_start(codes: np.ndarray, covers: str, command: str) -> tuple[int, list[str]]:
    """The members held at their start, and the note that says so when none moved.

    A member did not start where its end code is one of :data:`runout.outcome.NOT_STARTED`
    (the start rule held it, :func:`runout.outcome.rest_rule`); when every member that ran
    is such a one, ``p_reach`` maps no motion, only where the members started.

    Parameters
    ----------
    codes : numpy.ndarray of int
        The end codes of the members that ran and did not fail (:data:`runout.outcome.MESSAGES`).
    covers : str
        What ``p_reach`` then covers (the routed blocks at their start, the flows' release).
    command : str
        The command that runs one member alone, for the note.

    Returns
    -------
    tuple
        ``(count, notes)``: the members held at their start [-], and a one-item list of the
        note when none moved (else empty).
    """
    held = np.isin(codes, outcome.NOT_STARTED)
    if not held.any() or not held.all():
        return int(held.sum()), []
    why = "; ".join(dict.fromkeys(outcome.MESSAGES[int(c)] for c in codes))
    return int(held.sum()), [f"no member moved: all {int(held.sum())} were held at their start ({why}), so p_reach and p_deposit cover "
                             f"only {covers}, not a runout ({command} runs one alone)"]


def _notes(request, codes, route_end, n_failed: int, why: dict) -> list[str]:
    """map.json's notes: a posterior predictive's errors (and its between-site term), a DEM without a CRS, members that failed or got no path, and where
    ``p_reach`` is a lower bound (blocks still moving at the end of a walk that was cut: at the
    grid's edge or nodata, at ``max_points``, or at the run-up's end)."""
    notes = []
    if request.spec.posterior is not None:  # the routed map's posterior predictive
        bs = request.between_site
        notes.append("a posterior predictive: each member's front and deposit move by its observation error, L (10^eps - 1) along its path; "
                     + (bs.text() if bs is not None else "between-site tau not included (--no-between-site): sigma only"))
    moving = codes == outcome.OFF_PATH
    left_grid = moving & np.isin(route_end, [END_EDGE, END_NODATA])
    if left_grid.any():
        notes.append(f"{int(left_grid.sum())} members reached the end of a path that met the grid's edge or nodata before they stopped: "
                     "their footprints end there, so p_reach near the edge is a lower bound")
    steps = moving & (route_end == END_STEPS)
    if steps.any():
        notes.append(f"{int(steps.sum())} members reached the end of a walk cut at max_points = {request.settings.max_points} points "
                     "before they stopped: their footprints end there, so p_reach there is a lower bound (raise [map] max_points)")
    floor = moving & (route_end == END_FLOOR)
    if floor.any():
        notes.append(f"{int(floor.sum())} members reached the end of a walk's run-up (runup_length = {request.runup[0]:g} m, "
                     f"runup_height = {request.runup[1]:g} m) before they stopped: p_reach there is a lower bound (raise them in [path])")
    if n_failed:
        notes.append(f"{n_failed} members failed ({outcome.MESSAGES[outcome.FAILED]}): they have no footprint and are not counted in the fractions")
    if why:
        notes.append(f"{len(why)} members got no path (their reasons are in map.json 'no_path') and are not counted in the fractions")
    return notes


def _provenance(request, out: FsPath) -> list[FsPath]:
    """``inputs.toml`` (the base scenario the members vary, each value's origin) and
    ``provenance.json`` (the map's name, settings and materials), as a run folder has
    (:func:`runout.provenance.write_for_scenario`)."""
    from dataclasses import asdict

    from .. import provenance

    header = [f"runout map {request.case}: {request.n} members of {request.model} {request.label}, seed {request.seed}, "
              f"map {request.name}; each member's materials come from the [materials] of provenance.json over this base scenario"]
    files = []
    post = request.spec_raw.get("posterior")
    if post:
        from ..inference.outputs import SAMPLES

        files.append(FsPath(post) / SAMPLES)
    extra = {"map": {"name": request.name, "solver": request.SOLVER, "settings": asdict(request.settings), "paths": request.paths, "model": request.model, "n": request.n,
                     "seed": request.seed}, "materials": request.spec_raw}
    return provenance.write_for_scenario(out, request.case, request.overrides, request.scenario, header, files, extra=extra)
