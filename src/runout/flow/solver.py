"""The flow solver's time loop: arrays in, arrays out (the cells' work is in :mod:`runout.flow.core`).

:func:`bed_geometry` derives the bed's slope, curvature and ``cos^2(zeta)`` once;
:func:`run` integrates the depth-averaged equations (docs/flow.md) from a release to
``t_end`` or to rest, recording the maxima, the arrival times and a time series.  Arrays
are ``(ny, nx)`` with row ``j`` at ``y = (j + 1/2) dy`` (rows go north: a raster read
north-up is flipped by the caller).  Energies are per unit density: multiply by ``rho``
for joules.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .. import _jit

_jit.enable_numba()

from . import core  # noqa: E402

#: what the time series records, one column each: time [s], volume [m3], centre of mass x, y,
#: z [m], kinetic and potential energy and energy dissipated by the basal resistance
#: [m5/s2, per unit density], mean (mass-weighted) and largest speed along the bed [m/s]; the
#: volumes entrained and deposited so far [m3] and the budget's terms of mass change (the
#: lumped budget's names, :data:`runout.outcome.BUDGET`; :mod:`runout.flow.mass`) [m5/s2]
SERIES = ("t", "volume", "x_c", "y_c", "z_c", "E_k", "E_p", "E_d", "v_mean", "v_max", "entrained", "deposited", "Ejoin", "Ein", "Edep")


@dataclass(frozen=True)
class BedGeometry:
    """The bed as the scheme sees it: continuous and piecewise bilinear (:func:`bed_geometry`).

    Its corners are the means of the four cells around them (the grid's edge extended
    linearly).

    Parameters
    ----------
    B : numpy.ndarray
        The bed at the cells, (ny, nx) [m]: the mean of the corners, so of either pair of
        opposite faces (Kurganov & Petrova 2007).
    bfx : numpy.ndarray
        The bed at the midpoints of the faces normal to ``x``, (ny, nx+1) [m].
    bfy : numpy.ndarray
        The bed at the midpoints of the faces normal to ``y``, (ny+1, nx) [m].
    bx, by : numpy.ndarray
        The slope ``db/dx``, ``db/dy`` of the DEM [-] (central differences, one-sided at
        the edges).
    hxx, hxy, hyy : numpy.ndarray
        The DEM's Hessian [1/m] (zero when the curvature is not kept).
    c2 : numpy.ndarray
        ``cos^2(zeta) = 1 / (1 + |grad b|^2)`` [-].

    References
    ----------
    .. [1] A. Kurganov, G. Petrova (2007), Commun. Math. Sci. 5(1), 133-160 (the bilinear bed).
    """

    B: np.ndarray
    bfx: np.ndarray
    bfy: np.ndarray
    bx: np.ndarray
    by: np.ndarray
    hxx: np.ndarray
    hxy: np.ndarray
    hyy: np.ndarray
    c2: np.ndarray

    def sub(self, J: slice, I: slice) -> "BedGeometry":
        """The geometry of the cells ``[J, I]`` (views).

        Parameters
        ----------
        J : slice
            Rows, with explicit ``start`` and ``stop``.
        I : slice
            Columns, with explicit ``start`` and ``stop``.

        Returns
        -------
        BedGeometry
            Views of the arrays over those cells (and their faces).
        """
        return BedGeometry(self.B[J, I], self.bfx[J, I.start:I.stop + 1], self.bfy[J.start:J.stop + 1, I],
                           *(getattr(self, f)[J, I] for f in ("bx", "by", "hxx", "hxy", "hyy", "c2")))


def bed_geometry(b, dx: float, dy: float, curvature: bool = True) -> BedGeometry:
    """The scheme's bed (:class:`BedGeometry`) from a DEM ``b`` [m] on cells of ``dx`` by ``dy`` [m].

    Parameters
    ----------
    b : array (ny, nx)
        Bed elevation [m] at the cell centres.
    dx, dy : float
        Cell size along ``x`` (columns) and ``y`` (rows) [m].
    curvature : bool
        Whether the Hessian is kept (it carries the centripetal term that keeps the mass on
        a curved bed, and the normal load; ``False`` zeroes it: a bed taken as locally flat).

    Returns
    -------
    BedGeometry
        The bed at cells and faces [m], its slope [-], Hessian [1/m] and ``cos^2(zeta)`` [-],
        as contiguous arrays.

    References
    ----------
    .. [1] A. Kurganov, G. Petrova (2007), Commun. Math. Sci. 5(1), 133-160 (the bilinear bed).
    """
    b = np.ascontiguousarray(b, dtype=float)

    def d(a, axis, step):  # central differences, one-sided at the edges; 0 across a single cell
        return np.gradient(a, step, axis=axis) if a.shape[axis] >= 2 else np.zeros_like(a)

    bx, by = d(b, 1, dx), d(b, 0, dy)
    if curvature:
        hxx, hyy = d(bx, 1, dx), d(by, 0, dy)
        hxy = 0.5 * (d(bx, 0, dy) + d(by, 1, dx))
    else:
        hxx = hxy = hyy = np.zeros_like(b)
    c2 = 1.0 / (1.0 + bx * bx + by * by)
    p = b
    for axis in (0, 1):  # one cell more on every side, extended linearly (a single cell: copied)
        lo, hi = np.take(p, [0], axis), np.take(p, [-1], axis)
        if p.shape[axis] >= 2:
            lo, hi = 2 * lo - np.take(p, [1], axis), 2 * hi - np.take(p, [-2], axis)
        p = np.concatenate([lo, p, hi], axis=axis)
    corner = 0.25 * (p[:-1, :-1] + p[1:, :-1] + p[:-1, 1:] + p[1:, 1:])  # (ny+1, nx+1)
    bfx = 0.5 * (corner[:-1, :] + corner[1:, :])
    bfy = 0.5 * (corner[:, :-1] + corner[:, 1:])
    B = 0.5 * (bfx[:, :-1] + bfx[:, 1:])
    return BedGeometry(*(np.ascontiguousarray(a) for a in (B, bfx, bfy, bx, by, hxx, hxy, hyy, c2)))


@dataclass
class FlowResult:
    """What :func:`run` returns: final state, maxima, arrival and the time series.

    ``V`` [m] volume per unit horizontal area, ``h = c V`` [m] thickness normal to the bed,
    ``qx, qy`` [m2/s]; ``h_max`` [m], ``v_max`` [m/s] (speed along the bed) per cell;
    ``arrival`` [s] the first time ``h >= h_arrival`` (NaN: never); ``series`` one array per
    :data:`SERIES`; ``stopped``: the mass came to rest (every momentum zero after a step, so
    the state can no longer change); ``outflow`` [m3] the volume that left the grid;
    ``dissipated`` [m5/s2] the friction's work per unit density; ``capped`` how many times a
    cell's speed was held to the energy bound (``speed_cap``).

    Parameters
    ----------
    t : float
        The time reached [s].
    V : numpy.ndarray
        Final volume per unit horizontal area [m].
    h : numpy.ndarray
        Final thickness normal to the bed, ``c V`` [m].
    qx, qy : numpy.ndarray
        Final momentum per unit horizontal area [m2/s].
    h_max : numpy.ndarray
        Largest thickness normal to the bed per cell [m].
    v_max : numpy.ndarray
        Largest speed along the bed per cell [m/s].
    arrival : numpy.ndarray
        First time ``h >= h_arrival`` per cell [s] (NaN: never).
    series : dict, optional
        One array per :data:`SERIES` (units there).
    stopped : bool, optional
        Whether the mass came to rest.
    steps : int, optional
        Time steps taken [-].
    outflow : float, optional
        Volume that left the grid [m3].
    dissipated : float, optional
        The basal resistance's work per unit density [m5/s2].
    capped : int, optional
        Cell stages whose speed the guard held [-].
    eroded, deposited : numpy.ndarray, optional
        Volume per unit horizontal area eroded and deposited per cell [m] (:class:`MassLaw`;
        ``None`` without one).
    erodible_left : numpy.ndarray, optional
        Erodible material left per cell, volume per unit horizontal area [m].
    exhausted : int, optional
        Cells whose erodible material was used up [-].
    """

    t: float
    V: np.ndarray
    h: np.ndarray
    qx: np.ndarray
    qy: np.ndarray
    h_max: np.ndarray
    v_max: np.ndarray
    arrival: np.ndarray
    series: dict = field(default_factory=dict)
    stopped: bool = False
    steps: int = 0
    outflow: float = 0.0
    dissipated: float = 0.0
    capped: int = 0
    eroded: np.ndarray | None = None
    deposited: np.ndarray | None = None
    erodible_left: np.ndarray | None = None
    exhausted: int = 0


@dataclass(frozen=True)
class MassLaw:
    """Entrainment and deposition of a flow (:mod:`runout.flow.mass`): the lumped laws' parameters per cell.

    Parameters
    ----------
    erodible : numpy.ndarray
        Erodible material per cell, volume per unit horizontal area [m] (the case's
        ``erodible_depth`` raster, south-up), >= 0; zeros: none.
    E_s : float
        Entrainment rate [1/m], ``dV/ds = E_s V`` (McDougall and Hungr 2005).
    D_s : float
        Deposition rate on level ground [1/m].
    theta_dep : float
        Critical slope angle of deposition [rad]; cells with erodible ground do not deposit.

    References
    ----------
    .. [1] S. McDougall and O. Hungr (2005), Can. Geotech. J. 42, 1437-1448.
    .. [2] J. R. Keck et al. (2024), Earth Surf. Dynam. 12, 1165-1191.
    """

    erodible: np.ndarray
    E_s: float = 0.0
    D_s: float = 0.0
    theta_dep: float = 0.17453292519943295

    @property
    def active(self) -> bool:
        """Whether the law can change any mass: ``E_s > 0`` on some erodible cell, or ``D_s > 0``."""
        return (self.E_s > 0.0 and bool((self.erodible > 0.0).any())) or self.D_s > 0.0


def tangential_speed(V, qx, qy, geo: BedGeometry) -> np.ndarray:
    """Speed along the bed [m/s]: ``|u_t| = sqrt(|U|^2 + (U.grad b)^2)``, ``U = q / V`` (0 where dry).

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area [m]; a cell at most ``V_DRY`` is dry.
    qx, qy : numpy.ndarray
        Momentum per unit horizontal area [m2/s].
    geo : BedGeometry
        The bed (its slope ``bx, by`` [-]).

    Returns
    -------
    numpy.ndarray
        The speed along the bed per cell [m/s].
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        wet = V > core.V_DRY
        ux = np.where(wet, qx / np.where(wet, V, 1.0), 0.0)
        uy = np.where(wet, qy / np.where(wet, V, 1.0), 0.0)
    return np.sqrt(ux * ux + uy * uy + (ux * geo.bx + uy * geo.by) ** 2)


