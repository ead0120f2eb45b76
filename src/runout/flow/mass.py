"""Mass change in the depth-averaged flow: entrainment and deposition cell by cell.

The lumped engine's two laws (docs/entrainment.md, :mod:`runout.entrainment`), written per
cell with the same parameters (``E_s``, ``D_s``, ``theta_dep``; one declaration in
:mod:`runout.params`).  The lumped block's volume changes with its centroid's travel ``s``
along the path, ``dV/ds = E_s V`` (McDougall and Hungr 2005) and
``dV/ds = -D_s f(S) V`` (Carretier et al. 2016; Keck et al. 2024).  Per unit horizontal
area, with ``|u_t|`` the speed along the bed, the local forms are::

    dV/dt = E_s V |u_t|              on a cell with erodible material left,
    dV/dt = -D_s f(S) V |u_t|        on a cell without erodible ground,

``f(S) = 1 - (S / S_c)^2`` for ``0 < S < S_c = tan(theta_dep)`` and 1 for ``S <= 0``, ``S``
the bed's descending slope along the flow's direction.  The first is DAN3D's erosion rate
``dh/dt = E_s h |u|`` (McDougall and Hungr 2005).  Summed over a layer moving as one
(every cell at the speed ``u``) both give ``dV_total/dt = E V_total u``, the lumped law.  :func:`exchange` applies them between
the transport steps (Strang splitting: half a step before the transport and half after, the
halves of consecutive steps in one call), each integrated exactly over its time ``dt``: an
entrained cell keeps its momentum, so ``V |u_t| = |q_t|`` stays and ``dV = E_s |q_t| dt``; a
depositing cell keeps its velocity, so ``V`` falls by ``exp(-D_s f(S) |u_t| dt)``.

* Entrained material joins at rest: the momentum ``q`` is unchanged, the speed falls, and
  the kinetic energy lost is ``E_join``; the potential energy the new mass has in the layer
  is ``E_in``.  The bed is **fixed** (no bed evolution, as DAN3D): the eroded depth is taken
  from the cell's erodible store (``erodible``, volume per unit horizontal area [m]) and
  added to ``V``; it is limited by what is left (``exhausted`` counts the cells used up).
* Deposited material leaves with the layer's own velocity: ``U = q / V`` is unchanged,
  ``q`` falls in proportion to ``V``, and it carries away its kinetic and potential energy,
  ``E_dep``.

So ``V_grid + outflow + deposited - eroded`` is the release to round-off, and
``E_p + E_k + E_d + E_join - E_in + E_dep`` the initial energy to the scheme's truncation
error, as without mass change (docs/flow.md).  Arrays in, arrays out, compiled (Numba).

References
----------
.. [1] S. McDougall and O. Hungr (2005), Dynamic modelling of entrainment in rapid landslides,
   Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064.
.. [2] S. Carretier, P. Martinod, M. Reich and Y. Godderis (2016), Modelling sediment clasts
   transport during landscape evolution, Earth Surf. Dynam. 4, 237-251,
   doi:10.5194/esurf-4-237-2016.
.. [3] J. R. Keck, E. Istanbulluoglu, B. Campforts, G. Tucker and A. Horner-Devine (2024), A
   landslide runout model for sediment transport, landscape evolution, and hazard assessment
   applications, Earth Surf. Dynam. 12, 1165-1191, doi:10.5194/esurf-12-1165-2024.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from .core import V_DRY, _NJ

#: what :func:`exchange` sums per row, in this order: the volumes [m] eroded and deposited per
#: unit horizontal area, and the energies [m^3/s^2 per unit horizontal area] ``E_join``,
#: ``E_in``, ``E_dep`` (the lumped budget's terms, :data:`runout.outcome.BUDGET`), and the
#: cells whose erodible store was used up
TOTALS = ("eroded", "deposited", "Ejoin", "Ein", "Edep", "exhausted")


@numba.njit(inline="always", **_NJ)
def _ep(v, B, c2, g):
    """Potential energy per unit density and horizontal area of a column [m^3/s^2]:
    ``g V (B + c^2 V / 2)`` (the flow's, :func:`runout.flow.solver.energies`)."""
    return g * v * (B + 0.5 * c2 * v)


@numba.njit(parallel=True, **_NJ)
def exchange(V, qx, qy, B, bx, by, c2, erodible, depositable, dt, E_s, D_s, S_c, g, eroded, deposited, totals):
    """Entrain and deposit over a step ``dt`` [s], in place (the local laws of the module).

    Parameters
    ----------
    V : numpy.ndarray
        Volume per unit horizontal area [m], (ny, nx); changed in place.
    qx, qy : numpy.ndarray
        Momentum per unit horizontal area [m^2/s]; kept by entrainment, scaled by deposition.
    B : numpy.ndarray
        The scheme's bed at the cells [m].
    bx, by : numpy.ndarray
        The bed's gradient [-].
    c2 : numpy.ndarray
        ``cos^2(zeta)`` [-].
    erodible : numpy.ndarray
        Erodible material left, volume per unit horizontal area [m]; lowered in place.
    depositable : numpy.ndarray of bool
        Cells where material may deposit (those without erodible ground).
    dt : float
        The step [s].
    E_s : float
        Entrainment rate [1/m] (0: none).
    D_s : float
        Deposition rate on level ground [1/m] (0: none).
    S_c : float
        Critical slope ``tan(theta_dep)`` [-], > 0.
    g : float
        Gravitational acceleration [m/s^2].
    eroded, deposited : numpy.ndarray
        Volume per unit horizontal area eroded and deposited in each cell so far [m]; added to.
    totals : numpy.ndarray
        (ny, len(TOTALS)): this step's sums per row (:data:`TOTALS`), overwritten.

    References
    ----------
    .. [1] S. McDougall and O. Hungr (2005), Can. Geotech. J. 42, 1437-1448 (the erosion rate).
    .. [2] J. R. Keck et al. (2024), Earth Surf. Dynam. 12, 1165-1191 (the slope factor of deposition).
    """
    ny, nx = V.shape
    for j in prange(ny):
        t0 = t1 = t2 = t3 = t4 = t5 = 0.0
        for i in range(nx):
            v = V[j, i]
            px, py = qx[j, i], qy[j, i]
            if v <= V_DRY or (px == 0.0 and py == 0.0):
                continue  # a film, or at rest: no speed, no exchange
            ux, uy = px / v, py / v
            sl = ux * bx[j, i] + uy * by[j, i]
            s2 = ux * ux + uy * uy + sl * sl
            s = np.sqrt(s2)
            e = erodible[j, i]
            if e > 0.0:
                if E_s > 0.0:
                    dv = E_s * v * s * dt  # exact: v s = |q_t| is kept while the cell entrains
                    if dv >= e:
                        dv = e
                        t5 += 1.0
                    vn = v + dv
                    erodible[j, i] = e - dv
                    eroded[j, i] += dv
                    V[j, i] = vn
                    t0 += dv
                    t2 += 0.5 * v * s2 * dv / vn  # q kept: E_k falls from q^2 / (2 v) to q^2 / (2 vn)
                    t3 += _ep(vn, B[j, i], c2[j, i], g) - _ep(v, B[j, i], c2[j, i], g)
            elif D_s > 0.0 and depositable[j, i]:
                S = -sl / np.sqrt(ux * ux + uy * uy)  # descending slope along the flow's direction
                f = 1.0 if S <= 0.0 else 1.0 - (S / S_c) ** 2
                if f > 0.0:
                    r = np.exp(-D_s * f * s * dt)
                    vn = v * r
                    dd = v - vn
                    V[j, i] = vn
                    qx[j, i] = px * r
                    qy[j, i] = py * r
                    deposited[j, i] += dd
                    t1 += dd
                    t4 += 0.5 * s2 * dd + _ep(v, B[j, i], c2[j, i], g) - _ep(vn, B[j, i], c2[j, i], g)
        totals[j, 0], totals[j, 1], totals[j, 2], totals[j, 3], totals[j, 4], totals[j, 5] = t0, t1, t2, t3, t4, t5
