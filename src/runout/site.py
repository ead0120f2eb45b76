"""A site from the GIS: a DEM and release polygons become a case folder (``runout site``, docs/gis.md).

The polygons (any format and CRS that GDAL reads) are reprojected to the DEM's CRS with pyproj
and rasterised onto its cells with ``rasterio.features.rasterize``: a cell belongs to a polygon
when its centre lies inside it. The release thickness comes from a field of the layer, from one
value for all, or from a failure surface (the DEM minus the surface, inside the polygons). The
folder holds ``case.toml`` (every parameter written out, from the parameter declaration), the
rasterised release (and erodible depth) as GeoTIFF with their QGIS styles, ``site.png`` and
``site.qgz`` (a QGIS project of them over the DEM's hillshade). It is built in a
temporary folder beside the target and moved into place whole, so a refusal leaves nothing
half-written.
"""

from __future__ import annotations

import math
import shutil
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from .casefile import CASE_FILE
from .params import ParameterError

# the fewest released cells a site takes: a block a cell or two long or wide is not resolved by the DEM
MIN_RELEASE_CELLS = 4
# the mark of a case folder written by runout site (a folder holding it may be written over)
SITE_MARK = "# A site written by `runout site`"
RELEASE_FILE, ERODIBLE_FILE, PICTURE = "release.tif", "erodible_depth.tif", "site.png"


@dataclass(frozen=True)
class Polygons:
    """The polygons of a vector layer, in the DEM's CRS.

    Parameters
    ----------
    geoms : tuple of shapely.Geometry
        The polygons [m, the DEM's CRS].
    values : tuple of float or None
        The field's value of each polygon (its unit, [m] for a thickness or a depth), None
        without a field.
    source : str
        The file and layer, for messages.
    """

    geoms: tuple
    values: tuple
    source: str