def energies(V, qx, qy, geo: BedGeometry, cell_area: float, g: float) -> tuple[float, float]:
    """Kinetic and potential energy per unit density [m5/s2].

    ``sum V |u_t|^2 / 2 dA`` and ``sum g V (B + w/2) dA`` with ``w = c^2 V`` and ``B`` the
    scheme's bed (the centroid term that makes the earth pressure ``g w^2 / 2``
    conservative; Savage & Hutter 1989).

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area [m].
    qx, qy : numpy.ndarray
        Momentum per unit horizontal area [m2/s].
    geo : BedGeometry
        The bed.
    cell_area : float
        A cell's horizontal area ``dA = dx dy`` [m2].
    g : float
        Gravitational acceleration [m/s2].

    Returns
    -------
    E_k : float
        Kinetic energy per unit density [m5/s2].
    E_p : float
        Potential energy per unit density [m5/s2], from the bed's datum.

    References
    ----------
    .. [1] S. B. Savage, K. Hutter (1989), The motion of a finite mass of granular material down a
       rough incline, J. Fluid Mech. 199, 177-215.
    """
    s = tangential_speed(V, qx, qy, geo)
    Ek = 0.5 * float(np.sum(V * s * s)) * cell_area
    Ep = g * float(np.sum(V * (geo.B + 0.5 * geo.c2 * V))) * cell_area
    return Ek, Ep


