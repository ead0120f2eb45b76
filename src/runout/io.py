"""File input and output in one place: TOML case and spec files, time-series CSV, JSON, Parquet tables.

Each reader names the file in its errors (:class:`runout.params.ParameterError`), so the
command line reports one line and exit status 2.
"""

from __future__ import annotations

import csv
import json
import tomllib
from pathlib import Path as FsPath

import numpy as np

from .params import ParameterError

# the columns of a run's time series and their units
TIMESERIES_COLUMNS = (("t", "s"), ("x", "m"), ("v", "m/s"), ("a", "m/s^2"), ("s_b", "m"), ("s_s", "m"), ("H", "m"), ("r", "-"), ("phase", "-"),
                      ("at_bound", "-"), ("Ep", "J"), ("Ek", "J"), ("Egt", "J"), ("Ecoll", "J"), ("Efr", "J"),
                      ("Ejoin", "J"), ("Ein", "J"), ("Edep", "J"), ("V", "m^3"), ("Vdep", "m^3"), ("m", "kg"))


def read_toml(path, what: str = "case file") -> dict:
    """The mapping in a TOML file.

    Parameters
    ----------
    path : path
        The file (UTF-8).
    what : str, optional
        The kind of file, for the errors ("case file", "ensemble spec", ...).

    Returns
    -------
    dict
        The file's tables and values.

    Raises
    ------
    runout.params.ParameterError
        A missing, unreadable or non-UTF-8 file, or invalid TOML (the message names the file).
    """
    path = FsPath(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise ParameterError(f"{what} {str(path)!r} not found") from None
    except IsADirectoryError:
        raise ParameterError(f"{what} {str(path)!r} is a directory, not a file") from None
    except PermissionError:
        raise ParameterError(f"{what} {str(path)!r} cannot be read (permission denied)") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{what} {str(path)!r} is not UTF-8 text (TOML files are UTF-8): byte {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {str(path)!r} is not valid TOML: {exc}") from None


def read_profile_csv(path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """A terrain profile from a CSV file with the header ``x,z`` or ``x,z,erodible_depth``.

    ``x`` is the horizontal distance and ``z`` the elevation [m], ``x`` strictly increasing,
    at least two points, every value finite; the optional third column is the depth of
    erodible material at each point [m] (:func:`runout.entrainment.zones_from_depth`).

    Parameters
    ----------
    path : path
        The CSV file.

    Returns
    -------
    x : ndarray
        Horizontal distance [m].
    z : ndarray
        Elevation [m].
    depth : ndarray or None
        Erodible depth [m], None without the column.

    Raises
    ------
    runout.params.ParameterError
        A missing or unreadable file, a wrong header, a line that is not numbers, a value not
        finite, a negative depth, fewer than two points, or ``x`` not strictly increasing (the
        message names the file and the line).
    """
    from .entrainment import DEPTH_COLUMN

    path = FsPath(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ParameterError(f"profile file {str(path)!r} not found") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ParameterError(f"profile file {str(path)!r} cannot be read: {exc}") from None
    rows = [r for r in csv.reader(text.splitlines()) if r and any(c.strip() for c in r)]
    header = [c.strip().lower() for c in rows[0]] if rows else []
    if header not in (["x", "z"], ["x", "z", DEPTH_COLUMN]):
        raise ParameterError(f"profile file {str(path)!r}: the first line must be the header 'x,z' (horizontal distance, elevation in m), "
                             f"or 'x,z,{DEPTH_COLUMN}' (and the depth of erodible material in m)")
    names = ",".join(header)
    cols = [[] for _ in header]
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise ParameterError(f"profile file {str(path)!r}, line {k}: expected {('two', 'three')[len(header) - 2]} values {names}; got {len(r)}")
        try:
            vals = [float(c) for c in r]
        except ValueError:
            raise ParameterError(f"profile file {str(path)!r}, line {k}: {','.join(r)!r} is not {('two', 'three')[len(header) - 2]} numbers") from None
        if not all(np.isfinite(vals)):
            raise ParameterError(f"profile file {str(path)!r}, line {k}: {names} must be finite; got {', '.join(map(str, vals))}")
        if len(vals) == 3 and vals[2] < 0.0:
            raise ParameterError(f"profile file {str(path)!r}, line {k}: {DEPTH_COLUMN} = {vals[2]:g} m must be >= 0")
        for c, v in zip(cols, vals):
            c.append(v)
    if len(cols[0]) < 2:
        raise ParameterError(f"profile file {str(path)!r}: a profile needs at least two points; got {len(cols[0])}")
    x, z = np.array(cols[0]), np.array(cols[1])
    bad = np.flatnonzero(np.diff(x) <= 0)
    if bad.size:
        k = int(bad[0])
        raise ParameterError(f"profile file {str(path)!r}: x must increase strictly; it goes from {x[k]:g} to {x[k + 1]:g} m at line {k + 3}")
    return x, z, (np.array(cols[2]) if len(cols) == 3 else None)


def read_polyline(path: FsPath) -> tuple[np.ndarray, np.ndarray]:
    """A plan polyline: a CSV with the header ``E,N``, or the first LineString of a GeoJSON or GeoPackage.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    E : ndarray
        Eastings [m].
    N : ndarray
        Northings [m].

    Raises
    ------
    runout.params.ParameterError
        An unreadable file, a wrong header, no LineString, fewer than two finite points, or
        points that are all the same.
    """
    name = f"polyline {str(path)!r}"
    if path.suffix.lower() in (".geojson", ".json", ".gpkg"):
        import warnings

        import pyogrio
        import shapely

        try:
            with warnings.catch_warnings():  # GDAL's notes on the file (its own messages below name the fault)
                warnings.simplefilter("ignore")
                info = pyogrio.raw.read(path)  # (meta, fids, geometry as WKB, fields)
        except Exception as exc:  # pyogrio raises its own error types for unreadable files
            raise ParameterError(f"{name} cannot be read: {exc}") from None
        geoms = shapely.from_wkb(info[2])
        lines = [g for g in geoms if g is not None and g.geom_type == "LineString"]
        if not lines:
            raise ParameterError(f"{name}: no LineString in the file")
        a = np.asarray(lines[0].coords, dtype=float)[:, :2]
    else:
        try:
            rows = [r for r in csv.reader(path.read_text(encoding="utf-8-sig").splitlines()) if r]
        except (OSError, UnicodeDecodeError) as exc:
            raise ParameterError(f"{name} cannot be read: {exc}") from None
        if not rows or [c.strip().upper() for c in rows[0]] != ["E", "N"]:
            raise ParameterError(f"{name}: the first line must be the header 'E,N'")
        try:
            a = np.array([[float(c) for c in r] for r in rows[1:]], dtype=float)
        except ValueError:
            raise ParameterError(f"{name}: every line after the header must be two numbers E,N") from None
    if a.ndim != 2 or a.shape[0] < 2 or a.shape[1] != 2 or not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: a polyline needs at least two finite points E,N")
    if not np.any(np.hypot(np.diff(a[:, 0]), np.diff(a[:, 1])) > 0):
        raise ParameterError(f"{name}: all its {a.shape[0]} points are the same point ({a[0, 0]:g}, {a[0, 1]:g}); a path needs two distinct points")
    return a[:, 0], a[:, 1]


RASTER_NODATA = -9999.0  # the nodata value of the float32 GeoTIFFs runout writes (where the DEM has none)


def write_geotiff(path: FsPath, values: np.ndarray, grid, units: str, meaning: str, nodata: float = RASTER_NODATA, compress: str | None = "lzw") -> FsPath:
    """A float32 GeoTIFF on a grid's cells and CRS, ``units`` in its tags, its QGIS style beside it: every GeoTIFF runout writes.

    The style (``.qml``, :func:`runout.styles.write_raster_style`) is a colour ramp chosen by the
    unit: over 0 to 1 for a fraction, else over 0 to the greatest value, transparent at 0.

    Parameters
    ----------
    path : path
        The file.
    values : numpy.ndarray
        The cells, ``(rows, columns)``, row 0 the northernmost (NaN: no value) [``units``].
    grid : runout.terrain.Grid
        The grid (its origin, cell size and CRS; a grid without a CRS gives a file without one).
    units : str
        The values' unit ("m", "m/s", "1", ...).
    meaning : str
        What the values are (the file's tag ``meaning``).
    nodata : float, optional
        The value written where ``values`` is NaN (default :data:`RASTER_NODATA`; NaN keeps NaN).
    compress : str or None, optional
        GDAL's compression (default LZW; None: none).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import warnings

    import rasterio
    from rasterio.transform import from_origin

    a = np.where(np.isfinite(values), values, nodata).astype("float32")
    profile = dict(driver="GTiff", height=a.shape[0], width=a.shape[1], count=1, dtype="float32", nodata=nodata,
                   transform=from_origin(grid.x0, grid.y0, grid.dx, grid.dy))
    if compress:
        profile["compress"] = compress
    if grid.crs is not None:
        profile["crs"] = grid.crs
    with warnings.catch_warnings():  # no CRS: the callers say so
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(path, "w", **profile) as ds:
            ds.write(a, 1)
            ds.update_tags(units=units, meaning=meaning, software="runout")
            ds.update_tags(1, units=units)
            ds.set_band_description(1, f"{FsPath(path).stem} [{units}]")  # the band's name in a GIS's legend
    from .styles import write_raster_style

    write_raster_style(path, np.asarray(values, dtype=float), units)  # its QGIS style beside it, from its unit
    return FsPath(path)


def write_profile_csv(profile, path: FsPath, depth=None) -> FsPath:
    """The profile used by a run, as the CSV a case file reads back.

    The header is ``x,z``; with ``depth``, ``x,z,erodible_depth``.

    Parameters
    ----------
    profile : runout.geometry.Profile
        The path (its horizontal positions and elevations [m]).
    path : path
        The CSV file.
    depth : array_like, optional
        The erodible depth at each vertex [m].

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from .entrainment import DEPTH_COLUMN

    with FsPath(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        if depth is None:
            w.writerow(["x", "z"])
            for h, z in zip(profile.h, profile.z):
                w.writerow([f"{h:.6f}", f"{z:.6f}"])
        else:
            w.writerow(["x", "z", DEPTH_COLUMN])
            for h, z, d in zip(profile.h, profile.z, depth):
                w.writerow([f"{h:.6f}", f"{z:.6f}", f"{d:.6f}"])
    return FsPath(path)


def write_path_vectors(scenario, results, out: FsPath) -> list[FsPath]:
    """The path line and its start and stop points as vector files.

    A GeoPackage in the DEM's CRS (layers ``path`` and ``points``), and, when the CRS is
    known, GeoJSON in WGS84 longitude and latitude (RFC 7946).

    Parameters
    ----------
    scenario : runout.scenario.Scenario
        A scenario on a DEM path (its plan ``E``, ``N`` [m] and CRS).
    results : sequence of runout.solver.Result
        The runs (their final centroids are the stop points).
    out : path
        The folder.

    Returns
    -------
    list of pathlib.Path
        ``path.gpkg`` and, with a CRS, ``path.geojson``.
    """
    import shapely

    cut = scenario.path.dem_cut()  # the DEM the path was cut from (runout.paths.DemCut)
    E, N = np.asarray(cut.E, float), np.asarray(cut.N, float)
    prof = scenario.profile()
    line = shapely.LineString(np.stack([E, N], axis=1))

    def at(s):
        hh = prof.point(np.array([s]))[0][0]
        return shapely.Point(float(np.interp(hh, prof.h, E)), float(np.interp(hh, prof.h, N)))

    pts = [at(prof.start)] + [at(r.x[-1]) for r in results]
    names = np.array(["start (initial centroid)"] + [f"stop of {r.label} (final centroid)" for r in results], dtype=object)
    written = []
    gpkg = FsPath(out) / "path.gpkg"
    if gpkg.exists():
        gpkg.unlink()
    crs = cut.crs
    from pyogrio.raw import write

    import warnings

    with warnings.catch_warnings():  # a DEM without a CRS gives a GeoPackage without one (said in docs/paths.md)
        warnings.filterwarnings("ignore", message="'crs' was not provided")
        _write_layers(write, gpkg, shapely, line, pts, names, crs)
    written.append(gpkg)
    if crs:
        from pyproj import Transformer

        tf = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
        lon, lat = tf.transform(E, N)
        feats = [{"type": "Feature", "properties": {"name": "path"}, "geometry": {"type": "LineString", "coordinates": [[a, b] for a, b in zip(lon, lat)]}}]
        for p_, nm in zip(pts, names):
            a, b = tf.transform(p_.x, p_.y)
            feats.append({"type": "Feature", "properties": {"name": nm}, "geometry": {"type": "Point", "coordinates": [a, b]}})
        gj = FsPath(out) / "path.geojson"
        gj.write_text(json_text({"type": "FeatureCollection", "features": feats}, indent=1))
        written.append(gj)
    return written


def _write_layers(write, gpkg, shapely, line, pts, names, crs):
    write(gpkg, shapely.to_wkb(np.array([line], dtype=object)), [np.array(["path"], dtype=object)], ["name"], geometry_type="LineString",
          crs=crs, layer="path", driver="GPKG")
    write(gpkg, shapely.to_wkb(np.array(pts, dtype=object)), [names], ["name"], geometry_type="Point", crs=crs, layer="points", driver="GPKG",
          append=True)


def write_timeseries_csv(result, path: FsPath) -> FsPath:
    """A run's time series as CSV, units in the header (:data:`TIMESERIES_COLUMNS`).

    Parameters
    ----------
    result : runout.solver.Result
        The run.
    path : path
        The CSV file.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    with FsPath(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([f"{c} [{u}]" for c, u in TIMESERIES_COLUMNS])
        for row in zip(*(result.series[c] for c, _ in TIMESERIES_COLUMNS)):
            w.writerow([f"{float(v):.10g}" for v in row])
    return FsPath(path)


def json_safe(obj):
    """An object made fit for strict JSON.

    Non-finite floats (NaN, infinities) become ``None`` (JSON ``null``), NumPy scalars and
    arrays Python numbers and lists, tuples lists; dicts and lists are converted throughout.

    Parameters
    ----------
    obj : object
        The object.

    Returns
    -------
    object
        The converted object.
    """
    import math

    if isinstance(obj, np.ndarray):
        obj = obj.tolist()
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def json_text(obj, **kw) -> str:
    """Strict JSON text of an object (never ``NaN`` or ``Infinity``).

    Every JSON file runout writes and every ``--json`` it prints goes through here
    (:func:`json_safe`).

    Parameters
    ----------
    obj : object
        The object.
    **kw
        Keyword arguments of :func:`json.dumps` (e.g. ``indent``).

    Returns
    -------
    str
        The JSON text.
    """
    return json.dumps(json_safe(obj), allow_nan=False, **kw)


def write_json(obj, path: FsPath) -> FsPath:
    """Write an object as strict JSON (:func:`json_text`, indented).

    Parameters
    ----------
    obj : object
        The object.
    path : path
        The file.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    FsPath(path).write_text(json_text(obj, indent=2))
    return FsPath(path)


def _tmp_name(path: FsPath) -> FsPath:
    """A temporary name beside ``path`` that no other writer (process or thread) shares."""
    import os
    import uuid

    return path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")


def write_atomic(path: FsPath, data: bytes) -> FsPath:
    """Write bytes so that the file is either its old content or the whole new one.

    Parameters
    ----------
    path : path
        The file.
    data : bytes
        The content.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = FsPath(path)
    tmp = _tmp_name(path)
    tmp.write_bytes(data)
    tmp.replace(path)
    return path


def sha256_file(path: FsPath) -> str:
    """The SHA-256 of a file's bytes.

    Parameters
    ----------
    path : path
        The file.

    Returns
    -------
    str
        The hex digest.
    """
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_checksummed(path: FsPath, write) -> FsPath:
    """Write a chunk file atomically, then its SHA-256 beside it.

    The file exists only when complete; its checksum goes to ``<chunk>.sha256``, the manifest
    entry that :func:`chunk_ok` checks: the chunks of ensembles and of maps.

    Parameters
    ----------
    path : Path
        The chunk file.
    write : callable
        ``write(fh)`` writes the content into the open binary file ``fh``.

    Returns
    -------
    Path
        ``path``.
    """
    path = FsPath(path)
    tmp = _tmp_name(path)
    try:
        with open(tmp, "wb") as fh:
            write(fh)
        digest = sha256_file(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    write_atomic(path.with_name(path.name + ".sha256"), (digest + "\n").encode())
    return path


def write_chunk(table: dict, path: FsPath) -> FsPath:
    """One chunk of an ensemble table as Parquet, checksummed (:func:`write_checksummed`).

    Parameters
    ----------
    table : dict of str to array_like
        The columns, each a one-dimensional array of the chunk's members (in the columns'
        own units).
    path : pathlib.Path
        The chunk file; its SHA-256 goes to ``<chunk>.sha256``.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    return write_checksummed(path, lambda fh: pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), fh))


def chunk_ok(path: FsPath) -> bool:
    """Whether a chunk file exists and matches the checksum recorded when it was written.

    Parameters
    ----------
    path : pathlib.Path or str
        The chunk file; its checksum is read from ``<chunk>.sha256`` beside it.

    Returns
    -------
    bool
        True when the file and its checksum exist and agree; False otherwise (a missing,
        unreadable or damaged file or checksum).
    """
    path = FsPath(path)
    side = path.with_name(path.name + ".sha256")
    try:
        want = side.read_text().strip()
        return path.is_file() and sha256_file(path) == want
    except (OSError, UnicodeDecodeError):
        return False


def chunk_files(root: FsPath) -> list[FsPath]:
    """The chunk files of an ensemble folder in member order.

    By chunk number, which may outgrow the six digits of the name.

    Parameters
    ----------
    root : path
        The ensemble's folder.

    Returns
    -------
    list of pathlib.Path
        The chunk files.
    """
    files = [f for f in (FsPath(root) / "chunks").glob("chunk_*.parquet") if f.stem[6:].isdigit()]
    return sorted(files, key=lambda f: int(f.stem[6:]))


def read_chunks(root: FsPath, columns=None):
    """The chunks of an ensemble folder as one Arrow table.

    Parameters
    ----------
    root : path
        The ensemble's folder.
    columns : list of str, optional
        Only these columns.

    Returns
    -------
    pyarrow.Table
        The members, in order.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    return pa.concat_tables([pq.read_table(f, columns=columns) for f in chunk_files(root)])


def combine_chunks(root: FsPath, out: FsPath, csv_out: FsPath | None = None, rows: int | None = None) -> None:
    """Stream the chunks into one Parquet table (never all in memory at once), and CSV on request.

    Each file is written under a temporary name and moved into place only when whole (and,
    with ``rows``, only if it holds exactly that many rows): a complete table is never
    replaced by a partial one.

    Parameters
    ----------
    root : path
        The ensemble's folder.
    out : path
        The Parquet file.
    csv_out : path, optional
        A CSV file of the same table.
    rows : int, optional
        The number of rows the table must have.

    Raises
    ------
    RuntimeError
        The chunks hold another number of rows than ``rows``.
    """
    import pyarrow.parquet as pq

    files = chunk_files(root)
    out = FsPath(out)
    tmp = _tmp_name(out)
    writer, n = None, 0
    try:
        for f in files:
            t = pq.read_table(f)
            if writer is None:
                writer = pq.ParquetWriter(tmp, t.schema)
            writer.write_table(t)
            n += t.num_rows
        if writer:
            writer.close()
            writer = None
        if rows is not None and n != rows:
            raise RuntimeError(f"the chunks in {str(FsPath(root) / 'chunks')!r} hold {n} rows, not {rows}; {out.name} was left as it was")
        if csv_out is not None:
            import pyarrow.csv as pcsv

            ctmp = _tmp_name(FsPath(csv_out))
            with pcsv.CSVWriter(ctmp, pq.read_schema(tmp)) as w:
                for f in files:
                    w.write_table(pq.read_table(f))
            ctmp.replace(csv_out)
        tmp.replace(out)
    finally:
        if writer:
            writer.close()
        tmp.unlink(missing_ok=True)


def write_run_folder(results, out: FsPath, title: str) -> list[FsPath]:
    """The folder of ``runout run --out``.

    Per model the time series (``timeseries_<model>.csv``) and energies plot, the thickness
    plot of a rheology with a shear zone, ``motion.png``, the path kind's own outputs and
    ``summary.json``.

    Parameters
    ----------
    results : sequence of runout.solver.Result
        The runs (one per model, on one scenario).
    out : path
        The folder (created if needed).
    title : str
        The figures' title.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from . import plots
    from .rheology import get

    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for r in results:
        written.append(write_timeseries_csv(r, out / f"timeseries_{r.model}.csv"))
        written.append(plots.plot_energies(r, out / f"energies_{r.model}.png", f"{title}: energies, {r.label}"))
        if get(r.model).can("shear_zone"):
            written.append(plots.plot_thickness(r, out / f"thickness_{r.model}.png", f"{title}: {r.label} thicknesses"))
    written.append(plots.plot_motion(results, out / "motion.png", title))
    written += results[0].scenario.path.write_outputs(results, out, title)
    written.append(write_json([dict(r.summary) for r in results], out / "summary.json"))
    return written
