"""Paths from terrain: DEM transects, the path of steepest descent, the block from a release raster.

A DEM (GeoTIFF, ESRI ASCII or any grid GDAL reads, through rasterio) is sampled
bilinearly between cell centres.  The path in plan is a polyline given by the user, or
traced from a start point (or the centroid of a release-thickness raster): up the
steepest ascent to the top of the release, down the steepest descent to the valley floor,
then on in the direction of the last descent up the opposite side.  It is smoothed
(moving average) and resampled at a stated spacing, never finer than the cell size; the
profile is the DEM along it, by horizontal distance.  The lumped mass moves along the
profile's arc length: turns of the path in plan are not modelled.

With a release raster on the DEM's grid, the block comes from it: volume ``V`` = the sum
of the thicknesses times the cell area, basal area ``Omega`` = the released cells' plan
area divided by the cosine of the slope at the start, ``H = V / Omega``, length ``l`` = the
extent of the released cells along the path (centre to centre, plus one cell), and the initial centroid the thickness-weighted
mean of their positions along the path.

Every fault (a file that cannot be read, a path that leaves the DEM or crosses nodata, a
release raster on another grid, a start outside the DEM) is a
:class:`runout.params.ParameterError` naming the file and the fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from .params import ParameterError

# defaults of a DEM path's [path] table (docs/paths.md): the plan's moving average [points]
# and how far a traced path goes on up the opposite side [m]; the spacing's is twice the cell
SMOOTH, RUNUP_LENGTH, RUNUP_HEIGHT = 5, 5000.0, 300.0
# a point this close to the outermost cell centres, in cells, is on the grid (a walk's cell
# centre on the edge computes to r = -3e-10 with 1.2 m cells at a UTM northing)
EDGE_TOL = 1e-6
# the elevations a DEM may hold [m]: below the lowest dry land (the Dead Sea's shore, -430 m)
# with a margin, above the highest (Everest, 8849 m); a value beyond them is a nodata sentinel
# that the raster does not declare (-9999, -32768, 32767, ...) and is refused (docs/paths.md)
ELEVATION_RANGE = (-1000.0, 9000.0)
# and the greatest step between neighbouring cells of a DEM [m], where it is also steeper
# than MAX_CLIFF_DEG: a sentinel inside the range (a 0 around 2000 m terrain) shows as one
MAX_JUMP, MAX_CLIFF_DEG = 1000.0, 85.0


@dataclass(frozen=True, eq=False)
class Grid:
    """A raster: values (NaN where nodata), the affine transform's terms and the CRS.

    Parameters
    ----------
    values : ndarray
        The cells, ``(rows, columns)``, row 0 the northernmost (elevations [m] for a DEM,
        thicknesses [m] for a release raster).
    x0 : float
        West edge [m].
    y0 : float
        North edge [m].
    dx : float
        Cell width [m].
    dy : float
        Cell height [m], positive (rows go south).
    crs : rasterio.crs.CRS or None
        The coordinate reference system (projected, in metres).
    source : str
        What the grid is and where it was read from, for messages.
    """

    values: np.ndarray
    x0: float  # west edge [m]
    y0: float  # north edge [m]
    dx: float  # cell width [m]
    dy: float  # cell height [m] (positive; rows go south)
    crs: object
    source: str

    @property
    def cell(self) -> float:
        """The cell size, the smaller of the width and the height [m].
        """
        return min(self.dx, self.dy)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """The grid's outer edges ``(W, E, S, N)`` [m] (Matplotlib's ``extent`` of an image of :attr:`values`)."""
        ny, nx = self.values.shape
        return (self.x0, self.x0 + nx * self.dx, self.y0 - ny * self.dy, self.y0)

    def same_grid(self, other: "Grid") -> bool:
        """Whether two grids have the same cells.

        The same shape and CRS, the cell sizes equal to 1e-9 and the origins within a thousandth
        of a cell (not a relative tolerance on the coordinates, which would let a northing of
        5e6 m shift by tens of metres).

        Parameters
        ----------
        other : Grid
            The other grid.

        Returns
        -------
        bool
            True if the cells coincide.
        """
        if self.values.shape != other.values.shape or (self.crs is None) != (other.crs is None) or (self.crs is not None and self.crs != other.crs):
            return False
        same_cell = abs(self.dx - other.dx) <= 1e-9 * self.dx and abs(self.dy - other.dy) <= 1e-9 * self.dy
        return same_cell and abs(self.x0 - other.x0) <= 1e-3 * self.dx and abs(self.y0 - other.y0) <= 1e-3 * self.dy

    def centres(self):
        """Easting and northing of every cell centre, shaped like :attr:`values`.

        Returns
        -------
        E : ndarray
            Eastings [m].
        N : ndarray
            Northings [m].
        """
        ny, nx = self.values.shape
        E = self.x0 + (np.arange(nx) + 0.5) * self.dx
        N = self.y0 - (np.arange(ny) + 0.5) * self.dy
        return np.meshgrid(E, N)

    def fractional_index(self, E, N):
        """The column and row of points in cells from the first cell centre, and whether on the grid.

        A point within :data:`EDGE_TOL` of a cell outside the outermost centres is moved onto them.

        Parameters
        ----------
        E, N : array_like
            Easting and northing [m].

        Returns
        -------
        c, r : numpy.ndarray
            Column and row [cells], clipped onto the grid within the tolerance.
        inside : numpy.ndarray of bool
            Whether the point is on the grid (between the outermost cell centres).
        """
        E, N = np.asarray(E, dtype=float), np.asarray(N, dtype=float)
        c = (E - self.x0) / self.dx - 0.5
        r = (self.y0 - N) / self.dy - 0.5
        ny, nx = self.values.shape
        inside = (c >= -EDGE_TOL) & (r >= -EDGE_TOL) & (c <= nx - 1 + EDGE_TOL) & (r <= ny - 1 + EDGE_TOL)
        with np.errstate(invalid="ignore"):
            return np.clip(c, 0.0, nx - 1), np.clip(r, 0.0, ny - 1), inside

    def sample(self, E, N, what: str = "the path"):
        """Bilinear values at points ``(E, N)``; refuses points outside the grid or next to nodata.

        Parameters
        ----------
        E, N : array_like
            Easting and northing [m]; a point within :data:`EDGE_TOL` of a cell of the outermost
            cell centres counts as on them.
        what : str
            What the points are, for the message.

        Returns
        -------
        numpy.ndarray
            The grid's values there (elevation [m] for a DEM).

        Raises
        ------
        OutsideGrid, NoData
            A point off the grid, or next to a nodata cell.
        """
        E, N = np.asarray(E, dtype=float), np.asarray(N, dtype=float)
        c, r, inside = self.fractional_index(E, N)
        ny, nx = self.values.shape
        outside = ~inside
        if np.any(outside):
            k = int(np.flatnonzero(outside.reshape(-1))[0])
            raise OutsideGrid(f"{self.source}: {what} leaves the grid at E = {E.reshape(-1)[k]:.1f}, N = {N.reshape(-1)[k]:.1f} m "
                                 f"(grid E {self.x0 + 0.5 * self.dx:g} to {self.x0 + (nx - 0.5) * self.dx:g}, N {self.y0 - (ny - 0.5) * self.dy:g} to {self.y0 - 0.5 * self.dy:g} m)")
        c0, r0 = np.minimum(np.floor(c).astype(int), nx - 2), np.minimum(np.floor(r).astype(int), ny - 2)
        fc, fr = c - c0, r - r0
        v = self.values
        out = (v[r0, c0] * (1 - fc) * (1 - fr) + v[r0, c0 + 1] * fc * (1 - fr) + v[r0 + 1, c0] * (1 - fc) * fr + v[r0 + 1, c0 + 1] * fc * fr)
        if np.any(~np.isfinite(out)):
            k = int(np.flatnonzero(~np.isfinite(out).reshape(-1))[0])
            raise NoData(f"{self.source}: {what} crosses nodata at E = {E.reshape(-1)[k]:.1f}, N = {N.reshape(-1)[k]:.1f} m")
        return out

    def gradient(self, E, N):
        """``(dz/dE, dz/dN)`` of the bilinear surface by central differences over half a cell.

        Parameters
        ----------
        E : float or array_like
            Easting [m].
        N : float or array_like
            Northing [m].

        Returns
        -------
        dz_dE : ndarray
            The gradient's east component [-] (m/m for a DEM).
        dz_dN : ndarray
            Its north component [-].

        Raises
        ------
        OutsideGrid
            A point within half a cell of the grid's edge.
        NoData
            A point next to nodata.
        """
        d = 0.5 * self.cell
        gE = (self.sample(E + d, N) - self.sample(E - d, N)) / (2 * d)
        gN = (self.sample(E, N + d) - self.sample(E, N - d)) / (2 * d)
        return gE, gN


class OutsideGrid(ParameterError):
    """A point outside the grid (a traced path ends there)."""


class NoData(ParameterError):
    """A point next to a nodata cell (a traced path is refused there: the terrain is unknown)."""


def read_grid(path, what: str = "DEM") -> Grid:
    """A raster read with rasterio (GeoTIFF, ESRI ASCII, ...), nodata as NaN.

    Parameters
    ----------
    path : str or Path
        The raster file.
    what : str
        What it is ("DEM", "release raster", ...): the message's name, and for a DEM, values
        outside :data:`ELEVATION_RANGE` [m] are refused as an undeclared nodata value.

    Returns
    -------
    Grid
        Its values (NaN where nodata), transform and CRS.

    Raises
    ------
    ParameterError
        A file that cannot be read, a rotated or geographic grid, one smaller than 2 x 2
        cells, or values that no terrain has.
    """
    import rasterio

    path = FsPath(path)
    name = f"{what} {str(path)!r}"
    if not path.is_file():
        raise ParameterError(f"{name} not found" if not path.exists() else f"{name} is not a file")
    try:
        with rasterio.open(path) as ds:
            a = ds.read(1, masked=True).astype(float).filled(np.nan)
            t = ds.transform
            crs = ds.crs
    except rasterio.errors.RasterioError as exc:
        raise ParameterError(f"{name} cannot be read as a raster: {exc}") from None
    if abs(t.b) > 0 or abs(t.d) > 0:
        raise ParameterError(f"{name}: rotated grids are not supported")
    if crs is not None and crs.is_geographic:
        raise ParameterError(f"{name} is in the geographic CRS {crs.to_string()} (degrees): runout needs metres; "
                             "reproject it to a projected CRS first (e.g. its UTM zone, with gdalwarp or rasterio.warp)")
    if crs is not None and crs.linear_units not in ("metre", "meter", "m", "unknown"):
        raise ParameterError(f"{name} is in the CRS {crs.to_string()}, whose unit is {crs.linear_units!r}: runout needs metres; reproject it")
    finite = a[np.isfinite(a)]
    lo, hi = ELEVATION_RANGE if what == "DEM" else (-1.2e4, 1e5)
    if finite.size and (finite.max() > hi or finite.min() < lo):
        bad = finite.min() if finite.min() < lo else finite.max()
        raise ParameterError(f"{name}: a value of {bad:.6g} lies outside any terrain ({lo:g} to {hi:g} m): an undeclared nodata value? "
                             f"declare it as the raster's nodata (NODATA_value in an ESRI ASCII grid; gdal_edit.py -a_nodata {bad:.6g} for a GeoTIFF)")
    if min(a.shape) < 2:
        raise ParameterError(f"{name}: a grid needs at least 2 x 2 cells")
    if what == "DEM":
        _refuse_jumps(a, float(t.a), float(-t.e), name)
    return Grid(a, float(t.c), float(t.f), float(t.a), float(-t.e), crs, name)


def _refuse_jumps(z: np.ndarray, dx: float, dy: float, name: str) -> None:
    """Refuse a DEM with a step of more than :data:`MAX_JUMP` [m] between neighbouring cells
    that is also steeper than :data:`MAX_CLIFF_DEG`: no terrain has one, an undeclared
    nodata value inside :data:`ELEVATION_RANGE` does."""
    tan_max = math.tan(math.radians(MAX_CLIFF_DEG))
    for axis, d in ((1, dx), (0, dy)):
        with np.errstate(invalid="ignore"):
            step = np.abs(np.diff(z, axis=axis))
            bad = (step > MAX_JUMP) & (step > tan_max * d)
        if bad.any():
            r, c = (int(v) for v in np.argwhere(bad)[0])
            r2, c2 = (r, c + 1) if axis == 1 else (r + 1, c)
            raise ParameterError(f"{name}: a step from {z[r, c]:.6g} to {z[r2, c2]:.6g} m between neighbouring cells (row {r + 1}, column {c + 1}), "
                                 f"more than {MAX_JUMP:g} m and steeper than {MAX_CLIFF_DEG:g} deg: an undeclared nodata value? "
                                 "declare it as the raster's nodata")


@dataclass(frozen=True, eq=False)
class Transect:
    """A path in plan (``E, N`` [m]) with the DEM along it: the profile by horizontal distance.

    Parameters
    ----------
    E : numpy.ndarray
        Eastings of the path's points [m].
    N : numpy.ndarray
        Northings of the path's points [m].
    h : numpy.ndarray
        Horizontal distance along the path from its first point [m].
    z : numpy.ndarray
        Elevation at each point, sampled on the DEM and smoothed over ``smooth_z`` points [m].
    spacing : float
        Horizontal spacing of the points [m].
    crs : rasterio.crs.CRS or None, optional
        The DEM's coordinate reference system (None: not known).
    smooth_z : int, optional
        Points of the moving average of the sampled elevations [-] (1: none;
        :func:`transect` gives :func:`elevation_window` by default).
    """

    E: np.ndarray
    N: np.ndarray
    h: np.ndarray  # horizontal distance along the path [m]
    z: np.ndarray  # elevation [m]
    spacing: float
    crs: object = None
    smooth_z: int = 1  # points of the moving average of the sampled elevations (elevation_window by default)


def _unit(vE, vN):
    n = math.hypot(vE, vN)
    return (vE / n, vN / n) if n > 0 else (0.0, 0.0)


def trace(dem: Grid, E0: float, N0: float, release: Grid | None = None, runup_length: float = RUNUP_LENGTH, runup_height: float = RUNUP_HEIGHT,
          max_length: float = 50_000.0) -> tuple[np.ndarray, np.ndarray]:
    """The plan path through a start point, traced on the DEM.

    Straight up-path, against the first descent, past the release cell furthest up that line
    (or ``runup_length / 10`` without a release); the steepest descent (with some inertia of
    direction, so it does not zigzag) to the valley floor; then on in the direction of the
    last descent until the terrain has risen ``runup_height`` above the floor,
    ``runup_length`` has been covered, or the grid ends.  The step is one cell.

    Parameters
    ----------
    dem : Grid
        The DEM.
    E0 : float
        Easting of the start [m].
    N0 : float
        Northing of the start [m].
    release : Grid, optional
        The release raster (its cells set how far up-path the trace starts).
    runup_length : float, optional
        Largest length of the run-up beyond the valley floor [m].
    runup_height : float, optional
        Rise above the floor at which the run-up ends [m].
    max_length : float, optional
        Largest length of each leg [m].

    Returns
    -------
    E : ndarray
        Eastings of the path's points [m], up-path first.
    N : ndarray
        Northings [m].

    Raises
    ------
    runout.params.ParameterError
        A start outside the grid or on nodata, or no descent from it (flat terrain).
    """
    step = dem.cell
    dem.sample(E0, N0, "the start point")

    def walk(E, N, sign, stop):
        pts = []
        d_old = (0.0, 0.0)
        for _ in range(int(max_length / step)):
            try:
                gE, gN = dem.gradient(E, N)
            except OutsideGrid:
                break
            d = _unit(sign * float(gE), sign * float(gN))
            if d == (0.0, 0.0) and not pts and sign < 0:  # a start on a summit or a flat: towards the lowest of 8 points a cell away
                ring = [(math.cos(a), math.sin(a)) for a in np.arange(8) * (math.pi / 4)]
                zr = []
                for u in ring:
                    try:
                        zr.append(float(dem.sample(E + step * u[0], N + step * u[1], "the traced path")))
                    except OutsideGrid:
                        zr.append(math.inf)
                k = int(np.argmin(zr))
                d = ring[k] if zr[k] < float(dem.sample(E, N)) else d
            d = _unit(0.5 * d[0] + 0.5 * d_old[0], 0.5 * d[1] + 0.5 * d_old[1]) if d_old != (0.0, 0.0) else d
            if d == (0.0, 0.0):
                break
            En, Nn = E + step * d[0], N + step * d[1]
            try:
                zn = float(dem.sample(En, Nn, "the traced path"))
            except OutsideGrid:
                break  # the path ends at the grid's edge (a run that gets there ends there: OFF_PATH)
            if stop(En, Nn, zn, float(dem.sample(E, N))):
                break
            pts.append((En, Nn))
            E, N, d_old = En, Nn, d
        return pts

    down = walk(E0, N0, -1.0, lambda E, N, z, z_old: z >= z_old - 1e-9)
    if not down:
        raise ParameterError(f"{dem.source}: no path of steepest descent from E = {E0:.1f}, N = {N0:.1f} m (flat terrain?)")
    # up-path: straight on, against the first descent, past the release cell furthest up that
    # line (plus two cells, so the block's rear lies on the path; gaps in the release do not
    # stop it) or, without a release, for runup_length / 10
    k = min(5, len(down))
    dE, dN = _unit(E0 - down[k - 1][0], N0 - down[k - 1][1])
    if release is not None:
        t = np.nan_to_num(release.values, nan=0.0) > 0.0
        Ec, Nc = release.centres()
        reach = max(float(np.max((Ec[t] - E0) * dE + (Nc[t] - N0) * dN, initial=0.0)), 0.0) + 2.0 * step
    else:
        reach = runup_length / 10
    up = []
    E, N = E0, N0
    for _ in range(int(max_length / step)):
        E, N = E + step * dE, N + step * dN
        try:
            dem.sample(E, N, "the traced path")
        except OutsideGrid:
            break
        up.append((E, N))
        if len(up) * step >= reach:
            break
    pts = up[::-1] + [(E0, N0)] + down
    if len(pts) < 3:
        raise ParameterError(f"{dem.source}: no path of steepest descent from E = {E0:.1f}, N = {N0:.1f} m (flat terrain?)")
    # on across the valley floor, up the opposite side
    k = min(5, len(down))
    (Ea, Na), (Eb, Nb) = pts[-1 - k], pts[-1]
    dE, dN = _unit(Eb - Ea, Nb - Na)
    z_floor = float(dem.sample(Eb, Nb))
    E, N = Eb, Nb
    for _ in range(int(runup_length / step)):
        E, N = E + step * dE, N + step * dN
        try:
            z = float(dem.sample(E, N, "the traced path"))
        except OutsideGrid:
            break
        pts.append((E, N))
        if z - z_floor >= runup_height:
            break
    a = np.array(pts)
    return a[:, 0], a[:, 1]


def moving_average(a, points: int) -> np.ndarray:
    """A moving average over ``points`` points, the ``points // 2`` at each end kept.

    An array no longer than ``points`` (or ``points <= 1``) is returned as it is.

    Parameters
    ----------
    a : array_like
        The values.
    points : int
        The window [points].

    Returns
    -------
    ndarray
        The smoothed values (the unit of ``a``).
    """
    a = np.asarray(a, float)
    if points <= 1 or a.size <= points:
        return a
    out = np.convolve(a, np.ones(points) / points, mode="same")
    half = points // 2
    out[:half], out[-half:] = a[:half], a[-half:]
    return out


def resample(E, N, spacing: float, smooth: int = SMOOTH) -> tuple[np.ndarray, np.ndarray]:
    """A plan polyline smoothed by a moving average (ends kept) and resampled at equal spacing.

    Parameters
    ----------
    E : array_like
        Eastings [m].
    N : array_like
        Northings [m].
    spacing : float
        Horizontal spacing of the result [m].
    smooth : int, optional
        Points of the moving average.

    Returns
    -------
    E : ndarray
        Eastings [m].
    N : ndarray
        Northings [m].
    """
    E, N = moving_average(E, smooth), moving_average(N, smooth)
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(E), np.diff(N)))])
    keep = np.concatenate([[True], np.diff(d) > 0])
    E, N, d = E[keep], N[keep], d[keep]
    n = max(2, int(round(d[-1] / spacing)) + 1)
    u = np.linspace(0.0, d[-1], n)
    return np.interp(u, d, E), np.interp(u, d, N)


def elevation_window(smooth: int, cell: float, spacing: float) -> int:
    """The default ``smooth_z`` of a DEM path: the points (odd) of the elevations' moving average.

    The plan path is smoothed over ``smooth`` points of the trace, one cell apart
    (:func:`resample`); the elevations are smoothed over as many resampled points,
    ``spacing`` apart, as fit in that length: the largest odd ``n`` with
    ``n * spacing <= smooth * cell``, at least 1.  So a path resampled at the cell size gets
    the plan's window (5 points), and one resampled at twice it or coarser (the default
    spacing) none (docs/paths.md, smoothing the elevations).

    Parameters
    ----------
    smooth : int
        Points of the plan's moving average.
    cell : float
        The DEM's cell size [m].
    spacing : float
        The path's spacing [m].

    Returns
    -------
    int
        Points of the elevations' moving average (odd, at least 1).
    """
    n = int(math.floor(smooth * cell / spacing * (1.0 + 1e-12)))
    return max(1, n if n % 2 else n - 1)


def transect(dem: Grid, E, N, spacing: float | None = None, smooth: int = SMOOTH, smooth_z: int | None = None) -> Transect:
    """The DEM along a plan polyline, smoothed and resampled.

    The sampled elevations are smoothed by a moving average over ``smooth_z`` points.

    Parameters
    ----------
    dem : Grid
        The DEM.
    E : array_like
        Eastings of the polyline [m].
    N : array_like
        Northings [m].
    spacing : float, optional
        Horizontal spacing [m], at least the cell size and at most a tenth of the path's
        length; default twice the cell size.
    smooth : int, optional
        Points of the plan's moving average.
    smooth_z : int, optional
        Points of the elevations' moving average (default :func:`elevation_window`; 1: as
        sampled; docs/paths.md).

    Returns
    -------
    Transect
        The path and its profile.

    Raises
    ------
    runout.params.ParameterError
        A spacing out of range, a ``smooth_z`` not fewer than the path's points, or a path
        that leaves the DEM or crosses nodata.
    """
    spacing = 2.0 * dem.cell if spacing is None else float(spacing)
    if not spacing >= dem.cell:
        raise ParameterError(f"{dem.source}: spacing = {spacing:g} m is finer than the cell size {dem.cell:g} m")
    length = float(np.sum(np.hypot(np.diff(np.asarray(E, float)), np.diff(np.asarray(N, float)))))
    if not spacing <= length / 10.0:
        raise ParameterError(f"{dem.source}: spacing = {spacing:g} m is too coarse for a path {length:.6g} m long in plan "
                             f"(at least 10 spacings: at most {length / 10.0:.6g} m)")
    smooth_z = elevation_window(smooth, dem.cell, spacing) if smooth_z is None else int(smooth_z)
    Er, Nr = resample(E, N, spacing, smooth)
    if smooth_z > 1 and smooth_z >= Er.size:  # moving_average leaves so short a line as it is
        raise ParameterError(f"{dem.source}: smooth_z = {smooth_z} points is not fewer than the path's {Er.size} points at a spacing of "
                             f"{spacing:g} m; the moving average would not smooth it")
    z = moving_average(dem.sample(Er, Nr), smooth_z)
    h = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(Er), np.diff(Nr)))])
    return Transect(Er, Nr, h, z, spacing, dem.crs, smooth_z=smooth_z)


@dataclass(frozen=True)
class ReleaseBlock:
    """The block from a release raster.

    Parameters
    ----------
    V : float
        Volume [m^3]: the sum of the thicknesses times the cell area.
    Omega : float
        Basal area [m^2]: the released cells' plan area over the cosine of the slope at the start.
    H : float
        Height [m], ``V / Omega``.
    l : float
        Length [m]: the released cells' extent along the path, centre to centre, plus one cell.
    width : float
        Width [m], ``Omega / l``.
    start : float
        Arc length of the initial centroid [m]: the thickness-weighted mean of the cells'
        positions along the path.
    centroid_EN : tuple of (float, float)
        Thickness-weighted easting and northing of the released cells [m].
    """

    V: float
    Omega: float
    H: float
    l: float
    width: float
    start: float
    centroid_EN: tuple


def release_block(release: Grid, dem: Grid, tr: Transect, s_of_h) -> ReleaseBlock:
    """The block of a release raster on a path.

    Parameters
    ----------
    release : Grid
        The release thicknesses [m], on the DEM's grid.
    dem : Grid
        The DEM.
    tr : Transect
        The path.
    s_of_h : callable
        Maps horizontal distance along the path [m] to arc length [m].

    Returns
    -------
    ReleaseBlock
        The block.

    Raises
    ------
    runout.params.ParameterError
        A raster on another grid, negative thicknesses, or no released cell.
    """
    if not release.same_grid(dem):
        raise ParameterError(f"{release.source} is on another grid than {dem.source}: shape {release.values.shape} and "
                             f"origin/cell ({release.x0:g}, {release.y0:g}, {release.dx:g}) against {dem.values.shape} and ({dem.x0:g}, {dem.y0:g}, {dem.dx:g})")
    t = np.nan_to_num(release.values, nan=0.0)
    if np.any(t < 0):
        raise ParameterError(f"{release.source}: negative thicknesses")
    mask = t > 0
    if not mask.any():
        raise ParameterError(f"{release.source}: no cell with a positive thickness")
    Ec, Nc = release.centres()
    Ec, Nc, w = Ec[mask], Nc[mask], t[mask]
    A = release.dx * release.dy
    V = float(w.sum() * A)
    # each released cell's position along the path: the horizontal distance of its projection
    P = np.stack([tr.E, tr.N], axis=1)
    seg, d = P[1:] - P[:-1], np.diff(tr.h)
    q = np.stack([Ec, Nc], axis=1)[:, None, :] - P[None, :-1, :]
    f = np.clip(np.einsum("csk,sk->cs", q, seg) / np.maximum(d * d, 1e-30), 0.0, 1.0)
    dist = np.linalg.norm(q - f[..., None] * seg[None], axis=2)
    k = np.argmin(dist, axis=1)
    hc = tr.h[k] + f[np.arange(k.size), k] * d[k]
    sc = s_of_h(hc)
    start = float(np.sum(sc * w) / w.sum())
    # basal area on the slope at the start
    i = int(np.clip(np.searchsorted(tr.h, float(np.sum(hc * w) / w.sum())), 1, tr.h.size - 1))
    cos_start = (tr.h[i] - tr.h[i - 1]) / math.hypot(tr.h[i] - tr.h[i - 1], tr.z[i] - tr.z[i - 1])
    l = float(sc.max() - sc.min() + release.cell / cos_start)  # centre to centre, plus one cell along the slope
    Omega = float(mask.sum() * A / cos_start)
    return ReleaseBlock(V, Omega, V / Omega, l, Omega / l, start, (float(np.sum(Ec * w) / w.sum()), float(np.sum(Nc * w) / w.sum())))