class _Work:
    """Scratch arrays of one run (allocated once; the kernels work on views of the window)."""

    def __init__(self, shape):
        ny, nx = shape
        self.Ux, self.Uy, self.k = np.zeros(shape), np.zeros(shape), np.ones(shape)
        self.F, self.G = np.zeros((ny, nx + 1, 6)), np.zeros((ny + 1, nx, 6))
        self.V1, self.qx1, self.qy1 = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.V2, self.qx2, self.qy2 = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.D = np.zeros(ny)
        self.s_cap, self.capped = None, 0
        self.share, self.drained = np.ones(shape), 0


#: cells added on every side of the wet cells' bounding box: the two of the reconstruction's
#: stencil and one over which a front can advance in a step (the CFL number is below 1)
MARGIN = 4


def window(V, margin: int = MARGIN, within: tuple[slice, slice] | None = None) -> tuple[slice, slice]:
    """Rows and columns of the wet cells' bounding box grown by ``margin`` cells.

    Outside it every cell is dry and stays dry for a step, so no flux can cross its edges.

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area [m]; a cell with any nonzero volume counts as wet.
    margin : int, optional
        Cells added on every side [-] (:data:`MARGIN`).
    within : tuple of (slice, slice), optional
        A window known to hold every wet cell (the last step's: a step wets no cell outside
        it), searched instead of the whole grid.

    Returns
    -------
    tuple of (slice, slice)
        The rows and the columns, clipped to the grid; two empty slices when no cell is wet.
    """
    J, I = within if within is not None else (slice(0, V.shape[0]), slice(0, V.shape[1]))
    sub = V[J, I]
    rows = np.flatnonzero(sub.any(axis=1))
    cols = np.flatnonzero(sub.any(axis=0))
    if rows.size == 0:
        return slice(0, 0), slice(0, 0)
    ny, nx = V.shape
    return (slice(max(J.start + rows[0] - margin, 0), min(J.start + rows[-1] + margin + 1, ny)),
            slice(max(I.start + cols[0] - margin, 0), min(I.start + cols[-1] + margin + 1, nx)))


