"""Compiled kernels of the hazard map: stochastic flow routing on a DEM, and footprints.

**Routing** (:func:`route`).  A member's plan path is a walk between the centres of the DEM's
cells.  From a cell, each of the eight neighbours lower than it is a candidate, weighted by

    w_k = tan(beta_k)^x * max(0, 1 + p cos(gamma_k))

* ``tan(beta_k)``: the drop to neighbour ``k`` over the distance between the centres; the
  exponent ``x`` is Holmgren's (1994): ``x = 1`` spreads the flow over every lower
  neighbour, and as ``x`` grows the walk tends to the steepest descent (D8).
* ``gamma_k``: the angle between the move to ``k`` and the direction of travel (the mean
  of the recent moves); ``p >= 0`` is the persistence.  It keeps the direction of travel, as
  the persistence function of Flow-Py does (D'Amboise et al. 2022, GMD 15:2423), but in
  this simpler form: ``p = 0`` ignores the direction, ``p = 1`` gives a straight-on move
  twice the weight of a sideways one and a reversal none.

The next cell is drawn with probability ``w_k / sum(w)``, from a seeded generator.  Where no
neighbour is lower (the valley floor, or a pit), the walk goes on straight in the direction
of travel until the terrain has risen ``runup_height`` above the floor, or it has covered
``runup_length``, as the deterministic trace does (:func:`runout.terrain.trace`).  A walk
ends early at the grid's edge, or next to nodata.

**Footprints** (:func:`stamp`).  The cells a block covers between two positions along its
path: the block's plan rectangle, ``width`` across the path, swept along it, sampled on a
lattice of 0.7 cell fixed along the path (so longer sweeps contain shorter ones).  A
cell counts once per member.

Units: metres (plan coordinates of the DEM's CRS).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_NJ = dict(cache=True, error_model="numpy")

# the eight neighbours: row and column offsets (rows go south)
_DR = np.array([-1, -1, 0, 1, 1, 1, 0, -1], dtype=np.int64)
_DC = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)

END_FLOOR, END_EDGE, END_NODATA, END_STEPS = 0, 1, 2, 3
END_WORDS = {END_FLOOR: "floor and run-up", END_EDGE: "grid edge", END_NODATA: "nodata", END_STEPS: "step limit"}


@numba.njit(**_NJ)
def bilinear(z, x0, y0, dx, dy, E, N):
    """Bilinear value of the grid ``z`` (west edge ``x0``, north edge ``y0``, cells ``dx`` by
    ``dy`` [m]) between cell centres at ``(E, N)``; NaN outside the centres or next to nodata."""
    ny, nx = z.shape
    c = (E - x0) / dx - 0.5
    r = (y0 - N) / dy - 0.5
    if not (c >= 0.0 and r >= 0.0 and c <= nx - 1 and r <= ny - 1):
        return np.nan
    c0 = min(int(math.floor(c)), nx - 2)
    r0 = min(int(math.floor(r)), ny - 2)
    fc, fr = c - c0, r - r0
    return (z[r0, c0] * (1 - fc) * (1 - fr) + z[r0, c0 + 1] * fc * (1 - fr) + z[r0 + 1, c0] * (1 - fc) * fr
            + z[r0 + 1, c0 + 1] * fc * fr)


@numba.njit(**_NJ)
def route(z, x0, y0, dx, dy, E0, N0, exponent, persistence, runup_height, runup_length, seed, outE, outN):
    """One routed walk from ``(E0, N0)`` (module docstring); the points go to ``outE, outN``.

    Returns ``(n_points, end)``: ``end`` is one of ``END_FLOOR`` (it reached the floor and
    ran up, or covered ``runup_length``), ``END_EDGE``, ``END_NODATA``, ``END_STEPS`` (the
    output arrays are full)."""
    np.random.seed(seed)
    ny, nx = z.shape
    cap = outE.shape[0]
    outE[0], outN[0] = E0, N0
    n = 1
    r = int(math.floor((y0 - N0) / dy))
    c = int(math.floor((E0 - x0) / dx))
    if r < 0 or c < 0 or r >= ny or c >= nx or not math.isfinite(z[r, c]):
        return n, END_NODATA if (0 <= r < ny and 0 <= c < nx) else END_EDGE
    tE, tN = 0.0, 0.0  # direction of travel (unit, or zero before the first move)
    w = np.zeros(8)
    while True:
        if n >= cap:
            return n, END_STEPS
        if r == 0 or c == 0 or r == ny - 1 or c == nx - 1:
            return n, END_EDGE
        zc = z[r, c]
        total = 0.0
        for k in range(8):
            zn = z[r + _DR[k], c + _DC[k]]
            if not math.isfinite(zn):
                return n, END_NODATA
            w[k] = 0.0
            mE, mN = _DC[k] * dx, -_DR[k] * dy
            dist = math.hypot(mE, mN)
            drop = zc - zn
            if drop > 0.0:
                wk = (drop / dist) ** exponent
                if tE != 0.0 or tN != 0.0:
                    wk *= max(0.0, 1.0 + persistence * (mE * tE + mN * tN) / dist)
                w[k] = wk
                total += wk
        if not total > 0.0:
            break  # the floor (or a pit): on straight, below
        u = np.random.random() * total
        k = 7
        acc = 0.0
        for j in range(8):
            acc += w[j]
            if u < acc:
                k = j
                break
        r += _DR[k]
        c += _DC[k]
        mE, mN = _DC[k] * dx, -_DR[k] * dy
        dist = math.hypot(mE, mN)
        # the direction of travel: the mean of the moves, the last weighted by one half
        aE, aN = 0.5 * tE + 0.5 * mE / dist, 0.5 * tN + 0.5 * mN / dist
        norm = math.hypot(aE, aN)
        tE, tN = (aE / norm, aN / norm) if norm > 0.0 else (mE / dist, mN / dist)
        outE[n] = x0 + (c + 0.5) * dx
        outN[n] = y0 - (r + 0.5) * dy
        n += 1
    if tE == 0.0 and tN == 0.0:
        return n, END_FLOOR  # no move at all: the caller refuses a start on flat ground
    # on straight in the direction of travel, up the opposite side
    step = min(dx, dy)
    E, N = outE[n - 1], outN[n - 1]
    z_floor = bilinear(z, x0, y0, dx, dy, E, N)
    covered = 0.0
    while covered < runup_length:
        if n >= cap:
            return n, END_STEPS
        E += step * tE
        N += step * tN
        zq = bilinear(z, x0, y0, dx, dy, E, N)
        if not math.isfinite(zq):
            cc, rr = (E - x0) / dx - 0.5, (y0 - N) / dy - 0.5
            return n, END_EDGE if (cc < 0 or rr < 0 or cc > nx - 1 or rr > ny - 1) else END_NODATA
        outE[n], outN[n] = E, N
        n += 1
        covered += step
        if zq - z_floor >= runup_height:
            break
    return n, END_FLOOR


LATTICE = 0.7  # the footprint lattice's spacing, in cells (below 1/sqrt(2): docstring of stamp)


@numba.njit(**_NJ)
def stamp(count, mark, member_id, E, N, h, h_a, h_b, width, x0, y0, dx, dy, line_bv, line_bt, hist_v, hist_t):
    """Add one to ``count`` on every cell that the plan rectangle of ``width`` [m] covers while
    it sweeps along the polyline ``(E, N)`` (horizontal distance ``h`` [m] at its vertices) from
    ``h_a`` to ``h_b`` [m].  The rectangle is sampled on a fixed lattice: along the path at the
    multiples of 0.7 cell of ``h`` inside ``[h_a, h_b]``, across it at ``width / n`` for the
    least ``n`` that makes the spacing at most 0.7 cell (below 1/sqrt(2): a cell wholly inside
    the rectangle, at any orientation, holds a lattice point).  A cell counts when a lattice point
    falls in it, once per member (``mark`` holds the last member that counted each cell).
    Because the lattice does not depend on the sweep's ends, the footprint of a longer sweep
    contains that of a shorter one.  Positions beyond the polyline's ends are clipped to
    them.  Returns the number of cells counted.

    With values: ``line_bv[i]``, ``line_bt[i]`` are the histogram bins of the speed and the
    time of lattice line ``i`` (at ``h = i * LATTICE * cell``; -1: none, :func:`bins_of`), and
    each counted cell adds one to those bins of ``hist_v[r, c, :]`` and ``hist_t[r, c, :]``
    for the first line that covered it.  Empty ``line_bv``: counts only."""
    ny, nx = count.shape
    ds = LATTICE * min(dx, dy)
    lo, hi = max(min(h_a, h_b), h[0]), min(max(h_a, h_b), h[-1])
    k0, k1 = int(math.ceil(lo / ds)), int(math.floor(hi / ds))
    if k1 < k0:  # a sweep shorter than the lattice's step: its nearest lattice point
        k0 = k1 = int(round(0.5 * (lo + hi) / ds))
    n_across = max(1, int(math.ceil(width / ds)))
    j = 0
    added = 0
    for i in range(k0, k1 + 1):
        hh = min(max(i * ds, h[0]), h[-1])
        while j < h.shape[0] - 2 and h[j + 1] < hh:
            j += 1
        seg = h[j + 1] - h[j]
        f = (hh - h[j]) / seg if seg > 0 else 0.0
        pE = E[j] + f * (E[j + 1] - E[j])
        pN = N[j] + f * (N[j + 1] - N[j])
        tE, tN = E[j + 1] - E[j], N[j + 1] - N[j]
        tl = math.hypot(tE, tN)
        if tl > 0:
            tE, tN = tE / tl, tN / tl
        for q in range(n_across + 1):
            off = width * (q / n_across - 0.5)
            cc = int(math.floor((pE - off * tN - x0) / dx))
            rr = int(math.floor((y0 - pN - off * tE) / dy))
            if 0 <= rr < ny and 0 <= cc < nx and mark[rr, cc] != member_id:
                mark[rr, cc] = member_id
                count[rr, cc] += 1
                added += 1
                if 0 <= i < line_bv.shape[0]:
                    if line_bv[i] >= 0:
                        hist_v[rr, cc, line_bv[i]] += 1
                    if line_bt[i] >= 0:
                        hist_t[rr, cc, line_bt[i]] += 1
    return added


_NO_LINES, _NO_HIST = np.zeros(0, np.int64), np.zeros((1, 1, 0), np.uint32)


def bins_of(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """The histogram bin of each value (bin ``k``: ``edges[k] <= v < edges[k + 1]``; the last
    bin also takes everything above); -1 for NaN."""
    k = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, edges.size - 2)
    return np.where(np.isnan(values), -1, k).astype(np.int64)


def stamp_counts(count, mark, member_id, E, N, h, h_a, h_b, width, x0, y0, dx, dy):
    """:func:`stamp` without values: the cells only."""
    return stamp(count, mark, member_id, E, N, h, h_a, h_b, width, x0, y0, dx, dy, _NO_LINES, _NO_LINES, _NO_HIST, _NO_HIST)
