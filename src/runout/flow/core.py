"""The compiled core of the flow solver: one explicit step of the depth-averaged equations.

Arrays in, arrays out; every loop is over cells, compiled by Numba and spread over the cores
(``prange`` over rows).  No Python runs per cell.  The equations and the scheme are those of
docs/flow.md; in short, on the DEM's horizontal grid (rows ``j`` along ``y``, columns ``i``
along ``x``, spacings ``dx``, ``dy`` [m]):

* state per cell: ``V`` [m], the volume per unit horizontal area (the vertical thickness;
  the thickness normal to the bed is ``h = c V`` with ``c = cos(zeta) = (1 + |grad b|^2)^-1/2``),
  and ``q = V U`` [m^2/s], ``U`` the horizontal projection of the velocity, which is
  tangent to the bed;
* ``dV/dt + div(V U) = 0``;
* ``dq/dt + div(V U U) + grad(k g w^2 / 2) = -g w grad(b) - w grad(b) (U.Hb.U) - F``, with
  ``w = c^2 V = c h`` (the normal stress at the bed is ``rho g w``), ``Hb`` the Hessian of the
  bed (the centripetal term that keeps the mass on a curved bed) and ``F`` the basal
  resistance (applied implicitly, :func:`friction_stage`);
* the bed is continuous and piecewise bilinear (its corners the means of the DEM's cells
  around them), so both sides of a face see one bed and a layer thinner than the bed's step
  between two cells keeps its full weight on a steep slope (the failure of the hydrostatic
  reconstruction that Delestre et al. 2012 show); the surface ``w + B`` is reconstructed by
  MUSCL (minmod) with Kurganov & Petrova's (2007) correction that keeps ``w >= 0`` at the
  faces, and a cell's lower face keeps at least half its ``w`` (:func:`_sides`: a thin layer
  on an uneven steep slope is not pooled at its higher face, where it could not drain); the
  velocities by MUSCL (minmod); fluxes by HLL, limited where a cell would lose more than it
  holds (:func:`drain_limit`, Bollermann et al. 2013); the bed-slope source is theirs,
  which balances the fluxes of a lake at rest exactly; Heun's method in time (SSP-RK2, a
  convex combination of two forward Euler steps, so positivity carries over).

References
----------
.. [1] E. Audusse, F. Bouchut, M.-O. Bristeau, R. Klein, B. Perthame (2004), A fast and stable
   well-balanced scheme with hydrostatic reconstruction for shallow water flows, SIAM J. Sci.
   Comput. 25(6), 2050-2065, doi:10.1137/S1064827503431090.
.. [2] A. Kurganov, G. Petrova (2007), A second-order well-balanced positivity preserving
   central-upwind scheme for the Saint-Venant system, Commun. Math. Sci. 5(1), 133-160.
.. [3] O. Delestre, S. Cordier, F. Darboux, F. James (2012), A limitation of the hydrostatic
   reconstruction technique for shallow water equations, C. R. Math. 350, 677-681.
.. [4] F. Bouchut, M. Westdickenberg (2004), Gravity driven shallow water models for arbitrary
   topography, Commun. Math. Sci. 2(3), 359-389.
.. [5] E. F. Toro (2001), Shock-capturing methods for free-surface shallow flows, Wiley.
.. [6] A. Mangeney-Castelnau, J.-P. Vilotte, M.-O. Bristeau, B. Perthame, F. Bouchut, C. Simeoni,
   S. Yerneni (2003), Numerical modeling of avalanches based on Saint Venant equations using a
   kinetic scheme, J. Geophys. Res. 108(B11), 2527, doi:10.1029/2002JB002024.
.. [7] A. Bollermann, G. Chen, A. Kurganov, S. Noelle (2013), A well-balanced reconstruction of
   wet/dry fronts for the shallow water equations, J. Sci. Comput. 56, 267-290.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange
from numba.core import types
from numba.extending import overload

_NJ = dict(cache=True, error_model="numpy", fastmath=False)

#: a film [m]: below this volume per unit area a cell carries no velocity (its momentum is
#: set to 0) and the fluxes see it as dry (mass flows in, not out; it keeps its volume).  It
#: ends the slow bleed of films left on a slope steeper than the friction, which would keep a
#: deposit below them from ever coming to rest
V_DRY = 1.0e-4

#: the least share of a cell's ``w`` at its lower face [-] (:func:`_sides`): the minmod
#: reconstruction of ``w`` itself leaves at least this much at either face
LOW_FACE = 0.5


@numba.njit(inline="always", **_NJ)
def _wet(v):
    return v if v > V_DRY else 0.0


@numba.njit(inline="always", **_NJ)
def _minmod(a, b):
    if a * b <= 0.0:
        return 0.0
    return a if abs(a) < abs(b) else b


@numba.njit(**_NJ)
def velocities(V, qx, qy, Ux, Uy):
    """Horizontal velocity ``U = q / V`` [m/s] per cell, zero where ``V <= V_DRY`` [m].

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    qx, qy : numpy.ndarray
        Momentum per unit horizontal area, ``V U`` [m^2/s].
    Ux, Uy : numpy.ndarray
        Output: the velocity's components [m/s], written in place.
    """
    ny, nx = V.shape
    for j in prange(ny):
        for i in range(nx):
            v = V[j, i]
            if v > V_DRY:
                Ux[j, i] = qx[j, i] / v
                Uy[j, i] = qy[j, i] / v
            else:
                Ux[j, i] = 0.0
                Uy[j, i] = 0.0


@numba.njit(**_NJ)
def earth_pressure(Ux, Uy, V, dx, dy, k_act, k_pass, kcell):
    """Earth pressure coefficient per cell [-], active where the flow spreads, passive where it converges.

    ``k_act`` where ``div U > 0``, ``k_pass`` where ``div U < 0``, 1 at rest or in a dry cell
    (Savage & Hutter 1989; with ``k_act = k_pass = 1`` the pressure is hydrostatic).

    Parameters
    ----------
    Ux, Uy : numpy.ndarray
        Horizontal velocity per cell [m/s] (:func:`velocities`).
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    dx, dy : float
        Grid spacings [m].
    k_act, k_pass : float
        Active and passive earth pressure coefficients [-].
    kcell : numpy.ndarray
        Output: the coefficient per cell [-], written in place.

    References
    ----------
    .. [1] S. B. Savage, K. Hutter (1989), The motion of a finite mass of granular material down a
       rough incline, J. Fluid Mech. 199, 177-215.
    """
    ny, nx = V.shape
    for j in prange(ny):
        for i in range(nx):
            if V[j, i] <= V_DRY:
                kcell[j, i] = 1.0
                continue
            ie, iw = min(i + 1, nx - 1), max(i - 1, 0)
            jn, js = min(j + 1, ny - 1), max(j - 1, 0)
            div = (Ux[j, ie] - Ux[j, iw]) / ((ie - iw) * dx) + (Uy[jn, i] - Uy[js, i]) / ((jn - js) * dy)
            kcell[j, i] = k_act if div > 0.0 else (k_pass if div < 0.0 else 1.0)


@numba.njit(inline="always", **_NJ)
def _face(wL, unL, utL, wR, unR, utR, kf, c2f, g):
    """HLL flux across one face from the reconstructed states on both sides: ``w = c h`` [m]
    (both on the face's one bed, so no further reconstruction is needed), normal and
    tangential velocity [m/s]; ``kf`` the face's earth-pressure coefficient, ``c2f`` its
    ``cos^2(zeta)``.  Returns the mass flux [m^2/s] and the normal and tangential momentum
    fluxes [m^3/s^2].  Wave speeds: Einfeldt's bounds, and beside a dry side the exact speed
    of a wet/dry front, ``u + 2a`` (Toro 2001, ch. 10)."""
    if wL <= 0.0 and wR <= 0.0:
        return 0.0, 0.0, 0.0
    if wL <= 0.0:
        unL = 0.0
        utL = 0.0
    if wR <= 0.0:
        unR = 0.0
        utR = 0.0
    gk = 0.5 * kf * g
    if unL == 0.0 and unR == 0.0 and utL == 0.0 and utR == 0.0:
        # both sides at rest: the exact flux, pressure only, without HLL's diffusion (which would
        # move mass out of a pile that friction holds at rest)
        return 0.0, 0.5 * gk * (wL * wL + wR * wR), 0.0
    VL = wL / c2f  # conserved states at the face: V = w / c^2
    VR = wR / c2f
    cL = np.sqrt(kf * g * c2f * wL)  # celerity: a^2 = k g c^2 w
    cR = np.sqrt(kf * g * c2f * wR)
    if wR <= 0.0:
        sL, sR = min(unL - cL, 0.0), max(unL + 2.0 * cL, 0.0)
    elif wL <= 0.0:
        sL, sR = min(unR - 2.0 * cR, 0.0), max(unR + cR, 0.0)
    else:
        sL = min(min(unL - cL, unR - cR), 0.0)
        sR = max(max(unL + cL, unR + cR), 0.0)
    qL = VL * unL
    qR = VR * unR
    fL1 = qL * unL + gk * wL * wL
    fR1 = qR * unR + gk * wR * wR
    inv = 1.0 / (sR - sL)
    f0 = (sR * qL - sL * qR + sL * sR * (VR - VL)) * inv
    f1 = (sR * fL1 - sL * fR1 + sL * sR * (qR - qL)) * inv
    f2 = (sR * qL * utL - sL * qR * utR + sL * sR * (VR * utR - VL * utL)) * inv
    return f0, f1, f2


@numba.njit(inline="always", **_NJ)
def _recon(m, c, p, order):
    """Half the minmod-limited slope of a cell (``order = 2``) or zero (``order = 1``)."""
    if order < 2:
        return 0.0
    return 0.5 * _minmod(c - m, p - c)


@numba.njit(inline="always", **_NJ)
def _sides(wc, Bm, Bc, Bp, em, ep, bW, bE, order):
    """A cell's ``w = c h`` [m] at its two faces, ``(w_W, w_E)``, from its ``w`` and bed ``Bc``
    and its neighbours' surfaces ``em``, ``ep`` (``eta = w + B``, ``w = 0`` where dry) and beds
    ``Bm``, ``Bp``; ``bW``, ``bE`` are the face beds, whose mean is ``Bc``.

    The surface ``eta`` is reconstructed with a minmod slope (a lake at rest stays flat), and
    where that leaves a face dry, tilted to put all the layer at the other face (``2 w``,
    Kurganov & Petrova 2007).  Then the cell's **lower** face keeps at least half of the
    cell's ``w`` (:data:`LOW_FACE`): where the layer is thinner than the changes of the bed's
    step from cell to cell (a steep or uneven slope), the surface's slope would pool it at the
    higher face, and the cell could not drain downhill while gravity and the centripetal load
    still accelerated it (an energy source: the runaway of docs/flow.md).  A lake at rest, a
    layer ponded at its lower face (a shoreline, a deposit's toe) and a layer on a plane are
    untouched (their lower face holds more).  The faces' mean stays the cell's ``w``; both are
    >= 0."""
    if wc <= 0.0:
        return 0.0, 0.0
    if order < 2:
        return wc, wc
    ec = wc + Bc
    d = 0.5 * _minmod(ec - em, ep - ec)
    wE = ec + d - bE
    wW = ec - d - bW
    if wE < 0.0:
        wE, wW = 0.0, 2.0 * wc
    elif wW < 0.0:
        wE, wW = 2.0 * wc, 0.0
    low = LOW_FACE * wc
    if bE < bW and wE < low:
        wE, wW = low, 2.0 * wc - low
    elif bW < bE and wW < low:
        wE, wW = 2.0 * wc - low, low
    return wW, wE


#: face rows per block of :func:`y_faces` (a block reconstructs the row south of its first face once more)
Y_BLOCK = 16


@numba.njit(inline="always", **_NJ)
def _cell(vm, vc, vp, c2m, c2c, c2p, Bm, Bc, Bp, bLo, bHi, unm, unc, unp, utm, utc, utp, order):
    """A cell's states at its two faces along one direction, ``(w_lo, w_hi, un_lo, un_hi, ut_lo,
    ut_hi)`` (``lo`` the face on the lower index: west or south), from the cell's and its two
    neighbours' ``V`` [m], ``c^2`` [-], bed [m] and normal and tangential velocities [m/s]
    (:func:`_sides`, :func:`_recon`); ``bLo``, ``bHi`` the face beds [m].  A dry cell
    (``V <= V_DRY``) gives zeros: :func:`_face` takes no velocity from a dry side."""
    if vc <= V_DRY:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    wLo, wHi = _sides(c2c * vc, Bm, Bc, Bp, c2m * _wet(vm) + Bm, c2p * _wet(vp) + Bp, bLo, bHi, order)
    dn = _recon(unm, unc, unp, order)
    dt = _recon(utm, utc, utp, order)
    return wLo, wHi, unc - dn, unc + dn, utc - dt, utc + dt


@numba.njit(inline="always", **_NJ)
def _face_into(F, a, b, dry, wL, unL, utL, wR, unR, utR, kL, kR, c2L, c2R, bf, g):
    """Face ``F[a, b]``: the HLL flux (:func:`_face`) of the two sides' states, or zero where
    both cells are dry (``dry``), the face's bed ``bf`` [m] and the two sides' ``w`` [m]."""
    if dry:
        F[a, b, 0], F[a, b, 1], F[a, b, 2] = 0.0, 0.0, 0.0
    else:
        f0, f1, f2 = _face(wL, unL, utL, wR, unR, utR, 0.5 * (kL + kR), 0.5 * (c2L + c2R), g)
        F[a, b, 0], F[a, b, 1], F[a, b, 2] = f0, f1, f2
    F[a, b, 3], F[a, b, 4], F[a, b, 5] = bf, wL, wR


@numba.njit(parallel=True, **_NJ)
def x_faces(V, Ux, Uy, B, bfx, c2, kcell, g, order, F):
    """HLL fluxes across the faces normal to ``x``, into ``F`` in place.

    ``F[j, f]`` is the face west of cell ``f`` (``f = 0 .. nx``).  The grid's edges are
    open: the outer state is the edge cell's with its inflowing normal velocity removed.

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    Ux, Uy : numpy.ndarray
        Horizontal velocity per cell [m/s] (:func:`velocities`).
    B : numpy.ndarray
        The cells' bed elevation [m] (a continuous, piecewise bilinear bed:
        :func:`runout.flow.solver.bed_geometry`).
    bfx : numpy.ndarray
        The bed at the faces normal to ``x`` [m], shape ``(ny, nx + 1)``.
    c2 : numpy.ndarray
        ``cos^2(zeta)`` of the bed per cell [-].
    kcell : numpy.ndarray
        Earth pressure coefficient per cell [-] (:func:`earth_pressure`).
    g : float
        Gravitational acceleration [m/s^2].
    order : int
        1: first order (no reconstruction); 2: MUSCL with minmod.
    F : numpy.ndarray
        Output, shape ``(ny, nx + 1, 6)``: ``F[..., 0:3]`` the mass [m^2/s] and x- and
        y-momentum [m^3/s^2] fluxes; ``F[..., 3]`` the face's bed [m]; ``F[..., 4:6]`` the
        west and east cells' ``w`` at the face [m].

    References
    ----------
    .. [1] A. Kurganov, G. Petrova (2007), Commun. Math. Sci. 5(1), 133-160 (the
       reconstruction); E. F. Toro (2001), Shock-capturing methods for free-surface shallow
       flows, Wiley (HLL, the wet/dry front).
    """
    ny, nx = V.shape
    for j in prange(ny):
        wW, wE, unW, unE, utW, utE = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        pw, pun, put = 0.0, 0.0, 0.0  # the east side of the cell west of the face
        for f in range(nx + 1):  # the face west of cell f: each cell's sides are reconstructed once
            if f < nx:
                im, ip = max(f - 1, 0), min(f + 1, nx - 1)
                wW, wE, unW, unE, utW, utE = _cell(V[j, im], V[j, f], V[j, ip], c2[j, im], c2[j, f], c2[j, ip], B[j, im], B[j, f], B[j, ip],
                                                   bfx[j, f], bfx[j, f + 1], Ux[j, im], Ux[j, f], Ux[j, ip], Uy[j, im], Uy[j, f], Uy[j, ip], order)
            iL, iR = max(f - 1, 0), min(f, nx - 1)
            if f == 0:  # open west edge: outer state = the edge cell's, no inflow
                wL, unL, utL, wR, unR, utR = wW, min(unW, 0.0), utW, wW, unW, utW
            elif f == nx:
                wL, unL, utL, wR, unR, utR = pw, pun, put, pw, max(pun, 0.0), put
            else:
                wL, unL, utL, wR, unR, utR = pw, pun, put, wW, unW, utW
            _face_into(F, j, f, V[j, iL] <= V_DRY and V[j, iR] <= V_DRY, wL, unL, utL, wR, unR, utR, kcell[j, iL], kcell[j, iR],
                       c2[j, iL], c2[j, iR], bfx[j, f], g)
            pw, pun, put = wE, unE, utE


@numba.njit(parallel=True, **_NJ)
def y_faces(V, Ux, Uy, B, bfy, c2, kcell, g, order, G):
    """HLL fluxes across the faces normal to ``y``, into ``G`` in place (as :func:`x_faces`).

    ``G[f, i]`` is the face south of cell ``f`` (``f = 0 .. ny``); momentum components in
    the order y, x.

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    Ux, Uy : numpy.ndarray
        Horizontal velocity per cell [m/s] (:func:`velocities`).
    B : numpy.ndarray
        The cells' bed elevation [m].
    bfy : numpy.ndarray
        The bed at the faces normal to ``y`` [m], shape ``(ny + 1, nx)``.
    c2 : numpy.ndarray
        ``cos^2(zeta)`` of the bed per cell [-].
    kcell : numpy.ndarray
        Earth pressure coefficient per cell [-].
    g : float
        Gravitational acceleration [m/s^2].
    order : int
        1: first order; 2: MUSCL with minmod.
    G : numpy.ndarray
        Output, shape ``(ny + 1, nx, 6)``: mass [m^2/s], y- and x-momentum [m^3/s^2]
        fluxes, the face's bed [m], the south and north cells' ``w`` at the face [m].
    """
    ny, nx = V.shape
    for bu in prange((ny + Y_BLOCK) // Y_BLOCK):  # blocks of face rows; each cell's sides are reconstructed once a block
        fa = np.int64(bu) * Y_BLOCK  # prange's index may be unsigned: f - 1 would turn float
        pw, pun, put = np.zeros(nx), np.zeros(nx), np.zeros(nx)  # the north sides of the row south of the face
        if fa > 0:
            j = fa - 1
            jm, jp = max(j - 1, 0), min(j + 1, ny - 1)
            for i in range(nx):
                _, pw[i], _, pun[i], _, put[i] = _cell(V[jm, i], V[j, i], V[jp, i], c2[jm, i], c2[j, i], c2[jp, i], B[jm, i], B[j, i], B[jp, i],
                                                       bfy[j, i], bfy[j + 1, i], Uy[jm, i], Uy[j, i], Uy[jp, i], Ux[jm, i], Ux[j, i], Ux[jp, i], order)
        for f in range(fa, min(fa + Y_BLOCK, ny + 1)):
            jL, jR = max(f - 1, 0), min(f, ny - 1)
            jm, jp = max(f - 1, 0), min(f + 1, ny - 1)
            wS, wN, unS, unN, utS, utN = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
            for i in range(nx):
                if f < ny:
                    wS, wN, unS, unN, utS, utN = _cell(V[jm, i], V[f, i], V[jp, i], c2[jm, i], c2[f, i], c2[jp, i], B[jm, i], B[f, i], B[jp, i],
                                                       bfy[f, i], bfy[f + 1, i], Uy[jm, i], Uy[f, i], Uy[jp, i], Ux[jm, i], Ux[f, i], Ux[jp, i], order)
                if f == 0:
                    wL, unL, utL, wR, unR, utR = wS, min(unS, 0.0), utS, wS, unS, utS
                elif f == ny:
                    wL, unL, utL, wR, unR, utR = pw[i], pun[i], put[i], pw[i], max(pun[i], 0.0), put[i]
                else:
                    wL, unL, utL, wR, unR, utR = pw[i], pun[i], put[i], wS, unS, utS
                _face_into(G, f, i, V[jL, i] <= V_DRY and V[jR, i] <= V_DRY, wL, unL, utL, wR, unR, utR, kcell[jL, i], kcell[jR, i],
                           c2[jL, i], c2[jR, i], bfy[f, i], g)
                pw[i], pun[i], put[i] = wN, unN, utN


@numba.njit(parallel=True, **_NJ)
def drain_limit(V, F, G, dx, dy, dt, share):
    """Scale the face fluxes out of any cell that would otherwise lose more than it holds in a step.

    The draining time step of Bollermann et al. (2013): a cell whose outgoing mass fluxes
    would take more than its volume ``V`` in ``dt`` gives only what it has; every flux out
    of it (mass and momentum, at each face where mass leaves it) is scaled by ``V / out``.
    Each face's flux is one number for both of its cells, so mass stays conserved to
    round-off, and ``V`` stays >= 0 without clipping.

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    F, G : numpy.ndarray
        The face fluxes of :func:`x_faces` and :func:`y_faces`, components 0-2 scaled in
        place.
    dx, dy : float
        Grid spacings [m].
    dt : float
        Time step [s].
    share : numpy.ndarray
        Work array ``(ny, nx)``: the share of each cell's outflow it can give [-].

    References
    ----------
    .. [1] A. Bollermann, G. Chen, A. Kurganov, S. Noelle (2013), A well-balanced
       reconstruction of wet/dry fronts for the shallow water equations, J. Sci. Comput.
       56, 267-290.
    """
    ny, nx = V.shape
    any_cut = 0
    for j in prange(ny):
        for i in range(nx):
            out = dt * ((max(F[j, i + 1, 0], 0.0) - min(F[j, i, 0], 0.0)) / dx + (max(G[j + 1, i, 0], 0.0) - min(G[j, i, 0], 0.0)) / dy)
            if out > V[j, i]:
                share[j, i] = V[j, i] / out
                any_cut += 1
            else:
                share[j, i] = 1.0
    if any_cut == 0:
        return 0
    for j in prange(ny):
        for f in range(nx + 1):
            m = F[j, f, 0]
            r = share[j, f - 1] if (m > 0.0 and f > 0) else (share[j, f] if (m < 0.0 and f < nx) else 1.0)
            if r < 1.0:
                F[j, f, 0] *= r
                F[j, f, 1] *= r
                F[j, f, 2] *= r
    for fu in prange(ny + 1):
        f = np.int64(fu)
        for i in range(nx):
            m = G[f, i, 0]
            r = share[f - 1, i] if (m > 0.0 and f > 0) else (share[f, i] if (m < 0.0 and f < ny) else 1.0)
            if r < 1.0:
                G[f, i, 0] *= r
                G[f, i, 1] *= r
                G[f, i, 2] *= r
    return any_cut


@numba.njit(parallel=True, **_NJ)
def euler_update(V0, qx0, qy0, Ux, Uy, F, G, bx, by, hxx, hxy, hyy, c2, dx, dy, g, dt, V1, qx1, qy1):
    """One forward Euler step of everything but the basal resistance.

    ``(V1, q1) = (V0, q0) + dt L(V, U)`` with ``L`` the flux divergence, the bed-slope
    source ``-g (w_e + w_w)/2 (b_e - b_w)/dx`` between the cell's face beds (Kurganov &
    Petrova 2007), and the centripetal term ``-w grad(b) (U.Hb.U)`` [m^2/s^2].

    Parameters
    ----------
    V0 : numpy.ndarray
        Volume per unit horizontal area at the step's start [m].
    qx0, qy0 : numpy.ndarray
        Momentum per unit horizontal area at the step's start [m^2/s].
    Ux, Uy : numpy.ndarray
        Horizontal velocity per cell [m/s] (:func:`velocities`).
    F, G : numpy.ndarray
        The face fluxes of :func:`x_faces` and :func:`y_faces`.
    bx, by : numpy.ndarray
        The bed's gradient per cell [-].
    hxx, hxy, hyy : numpy.ndarray
        The bed's Hessian per cell [1/m].
    c2 : numpy.ndarray
        ``cos^2(zeta)`` of the bed per cell [-].
    dx, dy : float
        Grid spacings [m].
    g : float
        Gravitational acceleration [m/s^2].
    dt : float
        Time step [s].
    V1, qx1, qy1 : numpy.ndarray
        Output: the state after the step, ``V`` [m] (at least 0) and ``q`` [m^2/s].

    References
    ----------
    .. [1] A. Kurganov, G. Petrova (2007), Commun. Math. Sci. 5(1), 133-160 (the bed-slope
       source); F. Bouchut, M. Westdickenberg (2004), Commun. Math. Sci. 2(3), 359-389
       (the centripetal term).
    """
    ny, nx = V0.shape
    for j in prange(ny):
        for i in range(nx):
            dV = -(F[j, i + 1, 0] - F[j, i, 0]) / dx - (G[j + 1, i, 0] - G[j, i, 0]) / dy
            # x-momentum: x-fluxes' normal component, y-fluxes' tangential one
            dqx = -(F[j, i + 1, 1] - F[j, i, 1]) / dx - (G[j + 1, i, 2] - G[j, i, 2]) / dy
            dqy = -(G[j + 1, i, 1] - G[j, i, 1]) / dy - (F[j, i + 1, 2] - F[j, i, 2]) / dx
            # bed-slope source between the cell's two face beds, with the cell's face states
            # (Kurganov & Petrova 2007): exactly balances the fluxes of a lake at rest
            dqx -= g * 0.5 * (F[j, i, 5] + F[j, i + 1, 4]) * (F[j, i + 1, 3] - F[j, i, 3]) / dx
            dqy -= g * 0.5 * (G[j, i, 5] + G[j + 1, i, 4]) * (G[j + 1, i, 3] - G[j, i, 3]) / dy
            v = V0[j, i]
            if v > V_DRY:
                ux, uy = Ux[j, i], Uy[j, i]
                w = c2[j, i] * v
                cent = hxx[j, i] * ux * ux + 2.0 * hxy[j, i] * ux * uy + hyy[j, i] * uy * uy
                dqx -= w * bx[j, i] * cent
                dqy -= w * by[j, i] * cent
            V1[j, i] = max(v + dt * dV, 0.0)  # >= 0 under the CFL limit but for round-off
            qx1[j, i] = qx0[j, i] + dt * dqx
            qy1[j, i] = qy0[j, i] + dt * dqy


@numba.njit(parallel=True, **_NJ)
def finish_step(V, qx, qy, Va, qxa, qya, qx1, qy1, heun, c, bx, by, t, h_arrival, h_max, v_max, arrival):
    """The end of a step, in place: the new state, its maxima and arrival times; whether anything moves.

    Heun's method (``heun``): ``V = (V + Va) / 2``, ``q = (q + qa) / 2`` with ``a`` the second
    Euler stage, but a cell that friction stopped in both stages (``q1 = qa = 0``) is at rest
    (Heun's mean would only halve its momentum every step, a creep that never ends).
    Otherwise the state is the stage's.  Then ``h_max``, ``v_max`` (the speed along the bed,
    ``sqrt(|U|^2 + (U.grad b)^2)``, 0 where ``V <= V_DRY``) and ``arrival`` (``t`` where it
    was NaN and ``h = c V >= h_arrival``).

    Parameters
    ----------
    V, qx, qy : numpy.ndarray
        The state at the step's start [m], [m^2/s]; overwritten with the new one.
    Va, qxa, qya : numpy.ndarray
        The last Euler stage's state [m], [m^2/s].
    qx1, qy1 : numpy.ndarray
        The first stage's momentum [m^2/s] (read only with ``heun``).
    heun : bool
        Heun's mean (second order) or the stage itself (first order).
    c : numpy.ndarray
        ``cos(zeta)`` of the bed per cell [-].
    bx, by : numpy.ndarray
        The bed's gradient per cell [-].
    t : float
        The time at the step's end [s].
    h_arrival : float
        Thickness normal to the bed at which a cell counts as reached [m].
    h_max, v_max, arrival : numpy.ndarray
        Largest thickness [m] and speed along the bed [m/s] per cell, first time reached [s];
        updated in place.

    Returns
    -------
    int
        The number of cells with a nonzero momentum after the step.
    """
    ny, nx = V.shape
    moving = 0
    for j in prange(ny):
        for i in range(nx):
            if heun:
                v = 0.5 * (V[j, i] + Va[j, i])
                if qx1[j, i] == 0.0 and qy1[j, i] == 0.0 and qxa[j, i] == 0.0 and qya[j, i] == 0.0:
                    px, py = 0.0, 0.0
                else:
                    px, py = 0.5 * (qx[j, i] + qxa[j, i]), 0.5 * (qy[j, i] + qya[j, i])
            else:
                v, px, py = Va[j, i], qxa[j, i], qya[j, i]
            V[j, i], qx[j, i], qy[j, i] = v, px, py
            h = c[j, i] * v
            if h > h_max[j, i]:
                h_max[j, i] = h
            if h >= h_arrival and np.isnan(arrival[j, i]):
                arrival[j, i] = t
            if px != 0.0 or py != 0.0:
                moving += 1
                if v > V_DRY:
                    ux, uy = px / v, py / v
                    sl = ux * bx[j, i] + uy * by[j, i]
                    s = np.sqrt(ux * ux + uy * uy + sl * sl)
                    if s > v_max[j, i]:
                        v_max[j, i] = s
    return moving


@numba.njit(**_NJ)
def max_rate(V, Ux, Uy, c2, kcell, g, dx, dy):
    """The bound of the time step's CFL condition [1/s] and the largest horizontal speed [m/s].

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    Ux, Uy : numpy.ndarray
        Horizontal velocity per cell [m/s] (:func:`velocities`).
    c2 : numpy.ndarray
        ``cos^2(zeta)`` of the bed per cell [-].
    kcell : numpy.ndarray
        Earth pressure coefficient per cell [-].
    g : float
        Gravitational acceleration [m/s^2].
    dx, dy : float
        Grid spacings [m].

    Returns
    -------
    rate : float
        The largest ``(|U_d| + a) / d`` over the wet cells and the two directions [1/s],
        ``a = sqrt(k g c^2 w)`` the celerity [m/s].
    umax : float
        The largest horizontal speed ``|U|`` [m/s].
    """
    ny, nx = V.shape
    rate = 0.0
    umax = 0.0
    for j in range(ny):
        for i in range(nx):
            v = V[j, i]
            if v > V_DRY:
                a = np.sqrt(kcell[j, i] * g * c2[j, i] * c2[j, i] * v)
                ux, uy = abs(Ux[j, i]), abs(Uy[j, i])
                rate = max(rate, max((ux + a) / dx, (uy + a) / dy))
                umax = max(umax, np.sqrt(ux * ux + uy * uy))
    return rate, umax


@numba.njit(inline="always", **_NJ)
def _implicit_speed(s0, dt, h, cb, kb, key, rc, scratch):
    """The tangential speed ``s`` [m/s] after a step ``dt`` [s] of the basal resistance alone,
    implicit: ``s = s0 - dt f(s)``, or 0 where ``s0 <= dt f(0)`` (the mass stops and stays:
    no creep; Mangeney-Castelnau et al. 2003).  ``f(s) = law_call(key, s, h, cb, kb, rc, scratch)`` [m/s^2] is
    the resistance per unit mass, non-decreasing in ``s`` for a unique root: exact at once for
    a speed-independent ``f``; else the root of the quadratic through ``f(0)``, ``f(s0/2)``,
    ``f(s0)`` (exact for Coulomb with the centripetal load, and for Voellmy's drag) is kept if
    it solves the equation to 1e-12, and otherwise narrows the bracket of the Illinois variant
    of regula falsi."""
    f0 = law_call(key, 0.0, h, cb, kb, rc, scratch)
    phi0 = dt * f0 - s0
    if phi0 >= 0.0:
        return 0.0
    lo, flo = 0.0, phi0
    hi = s0
    f1 = law_call(key, s0, h, cb, kb, rc, scratch)
    fhi = dt * f1
    if fhi <= 0.0:
        return s0
    if f1 == f0:  # the resistance does not depend on the speed here (Coulomb): the root at once
        return -phi0
    # a quadratic through f(0), f(s0/2), f(s0) (exact for Coulomb with the centripetal load and
    # for Voellmy's drag): its root, kept if it solves the equation; else it narrows the bracket
    fm = law_call(key, 0.5 * s0, h, cb, kb, rc, scratch)
    qa = dt * (2.0 * f1 + 2.0 * f0 - 4.0 * fm) / (s0 * s0)
    qb = 1.0 + dt * ((f1 - f0) / s0 - (2.0 * f1 + 2.0 * f0 - 4.0 * fm) / s0)
    disc = qb * qb - 4.0 * qa * phi0
    if disc >= 0.0 and qb + np.sqrt(disc) > 0.0:
        s = -2.0 * phi0 / (qb + np.sqrt(disc))
        if 0.0 < s < s0:
            fs = s + dt * law_call(key, s, h, cb, kb, rc, scratch) - s0
            if abs(fs) <= 1e-12 * s0:
                return s
            if fs > 0.0:
                hi, fhi = s, fs
            else:
                lo, flo = s, fs
    side = 0
    s = s0
    for _ in range(60):
        s = (lo * fhi - hi * flo) / (fhi - flo)
        fs = s + dt * law_call(key, s, h, cb, kb, rc, scratch) - s0
        if abs(fs) <= 1e-12 * s0 or hi - lo <= 1e-12 * s0:
            break
        if fs > 0.0:
            hi, fhi = s, fs
            if side == 1:
                flo *= 0.5
            side = 1
        else:
            lo, flo = s, fs
            if side == -1:
                fhi *= 0.5
            side = -1
    return s


def law_call(key, s, h, cb, kb, rc, scratch):
    """The basal law ``key`` at speed ``s``: ``key(s, h, cb, kb, rc, scratch)`` [m/s^2].

    In compiled code (inlined) ``key`` is either a law given as a Numba function, called so,
    or a registered rheology's dispatch id as a compile-time constant, whose column law
    :func:`runout.flow.basal.column_impl` gives (that module's overload; cached on disk, as
    :mod:`runout.stepper` selects its kernels).

    Parameters
    ----------
    key : callable or int
        The law: a Numba function, or a rheology's dispatch id.
    s : float
        Tangential speed [m/s].
    h : float
        Thickness normal to the bed [m].
    cb : float
        ``cos(zeta)`` of the bed [-].
    kb : float
        The bed's curvature along the motion [1/m].
    rc : numpy.ndarray
        The law's constants.
    scratch : numpy.ndarray
        The law's work space (zeros at the start of each row).

    Returns
    -------
    float
        The resistance per unit mass [m/s^2].
    """
    return key(s, h, cb, kb, rc, scratch)


@overload(law_call, inline="always", jit_options={"error_model": "numpy"})
def _law_call_overload(key, s, h, cb, kb, rc, scratch):
    if isinstance(key, types.Integer):  # a dispatch id: runout.flow.basal's overload (a constant), or numba.literally
        return None

    def impl(key, s, h, cb, kb, rc, scratch):
        return key(s, h, cb, kb, rc, scratch)

    return impl


@numba.njit(inline="always", **_NJ)
def friction_rows(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, key, rc, dissipated):
    """:func:`friction_stage`'s loop, with the law called as ``law_call(key, s, h, c, kbar, rc, scratch)``.

    Inlined into each caller (``prange`` over rows): :func:`friction_stage` for a law given as
    a function, and the cached kernel of :mod:`runout.flow.basal` for a registered rheology
    (``key`` its dispatch id, a compile-time constant).

    Parameters
    ----------
    V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated : numpy.ndarray or float
        As :func:`friction_stage`'s ([m], [m^2/s], [-], [1/m], [-], [s]).
    key : callable or int
        The law (:func:`law_call`): a Numba function, or a rheology's dispatch id.
    """
    ny, nx = V.shape
    for j in prange(ny):
        acc = 0.0
        scratch = np.zeros(rc.shape[0])  # the law's work space (a rheology's per-cell constants), zeros
        for i in range(nx):
            v = V[j, i]
            px, py = qx[j, i], qy[j, i]
            qn = np.sqrt(px * px + py * py)
            if qn == 0.0:
                continue
            gx, gy = bx[j, i], by[j, i]
            if v <= V_DRY:  # a film with no velocity of its own: its momentum goes, counted if it has mass (as
                # the kinetic energy of at least a film's volume: a cell drained to round-off in the step
                # keeps some momentum, whose q^2 / V would be no physical energy)
                if v > 0.0:
                    acc += 0.5 * (px * px + py * py + (px * gx + py * gy) ** 2) / max(v, V_DRY)
                qx[j, i] = 0.0
                qy[j, i] = 0.0
                continue
            ex, ey = px / qn, py / qn
            slope = ex * gx + ey * gy
            dirf = 1.0 / np.sqrt(1.0 + slope * slope)  # |U| / |u_t|
            s0 = qn / (v * dirf)
            c = np.sqrt(c2[j, i])
            kb = c * dirf * dirf * (hxx[j, i] * ex * ex + 2.0 * hxy[j, i] * ex * ey + hyy[j, i] * ey * ey)
            s = _implicit_speed(s0, dt, c * v, c, kb, key, rc, scratch)
            acc += 0.5 * v * (s0 * s0 - s * s)
            r = s / s0
            qx[j, i] = px * r
            qy[j, i] = py * r
        dissipated[j] = acc


@numba.njit(parallel=True, cache=False, error_model="numpy")  # not cached: it is compiled for each law's function
def friction_stage(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, resist, rc, dissipated):
    """The basal resistance over a step ``dt`` [s], implicit, on ``q`` in place.

    The resistance acts along the bed against the tangential velocity ``u_t`` (horizontal
    projection ``U``, ``|u_t|^2 = |U|^2 + (U.grad b)^2``); its speed ``s = |u_t|`` follows
    ``s = s* - dt f(s)`` (:func:`_implicit_speed`) and ``q`` keeps its direction.  The
    resistance is called as ``resist(s, h, c, kbar, rc, scratch)`` (``scratch`` a work array
    of ``len(rc)`` floats, zeros at the start of each row) with ``h = c V`` the thickness
    normal to the bed [m], ``c = cos(zeta)`` and ``kbar = c (U.Hb.U) / s^2`` [1/m], the bed's
    curvature along the motion, so that the normal load per unit weight is
    ``c + kbar s^2 / g`` (the lumped engine's ``cbar + kbar u^2 / g``, docs/paths.md).
    ``dissipated[j]`` gets row ``j``'s kinetic energy removed, ``sum V (s*^2 - s^2) / 2``
    [m^3/s^2 per unit horizontal area: times rho dx dy for J].

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area per cell [m], shape ``(ny, nx)``.
    qx, qy : numpy.ndarray
        Momentum per unit horizontal area [m^2/s], changed in place.
    bx, by : numpy.ndarray
        The bed's gradient per cell [-].
    hxx, hxy, hyy : numpy.ndarray
        The bed's Hessian per cell [1/m].
    c2 : numpy.ndarray
        ``cos^2(zeta)`` of the bed per cell [-].
    dt : float
        Time step [s].
    resist : callable
        The basal law, a Numba function ``resist(s, h, c, kbar, rc, scratch)`` returning
        the resistance per unit mass [m/s^2] (e.g. :func:`coulomb_voellmy`).
    rc : numpy.ndarray
        The law's constants.
    dissipated : numpy.ndarray
        Output, one value per row [m^3/s^2 per unit horizontal area].

    References
    ----------
    .. [1] A. Mangeney-Castelnau et al. (2003), J. Geophys. Res. 108(B11), 2527 (the implicit
       friction that stops without creep).
    """
    friction_rows(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, resist, rc, dissipated)


@numba.njit(inline="always", **_NJ)
def coulomb_voellmy(s, h, cb, kb, rc, scratch):
    """Resistance per unit mass [m/s^2] of the built-in basal law: Coulomb friction with Voellmy's drag.

    ``f = g n tan(delta) + g s^2 / (xi h)``, ``n = max(cb + curv kb s^2 / g, 0)`` the normal
    load per unit weight.

    Parameters
    ----------
    s : float
        Tangential speed [m/s].
    h : float
        Thickness normal to the bed [m] (floored at 1e-12 m).
    cb : float
        ``cos(zeta)`` of the bed [-].
    kb : float
        The bed's curvature along the motion [1/m].
    rc : numpy.ndarray
        ``(g [m/s^2], tan(delta) [-], 1/xi [s^2/m], curv [0 or 1])``.
    scratch : numpy.ndarray
        Unused (the signature of every basal law).

    Returns
    -------
    float
        The resistance per unit mass ``f`` [m/s^2].

    References
    ----------
    .. [1] S. B. Savage, K. Hutter (1989), The motion of a finite mass of granular material down a
       rough incline, J. Fluid Mech. 199, 177-215.
    .. [2] A. Voellmy (1955), Über die Zerstörungskraft von Lawinen, Schweizerische Bauzeitung 73.
    """
    g = rc[0]
    n = max(cb + rc[3] * kb * s * s / g, 0.0)
    return g * n * rc[1] + g * s * s * rc[2] / max(h, 1e-12)