def _stage(V, qx, qy, geo, w, out, win, dx, dy, g, dt, order, k_act, k_pass, friction, rc):
    """One forward Euler stage on the window ``win``, then the implicit basal resistance;
    returns the energy it dissipated [m5/s2] and the volume that left the grid [m3]."""
    J, I = win
    ny, nx = J.stop - J.start, I.stop - I.start
    Vw, qxw, qyw = V[J, I], qx[J, I], qy[J, I]
    Ux, Uy, k = w.Ux[J, I], w.Uy[J, I], w.k[J, I]
    sg = geo.sub(J, I)
    bx, by, hxx, hxy, hyy, c2 = sg.bx, sg.by, sg.hxx, sg.hxy, sg.hyy, sg.c2
    F, G, D = w.F[:ny, :nx + 1], w.G[:ny + 1, :nx], w.D[:ny]
    core.velocities(Vw, qxw, qyw, Ux, Uy)
    if k_act != 1.0 or k_pass != 1.0:
        core.earth_pressure(Ux, Uy, Vw, dx, dy, k_act, k_pass, k)
    core.x_faces(Vw, Ux, Uy, sg.B, sg.bfx, c2, k, g, order, F)
    core.y_faces(Vw, Ux, Uy, sg.B, sg.bfy, c2, k, g, order, G)
    Vo, qxo, qyo = (a[J, I] for a in out)
    w.drained += core.drain_limit(Vw, F, G, dx, dy, dt, w.share[J, I])
    core.euler_update(Vw, qxw, qyw, Ux, Uy, F, G, bx, by, hxx, hxy, hyy, c2, dx, dy, g, dt, Vo, qxo, qyo)
    friction(Vo, qxo, qyo, bx, by, hxx, hxy, hyy, c2, dt, rc, D)
    if w.s_cap is not None:  # the guard: no cell faster than twice free fall from the release's top
        s = tangential_speed(Vo, qxo, qyo, sg)
        over = s > w.s_cap[J, I]
        if over.any():
            f = np.where(over, w.s_cap[J, I] / np.where(over, s, 1.0), 1.0)
            qxo *= f
            qyo *= f
            w.capped += int(over.sum())
    out_flow = dt * (np.sum(F[:, -1, 0]) - np.sum(F[:, 0, 0])) * dy + dt * (np.sum(G[-1, :, 0]) - np.sum(G[0, :, 0])) * dx
    return float(np.sum(D)) * dx * dy, float(out_flow)