def read_polygons(path, dem, field: str | None = None, layer: str | None = None, what: str = "release layer") -> Polygons:
    """The polygons of a vector layer, reprojected to the DEM's CRS (pyogrio, pyproj).

    Parameters
    ----------
    path : path
        A GeoPackage, Shapefile, GeoJSON, or any layer GDAL reads.
    dem : runout.terrain.Grid
        The DEM (its CRS).
    field : str, optional
        The field to read from each polygon (a number).
    layer : str, optional
        The layer's name (default: the first).
    what : str, optional
        What the layer is, for messages.

    Returns
    -------
    Polygons
        The polygons and their values.

    Raises
    ------
    runout.params.ParameterError
        An unreadable file, an empty layer, a geometry that is not a polygon, a missing field
        or a value that is not a finite number, or CRSs that cannot be matched (one of the DEM
        and the layer has one, the other none).
    """
    import pyogrio
    import shapely

    name = f"{what} {str(path)!r}" + (f" (layer {layer!r})" if layer else "")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            meta, _, wkb, fields = pyogrio.raw.read(path, layer=layer)
    except Exception as exc:  # pyogrio raises its own error types for unreadable files
        raise ParameterError(f"{name} cannot be read: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
    geoms = shapely.from_wkb(wkb) if wkb is not None else np.array([], dtype=object)
    if len(geoms) == 0 or all(g is None or g.is_empty for g in geoms):
        raise ParameterError(f"{name} is empty: it has no feature with a geometry")
    kinds = {g.geom_type for g in geoms if g is not None}
    if not kinds <= {"Polygon", "MultiPolygon"}:
        raise ParameterError(f"{name}: its geometries must be polygons; it has {', '.join(sorted(kinds - {'Polygon', 'MultiPolygon'}))}")
    values = [None] * len(geoms)
    if field is not None:
        names = list(meta["fields"])
        if field not in names:
            raise ParameterError(f"{name} has no field {field!r}; its fields: {', '.join(names) or 'none'}")
        col = fields[names.index(field)]
        try:
            values = [float(v) for v in col]
        except (TypeError, ValueError):
            raise ParameterError(f"{name}: field {field!r} must be a number in every feature; got {list(col)[:5]!r}") from None
        bad = [k for k, v in enumerate(values) if not math.isfinite(v)]
        if bad:
            raise ParameterError(f"{name}: field {field!r} is not a finite number in feature {bad[0] + 1}")
    keep = [k for k, g in enumerate(geoms) if g is not None and not g.is_empty]
    geoms = [shapely.make_valid(geoms[k]) for k in keep]
    values = [values[k] for k in keep]
    return Polygons(tuple(_to_dem_crs(geoms, meta.get("crs"), dem, name)), tuple(values), name)


def _to_dem_crs(geoms, crs, dem, name: str) -> list:
    """The geometries reprojected from the layer's CRS to the DEM's (pyproj), densified first
    so that long straight edges follow the projection."""
    import shapely

    if (crs is None) != (dem.crs is None):
        has = f"the DEM has {'no CRS' if dem.crs is None else dem.crs.to_string()} and the layer {'none' if crs is None else crs}"
        raise ParameterError(f"{name}: {has}; give both a CRS (or neither) so that the polygons can be placed on the DEM")
    if crs is None:
        return list(geoms)
    from pyproj import CRS, Transformer

    src, dst = CRS.from_user_input(crs), CRS.from_user_input(dem.crs.to_wkt())
    if src.equals(dst):
        return list(geoms)
    tf = Transformer.from_crs(src, dst, always_xy=True)
    step = 0.25 * dem.cell
    out = []
    for g in geoms:
        if src.is_projected:
            g = shapely.segmentize(g, step)
        out.append(shapely.transform(g, lambda xy: np.stack(tf.transform(xy[:, 0], xy[:, 1]), axis=1)))
    return out


def rasterize(polys: Polygons, dem, value: float | None = None, what: str = "thickness", clip: bool = False) -> tuple[np.ndarray, float]:
    """The polygons burnt onto the DEM's cells (``rasterio.features.rasterize``, cell centres).

    Parameters
    ----------
    polys : Polygons
        The polygons in the DEM's CRS, with their values (or ``value`` for all).
    dem : runout.terrain.Grid
        The DEM.
    value : float, optional
        One value for every polygon [m], in place of the field's.
    what : str, optional
        What the value is ("thickness", "depth"), for messages.
    clip : bool, optional
        Leave out the parts outside the DEM (and say how much); else refuse them.

    Returns
    -------
    grid : numpy.ndarray
        The value of each cell [m], 0 outside the polygons, rows north first.
    outside : float
        The polygons' area outside the DEM [m^2] (0 unless ``clip``).

    Raises
    ------
    runout.params.ParameterError
        A value that is not positive, polygons that overlap with other values, a polygon
        outside the DEM (unless ``clip``).
    """
    import shapely
    from rasterio import features
    from rasterio.transform import from_origin

    values = [value] * len(polys.geoms) if value is not None else list(polys.values)
    for k, v in enumerate(values):
        if v is None or not v > 0:
            raise ParameterError(f"{polys.source}: the {what} must be > 0 m; polygon {k + 1} has {v!r}")
    _refuse_conflicts(polys.geoms, values, polys.source, what)
    ny, nx = dem.values.shape
    W, E, S, N = dem.extent
    box = shapely.box(W, S, E, N)
    whole = shapely.union_all(list(polys.geoms))
    outside = float(shapely.difference(whole, box).area)
    if outside > 0 and not clip:
        b = whole.bounds
        raise ParameterError(f"{polys.source}: {outside:.6g} m2 of it lie outside the DEM (polygons E {b[0]:.1f} to {b[2]:.1f}, N {b[1]:.1f} to "
                             f"{b[3]:.1f} m; DEM E {box.bounds[0]:g} to {box.bounds[2]:g}, N {box.bounds[1]:g} to {box.bounds[3]:g} m)")
    transform = from_origin(dem.x0, dem.y0, dem.dx, dem.dy)
    grid = features.rasterize(list(zip(polys.geoms, values)), out_shape=(ny, nx), transform=transform, fill=0.0, dtype="float64")
    return grid, outside


def _refuse_conflicts(geoms, values, source: str, what: str) -> None:
    """Refuse two polygons that overlap (over more than a point or a line) with different values."""
    import shapely

    tree = shapely.STRtree(list(geoms))
    for i, j in zip(*tree.query(list(geoms), predicate="intersects")):
        if i < j and values[i] != values[j] and shapely.intersection(geoms[i], geoms[j]).area > 0:
            raise ParameterError(f"{source}: polygons {i + 1} and {j + 1} overlap with different {what} values ({values[i]:g} and {values[j]:g} m); "
                                 f"make them meet without overlapping, or give them one {what}")


def release_thickness(polys: Polygons, dem, thickness: float | None = None, surface=None) -> np.ndarray:
    """The release thickness on the DEM's cells: the field's, ``thickness``, or the DEM minus a failure surface.

    Parameters
    ----------
    polys : Polygons
        The release polygons in the DEM's CRS.
    dem : runout.terrain.Grid
        The DEM [m].
    thickness : float, optional
        One thickness for every polygon [m].
    surface : runout.terrain.Grid, optional
        The failure surface [m] on the DEM's grid: the thickness is the DEM minus it, inside
        the polygons.

    Returns
    -------
    numpy.ndarray
        The thickness of each cell [m], 0 outside the release.

    Raises
    ------
    runout.params.ParameterError
        Every refusal of :func:`rasterize`; a release over the DEM's nodata; a failure surface
        above the DEM; fewer than :data:`MIN_RELEASE_CELLS` released cells.
    """
    if surface is not None:
        inside, _ = rasterize(polys, dem, value=1.0)
        inside = inside > 0
        with np.errstate(invalid="ignore"):
            t = np.where(inside, dem.values - surface.values, 0.0)
        above = inside & np.isfinite(t) & (t < 0)
        if above.any():
            r, c = (int(a) for a in np.argwhere(above)[0])
            raise ParameterError(f"{surface.source}: the failure surface lies {-t[r, c]:.3g} m above the DEM at row {r + 1}, column {c + 1} "
                                 f"inside the release ({int(above.sum())} cells): the thickness (DEM minus surface) must be >= 0 m")
        bad = inside & ~np.isfinite(surface.values)
        if bad.any():
            raise ParameterError(f"{surface.source}: nodata under {int(bad.sum())} cells of the release")
    else:
        t = rasterize(polys, dem, value=thickness)[0]
        inside = t > 0
    nodata = inside & ~np.isfinite(dem.values)
    if nodata.any():
        r, c = (int(a) for a in np.argwhere(nodata)[0])
        raise ParameterError(f"{polys.source}: {int(nodata.sum())} released cells lie over nodata of {dem.source} (the first at row {r + 1}, "
                             f"column {c + 1}): the terrain under a release must be known")
    t = np.where(np.isfinite(t), t, 0.0)
    n = int(np.sum(t > 0))
    if n < MIN_RELEASE_CELLS:
        area = sum(g.area for g in polys.geoms)
        raise ParameterError(f"{polys.source}: the release covers {n} cell{'s' if n != 1 else ''} of {dem.dx:g} x {dem.dy:g} m "
                             f"({area:.6g} m2 of polygons): the DEM is too coarse for it; a site needs at least {MIN_RELEASE_CELLS} cells "
                             "(a finer DEM, or a larger release)")
    return t


@dataclass(frozen=True)
class SiteRequest:
    """What ``runout site`` is given (the command's options).

    Parameters
    ----------
    dem : path
        The DEM (a raster in a projected CRS, metres).
    release : path
        The release polygons (a vector file).
    thickness_field : str, optional
        The release layer's field of thickness [m].
    thickness : float, optional
        One thickness for every release polygon [m].
    surface : path, optional
        A failure surface on the DEM's grid [m]: the thickness is the DEM minus it.
    erodible : path, optional
        Polygons of erodible ground.
    depth_field : str, optional
        The erodible layer's field of depth [m].
    layer, erodible_layer : str, optional
        The layers' names in their files (default: the first).
    """

    dem: str
    release: str
    thickness_field: str | None = None
    thickness: float | None = None
    surface: str | None = None
    erodible: str | None = None
    depth_field: str | None = None
    layer: str | None = None
    erodible_layer: str | None = None


def _inputs(req: SiteRequest):
    """The DEM, the release thickness [m] and the erodible depth [m] (or None) of a request, every input checked."""
    from . import terrain
    from .paths.dem import on_grid_of

    given = [k for k in ("thickness_field", "thickness", "surface") if getattr(req, k) is not None]
    if len(given) != 1:
        raise ParameterError("give the release thickness one way: --thickness-field F (a field of the layer), --thickness T [m] or --surface SURF.tif"
                             + (f"; got {', '.join('--' + k.replace('_', '-') for k in given)}" if given else ""))
    if (req.erodible is None) != (req.depth_field is None):
        raise ParameterError("--erodible and --depth-field go together: the erodible polygons and their field of depth [m]")
    dem = terrain.read_grid(req.dem, "DEM")
    polys = read_polygons(req.release, dem, req.thickness_field, req.layer)
    surface = None
    if req.surface is not None:
        surface = terrain.read_grid(req.surface, "failure surface")
        on_grid_of(surface, dem)
    t = release_thickness(polys, dem, req.thickness, surface)
    depth, outside = None, 0.0
    if req.erodible is not None:
        from .entrainment import DEPTH_MAX

        ep = read_polygons(req.erodible, dem, req.depth_field, req.erodible_layer, "erodible layer")
        too_deep = [k for k, v in enumerate(ep.values) if v > DEPTH_MAX]
        if too_deep:
            raise ParameterError(f"{ep.source}: polygon {too_deep[0] + 1} has a depth of {ep.values[too_deep[0]]:g} m; depths must be in (0, {DEPTH_MAX:g}] m")
        depth, outside = rasterize(ep, dem, what="depth", clip=True)
        depth = np.where(np.isfinite(dem.values), depth, 0.0)
    return dem, polys, t, depth, outside


def write_site(req: SiteRequest, out, command: str = "runout site") -> dict:
    """Write a case folder from a DEM and release polygons (module docstring; docs/gis.md).

    Parameters
    ----------
    req : SiteRequest
        The inputs.
    out : path
        The case folder: new, empty, or one that ``runout site`` wrote before (replaced whole).
    command : str, optional
        The command line, for the case file's header.

    Returns
    -------
    dict
        ``volume_m3`` [m^3], ``cells`` and ``area_m2`` [m^2] of the release, ``thickness_m``
        (least and greatest [m]), the block (``l`` [m], ``H`` [m], ``Omega`` [m^2]), the path's
        length ``path_m`` [m], ``erodible_cells`` and ``erodible_outside_m2`` [m^2], ``case``
        (the case file) and ``written`` (the files).

    Raises
    ------
    runout.params.ParameterError
        Any bad input (one line); nothing is then written.
    """
    out = FsPath(out)
    _check_target(out)
    dem, polys, t, depth, outside = _inputs(req)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = FsPath(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        info = _write_folder(req, tmp, dem, polys, t, depth, outside, command)
        if out.exists():
            old = out.with_name(f".{out.name}.old.{tmp.name}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    info["case"] = str(out / CASE_FILE)
    info["written"] = [str(out / FsPath(f).name) for f in info["written"]]
    return info


def _check_target(out: FsPath) -> None:
    """Refuse a target that is a file, or a folder with other files than a site's."""
    if out.exists() and not out.is_dir():
        raise ParameterError(f"{str(out)!r} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        case = out / CASE_FILE
        if not (case.is_file() and SITE_MARK in case.read_text(errors="replace").splitlines()[:3]):
            raise ParameterError(f"{str(out)!r} is a folder with other files than a site's (no {CASE_FILE} written by runout site): "
                                 "give a new or empty folder")


def _write_folder(req: SiteRequest, tmp: FsPath, dem, polys, t, depth, outside: float, command: str) -> dict:
    """The files of a site in ``tmp``: the rasters, ``case.toml`` (read back as a check) and ``site.png``."""
    from dataclasses import asdict

    from . import io, provenance
    from .casefile import load_toml
    from .maps import MapSettings
    from .params import Params
    from .paths import from_table, parametric_kind
    from .plots import plot_site
    from .scenario import Scenario

    written = [io.write_geotiff(tmp / RELEASE_FILE, t, dem, "m", f"release thickness rasterised from {FsPath(req.release).resolve()}")]
    table = {"kind": "dem", "dem": str(FsPath(req.dem).resolve()), "release": RELEASE_FILE, "curvature": True}
    if depth is not None:
        written.append(io.write_geotiff(tmp / ERODIBLE_FILE, depth, dem, "m", f"erodible depth rasterised from {FsPath(req.erodible).resolve()}"))
        table["erodible_depth"] = ERODIBLE_FILE
    path, block = from_table(table, f"the site's [path]", tmp, parametric_kind()())
    scenario = Scenario(path, Params.from_mapping(block))
    volume = float(t.sum() * dem.dx * dem.dy)
    source = "thickness field " + repr(req.thickness_field) if req.thickness_field else (
        f"thickness {req.thickness:g} m" if req.thickness is not None else f"the DEM minus the failure surface {req.surface}")
    origin = {k: f"from the release raster {RELEASE_FILE} (runout reads it there)" if k in block else "default (runout params)" for k in scenario.values}
    header = [f"{command}", f"release: {FsPath(req.release).resolve()}, {source}: {volume:.6g} m3 over {int(np.sum(t > 0))} cells of {dem.dx:g} x {dem.dy:g} m"]
    intro = [SITE_MARK, "# Every parameter is written out with its origin; edit any of them. The block (l, H, Omega) comes",
             "# from the release raster, so those lines are comments. `runout run case.toml` (or the folder) runs it."]
    text = provenance.inputs_toml(scenario, origin, header, root=tmp, from_path=block, intro=intro)
    text += "\n[map]  # the settings of runout map (docs/maps.md), at their defaults\n"
    text += "".join(f"{k} = {provenance.toml_value(v)}\n" for k, v in asdict(MapSettings()).items())
    (tmp / CASE_FILE).write_text(text)
    written.append(tmp / CASE_FILE)
    load_toml(tmp / CASE_FILE)  # it reads back (a check of the writer)
    written.append(plot_site(scenario, volume, tmp / PICTURE, f"site: {FsPath(req.release).name} on {FsPath(req.dem).name}"))
    from . import styles

    layers = [styles.raster_layer(f) for f in written if f.suffix == ".tif"] + [styles.raster_layer(req.dem, hillshade=True)]
    written.append(styles.write_project(tmp / "site.qgz", f"runout site {FsPath(req.release).name}", layers, None if dem.crs is None else dem.crs.to_wkt()))
    p = scenario.params
    return {"volume_m3": volume, "cells": int(np.sum(t > 0)), "area_m2": float(np.sum(t > 0) * dem.dx * dem.dy),
            "thickness_m": [float(t[t > 0].min()), float(t.max())], "block": {"l": p.l, "H": p.H, "Omega": p.Omega},
            "path_m": float(scenario.profile().s[-1]), "erodible_cells": 0 if depth is None else int(np.sum(depth > 0)),
            "erodible_outside_m2": outside, "crs": None if dem.crs is None else dem.crs.to_string(), "written": [str(w) for w in written]}
