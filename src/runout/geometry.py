"""The sliding path: position of the centroid along the path -> what the models need.

The models see the path only through :class:`Path`: for a centroid position ``x`` [m]
(travel along the path from the start) they ask for the mean elevation of the base under
the block, its derivative (the weighted slope sine), the weighted cosine and its
derivative, the horizontal position and the share of the block on each plane.  For a
block of length ``l`` draped over the path, these are averages over ``[x - l/2, x + l/2]``,
so the paper's phase weighting (eq. 27: weights ``l1/l`` and ``l2/l``) is exact and every
quantity is continuous across the phase boundaries.  A terrain profile can replace
:class:`TwoPlanes` by implementing the same methods.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ._jit import jitable


class Path(Protocol):
    """What a model needs from the path.  All lengths in m, angles in rad."""

    l: float

    def elevation(self, x):
        """Mean elevation of the base under the block [m] (``zbar``)."""

    def slope(self, x):
        """``d zbar / dx`` [-]: minus the weighted sine of the slope (eq. 27)."""

    def cos_mean(self, x):
        """Weighted cosine of the slope under the block [-] (eq. 27)."""

    def dcos_mean(self, x):
        """``d cos_mean / dx`` [1/m]."""

    def horizontal(self, x):
        """Mean horizontal position of the base under the block [m]."""

    def phase(self, x):
        """Phase 1, 2 or 3 (on slope 1, straddling the toe, on slope 2)."""

    def point(self, u):
        """Horizontal position and elevation [m] of the path at path coordinate ``u``."""

    def boundaries(self):
        """Centroid positions [m] where the phase changes."""


# The two-plane formulas as pure functions (scalars or arrays), shared by TwoPlanes and the
# compiled kernels of runout.fast.
@jitable
def planes_shares(x, L, l):
    """Lengths ``(l1, l2)`` [m] of the block on slope 1 and slope 2 (eqs. 28-29)."""
    l2 = np.minimum(np.maximum(x + 0.5 * l - L, 0.0), l)
    return l - l2, l2


@jitable
def planes_slope_sc(x, sin_theta, sin_alpha, L, l):
    """``d zbar / dx`` [-] from the sines of the two slopes (eq. 27), see :func:`planes_slope`."""
    l1, l2 = planes_shares(x, L, l)
    return (l2 * sin_alpha - l1 * sin_theta) / l


@jitable
def planes_cos_mean_sc(x, cos_theta, cos_alpha, L, l):
    """Weighted cosine under the block [-] from the cosines of the two slopes (eq. 27)."""
    l1, l2 = planes_shares(x, L, l)
    return (l1 * cos_theta + l2 * cos_alpha) / l


@jitable
def planes_slope(x, theta, alpha, L, l):
    """``d zbar / dx`` [-]: minus the weighted sine of the slope under the block (eq. 27)."""
    return planes_slope_sc(x, np.sin(theta), np.sin(alpha), L, l)


@jitable
def planes_cos_mean(x, theta, alpha, L, l):
    """Weighted cosine of the slope under the block [-] (eq. 27)."""
    return planes_cos_mean_sc(x, np.cos(theta), np.cos(alpha), L, l)


@dataclass(frozen=True)
class TwoPlanes:
    """Slope 1 (angle ``theta``, descending) meets slope 2 (angle ``alpha``) at the toe (Fig. 1).

    ``alpha > 0`` rises (run-up), ``alpha < 0`` descends, ``alpha = 0`` is flat.  Path
    coordinate ``u`` [m] is 0 at the initial centroid and ``L`` at the toe; the toe is the
    origin of elevation and the start the origin of horizontal distance.  Slope 1
    extends indefinitely up-path, slope 2 down-path.
    """

    theta: float  # rad
    alpha: float  # rad
    L: float  # m
    l: float  # m

    def _shares(self, x):
        x = np.asarray(x, dtype=float)
        l1, l2 = planes_shares(x, self.L, self.l)
        return x, x + 0.5 * self.l, l1, l2

    def share_on_slope1(self, x):
        """``l1 / l`` [-] (eq. 28)."""
        _, _, l1, _ = self._shares(x)
        return l1 / self.l

    def elevation(self, x):
        x, front, l1, l2 = self._shares(x)
        rear = x - 0.5 * self.l
        st, sa = np.sin(self.theta), np.sin(self.alpha)
        return (st * l1 * (self.L - rear - 0.5 * l1) + sa * l2 * (front - self.L - 0.5 * l2)) / self.l

    def slope(self, x):
        return planes_slope(np.asarray(x, dtype=float), self.theta, self.alpha, self.L, self.l)

    def cos_mean(self, x):
        return planes_cos_mean(np.asarray(x, dtype=float), self.theta, self.alpha, self.L, self.l)

    def dcos_mean(self, x):
        x = np.asarray(x, dtype=float)
        inside = (x > self.L - 0.5 * self.l) & (x < self.L + 0.5 * self.l)
        return np.where(inside, (np.cos(self.alpha) - np.cos(self.theta)) / self.l, 0.0)

    def horizontal(self, x):
        x, front, l1, l2 = self._shares(x)
        rear = x - 0.5 * self.l
        ct, ca = np.cos(self.theta), np.cos(self.alpha)
        return (ct * l1 * (rear + 0.5 * l1) + l2 * (self.L * ct + ca * (front - self.L - 0.5 * l2))) / self.l

    def phase(self, x):
        x = np.asarray(x, dtype=float)
        return np.where(x < self.L - 0.5 * self.l, 1, np.where(x > self.L + 0.5 * self.l, 3, 2))

    def point(self, u):
        u = np.asarray(u, dtype=float)
        on1 = u <= self.L
        h = np.where(on1, u * np.cos(self.theta), self.L * np.cos(self.theta) + (u - self.L) * np.cos(self.alpha))
        z = np.where(on1, (self.L - u) * np.sin(self.theta), (u - self.L) * np.sin(self.alpha))
        return h, z

    def boundaries(self):
        return (self.L - 0.5 * self.l, self.L + 0.5 * self.l)

    def slope_on(self, plane):
        """Slope angle [rad] of plane 1 or 2, with the sign convention of ``slope``."""
        return self.theta if plane == 1 else self.alpha