def _friction_of(resist):
    """The friction stage ``f(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated)`` of a basal law:
    a registered rheology's own, cached on disk (:class:`runout.flow.basal.ColumnLaw`), or
    :func:`runout.flow.core.friction_stage` around a law given as a Numba function."""
    own = getattr(resist, "friction_stage", None)
    if own is not None:
        return own

    def friction(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated):
        core.friction_stage(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, resist, rc, dissipated)

    return friction


def check_threads(threads) -> int:
    """``--threads``: a count of Numba threads in [1, the threads Numba was started with].

    Parameters
    ----------
    threads : int
        The threads asked for [-].

    Returns
    -------
    int
        The same count.

    Raises
    ------
    runout.params.ParameterError
        A count that is not an integer in that range (it was clipped to it silently).
    """
    import numba

    from ..params import ParameterError

    top = int(numba.config.NUMBA_NUM_THREADS)
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= top:
        raise ParameterError(f"--threads must be an integer in [1, {top}] (Numba's threads on this machine, NUMBA_NUM_THREADS); got {threads!r}")
    return int(threads)


def run(geo: BedGeometry, V0, dx: float, dy: float, t_end: float, resist: Callable, rc, *, g: float = 9.81, order: int = 2,
        cfl: float = 0.25, k_act: float = 1.0, k_pass: float = 1.0, q0=None, h_arrival: float = 0.1, dt_series: float = 1.0,
        dt_max: float = 1.0, progress: Callable | None = None, stop_at_rest: bool = True, threads: int | None = None,
        speed_cap: bool = False, mass: MassLaw | None = None) -> FlowResult:
    """Integrate the depth-averaged equations from the release ``V0`` to ``t_end`` or to rest.

    Parameters
    ----------
    geo : BedGeometry
        The bed (:func:`bed_geometry`).
    V0 : array (ny, nx)
        Release: volume per unit horizontal area [m] (the vertical thickness).
    dx, dy : float
        Cell size [m].
    t_end : float
        End time [s].
    resist : numba function or runout.flow.basal.ColumnLaw
        Basal resistance per unit mass, ``resist(s, h, c, kbar, rc, scratch)`` [m/s2]
        (:func:`runout.flow.core.coulomb_voellmy`; compiled in each process), or a rheology's
        (:func:`runout.flow.basal.basal_law`; compiled once and cached on disk).
    rc : array
        Its constants.
    g : float
        Gravity [m/s2].
    order : int
        1 (first order) or 2 (MUSCL-minmod and Heun).
    cfl : float
        Courant number on ``max_d (|U_d| + a) dt / d_d`` (1/4 keeps the reconstruction's
        thicknesses positive in 2D; Kurganov & Petrova 2007).
    k_act, k_pass : float
        Earth-pressure coefficients in spreading and converging flow [-] (1, 1: hydrostatic).
    q0 : tuple of arrays, optional
        Initial momentum ``(qx, qy)`` [m2/s]; zero by default.
    h_arrival : float
        Thickness normal to the bed at which a cell counts as reached [m].
    dt_series, dt_max : float
        Interval of the time series and longest step [s].
    progress : callable, optional
        Called as ``progress(t, t_end)`` after every recorded point.
    stop_at_rest : bool
        End as soon as every momentum is zero after a step (then nothing can change).
    speed_cap : bool
        An opt-in guard (off by default): hold every cell's speed along the bed to twice that
        of free fall from the release's top, ``2 sqrt(2 g (z_top - B))``; how often it acted
        is ``FlowResult.capped`` (cell stages).  It was needed while thin cells on steep,
        uneven slopes ran away (their layer pooled at the higher face: :func:`core._sides`);
        with that fixed it is not needed (docs/flow.md), and where it still acts it holds
        the thin films left behind a mass, which carry the mass's speed by the flux's
        diffusion near the top, where the local bound is small.
    threads : int, optional
        Numba threads for the cell loops (default: Numba's; 1 is faster on small grids and on
        a loaded machine, where every parallel region waits for its threads).
    mass : MassLaw, optional
        Entrainment and deposition (:mod:`runout.flow.mass`), applied once per step after the
        transport; ``None`` (or a law that cannot change any mass): the mass is constant and
        the run is the one without it, bit for bit.

    Returns
    -------
    FlowResult
        The final state, the maxima and arrival times per cell, and the time series.

    References
    ----------
    .. [1] docs/flow.md; the scheme of :mod:`runout.flow.core`.
    """
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(before if threads is None else check_threads(threads))
    try:
        return _run(geo, V0, dx, dy, t_end, resist, rc, g, order, cfl, k_act, k_pass, q0, h_arrival, dt_series, dt_max, progress, stop_at_rest, speed_cap,
                    mass if mass is not None and mass.active else None)
    finally:
        numba.set_num_threads(before)


def _run(geo, V0, dx, dy, t_end, resist, rc, g, order, cfl, k_act, k_pass, q0, h_arrival, dt_series, dt_max, progress, stop_at_rest, speed_cap, mass):
    """:func:`run`'s loop (its arguments, positional)."""
    V = np.array(V0, dtype=float)
    qx = np.zeros_like(V) if q0 is None else np.array(q0[0], dtype=float)
    qy = np.zeros_like(V) if q0 is None else np.array(q0[1], dtype=float)
    w = _Work(V.shape)
    if speed_cap:
        # a guard: twice the speed of free fall from the release's top surface, 2 sqrt(2 g (z_top - B))
        # (+ the initial speeds).  A parcel can exceed free fall, the pressure of the mass behind
        # working on it (Ritter's front runs at 2 sqrt(g h0), sqrt(2) times free fall from h0)
        top = float(np.max(np.where(V > 0, geo.B + geo.c2 * V, -np.inf)))
        s0 = float(tangential_speed(V, qx, qy, geo).max())
        w.s_cap = 2.0 * np.sqrt(2.0 * g * np.maximum(top - geo.B, 0.0)) + s0
    cell = dx * dy
    c = np.sqrt(geo.c2)
    h_max, v_max = c * V, tangential_speed(V, qx, qy, geo)
    arrival = np.where(c * V >= h_arrival, 0.0, np.nan)
    rc = np.asarray(rc, dtype=float)
    friction = _friction_of(resist)
    rows = {k: [] for k in SERIES}
    t, D, out_total, steps, stopped = 0.0, 0.0, 0.0, 0, False
    ex = _Exchange(mass, V.shape, cell)

    def record():
        Ek, Ep = energies(V, qx, qy, geo, cell, g)
        s = tangential_speed(V, qx, qy, geo)
        vol = float(V.sum()) * cell
        m = V * cell
        tot = max(float(m.sum()), 1e-300)
        ny, nx = V.shape
        X, Y = (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dy
        for key, val in zip(SERIES, (t, vol, float((m.sum(0) * X).sum()) / tot, float((m.sum(1) * Y).sum()) / tot,
                                     float((m * geo.B).sum()) / tot, Ek, Ep, D, float((m * s).sum()) / tot, float(s.max()),
                                     *ex.sums)):
            rows[key].append(val)
        if progress is not None:
            progress(t, t_end)

    record()
    next_rec = dt_series
    moving = int(bool(qx.any() or qy.any()))
    win = None
    while t < t_end:
        win = window(V, within=win)
        J, I = win
        Vw, Uxw, Uyw, kw, c2w = V[J, I], w.Ux[J, I], w.Uy[J, I], w.k[J, I], geo.c2[J, I]
        core.velocities(Vw, qx[J, I], qy[J, I], Uxw, Uyw)
        if k_act != 1.0 or k_pass != 1.0:
            core.earth_pressure(Uxw, Uyw, Vw, dx, dy, k_act, k_pass, kw)
        rate, _ = core.max_rate(Vw, Uxw, Uyw, c2w, kw, g, dx, dy)
        dt = min(cfl / rate if rate > 0 else dt_max, dt_max, t_end - t)
        if ex.law is not None:  # Strang splitting: half of the last step's mass change and half of this one's
            ex.step(V, qx, qy, geo.sub(J, I), win, ex.pending + 0.5 * dt, g, c, t, h_arrival, h_max, arrival)
        D1, o1 = _stage(V, qx, qy, geo, w, (w.V1, w.qx1, w.qy1), win, dx, dy, g, dt, order, k_act, k_pass, friction, rc)
        last = (w.V1, w.qx1, w.qy1)
        if order >= 2:
            D2, o2 = _stage(w.V1, w.qx1, w.qy1, geo, w, (w.V2, w.qx2, w.qy2), win, dx, dy, g, dt, order, k_act, k_pass, friction, rc)
            last = (w.V2, w.qx2, w.qy2)
            D += 0.5 * (D1 + D2)
            out_total += 0.5 * (o1 + o2)
        else:
            D += D1
            out_total += o1
        t += dt
        steps += 1
        sg = geo.sub(J, I)
        was_moving = moving
        moving = core.finish_step(V[J, I], qx[J, I], qy[J, I], *(a[J, I] for a in last), w.qx1[J, I], w.qy1[J, I], order >= 2,
                                  c[J, I], sg.bx, sg.by, t, h_arrival, h_max[J, I], v_max[J, I], arrival[J, I])
        if ex.law is not None:
            ex.pending = 0.5 * dt
            if t >= t_end:  # the last step: its second half now
                ex.step(V, qx, qy, sg, win, ex.pending, g, c, t, h_arrival, h_max, arrival)
                ex.pending = 0.0
        if not was_moving and not moving and stop_at_rest:
            stopped = True
            break
        if t >= next_rec - 1e-12 or t >= t_end:
            record()
            next_rec += dt_series
    if rows["t"][-1] != t:
        record()
    series = {k: np.asarray(v) for k, v in rows.items()}
    return FlowResult(t, V, c * V, qx, qy, h_max, v_max, arrival, series, stopped, steps, out_total, D, w.capped, *ex.fields())


class _Exchange:
    """The mass law's state over a run (:mod:`runout.flow.mass`): stores and running sums."""

    def __init__(self, law, shape, cell):
        self.law, self.cell = law, cell
        self.sums = [0.0] * 5  # entrained, deposited [m3]; Ejoin, Ein, Edep [m5/s2] (SERIES' last five)
        self.exhausted = 0
        self.pending = 0.0  # the time of mass change [s] owed to the last step (the second half of its Strang split)
        if law is not None:
            from . import mass

            self.kernel = mass.exchange
            self.erodible = np.array(law.erodible, dtype=float)
            self.depositable = ~(self.erodible > 0.0)
            self.eroded, self.deposited = np.zeros(shape), np.zeros(shape)
            self.totals = np.zeros((shape[0], len(mass.TOTALS)))
            self.S_c = float(np.tan(law.theta_dep))

    def step(self, V, qx, qy, sg, win, dt, g, c, t, h_arrival, h_max, arrival):
        """Apply the law over the time ``dt`` [s] on the window ``win`` (``sg`` its bed), then update the maxima."""
        J, I = win
        tot = self.totals[:J.stop - J.start]
        law = self.law
        self.kernel(V[J, I], qx[J, I], qy[J, I], sg.B, sg.bx, sg.by, sg.c2, self.erodible[J, I], self.depositable[J, I], dt,
                    law.E_s, law.D_s, self.S_c, g, self.eroded[J, I], self.deposited[J, I], tot)
        t0, t1, t2, t3, t4, t5 = tot.sum(axis=0)
        for k, v in enumerate((t0 * self.cell, t1 * self.cell, t2 * self.cell, t3 * self.cell, t4 * self.cell)):
            self.sums[k] += v
        self.exhausted += int(t5)
        hw = c[J, I] * V[J, I]  # an entrained cell is thicker after the step than finish_step saw
        np.maximum(h_max[J, I], hw, out=h_max[J, I])
        arr = arrival[J, I]
        arr[np.isnan(arr) & (hw >= h_arrival)] = t

    def fields(self):
        """``FlowResult``'s eroded, deposited, erodible_left and exhausted."""
        if self.law is None:
            return None, None, None, 0
        return self.eroded, self.deposited, self.erodible, self.exhausted
