"""The path as data: a Profile's block averages are exact, for two planes and for any polyline."""

import math

import numpy as np
import pytest

from runout.geometry import Profile, block_average, planes

PLANES = [
    (math.radians(30), math.radians(0), 1000.0, 100.0),
    (math.radians(38), math.radians(20), 500.0, 300.0),
    (math.radians(30), math.radians(-15), 1630.0, 100.0),
]


@pytest.mark.parametrize("theta, alpha, L, l", PLANES)
def test_two_planes_closed_forms(theta, alpha, L, l):
    """Eqs. 27-29: on either plane the averages are the plane's; straddling the toe, weighted by l1/l, l2/l."""
    prof = planes(theta, alpha, L)
    x1 = np.linspace(-200.0, L - l / 2, 7)
    zbar, slope, cbar, dcbar, hbar, _ = prof.block(x1, l)
    np.testing.assert_allclose(zbar, (L - x1) * math.sin(theta), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(slope, -math.sin(theta), rtol=1e-12)
    np.testing.assert_allclose(cbar, math.cos(theta), rtol=1e-12)
    np.testing.assert_allclose(hbar, x1 * math.cos(theta), rtol=1e-12, atol=1e-9)
    x3 = np.linspace(L + l / 2, L + 3000.0, 7)
    zbar, slope, cbar, dcbar, hbar, _ = prof.block(x3, l)
    np.testing.assert_allclose(zbar, (x3 - L) * math.sin(alpha), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cbar, math.cos(alpha), rtol=1e-12)
    x2 = L + 0.3 * l - 0.5 * l  # 30 % of the block beyond the toe
    l2 = 0.3 * l
    _, slope, cbar, dcbar, _, kbar = prof.block(x2, l)
    assert slope == pytest.approx((l2 * math.sin(alpha) - (l - l2) * math.sin(theta)) / l, rel=1e-12)
    assert cbar == pytest.approx(((l - l2) * math.cos(theta) + l2 * math.cos(alpha)) / l, rel=1e-12)
    assert dcbar == pytest.approx((math.cos(alpha) - math.cos(theta)) / l, rel=1e-12)
    assert kbar == pytest.approx((theta + alpha) / l, rel=1e-12)  # the turning at the toe, spread over the block
    assert prof.boundaries(l).tolist() == [L - l / 2, L + l / 2]
    assert prof.phase(np.array([0.0, x2, L + l]), l).tolist() == [1, 2, 3]


def _polyline():
    rng = np.random.default_rng(3)
    h = np.concatenate([[0.0], np.cumsum(rng.uniform(5.0, 60.0, 40))])
    z = 800.0 - np.cumsum(np.concatenate([[0.0], rng.uniform(-10.0, 40.0, 40)]))
    return Profile.from_points(h, z, toe=float(np.hypot(np.diff(h), np.diff(z))[:25].sum()))


@pytest.mark.parametrize("l", [7.0, 120.0, 900.0])
def test_any_polyline_averages_equal_quadrature(l):
    """zbar, cbar and hbar against a fine trapezoidal quadrature of the polyline under the block."""
    prof = _polyline()
    for x in np.linspace(prof.s[0] - 50.0, prof.s[-1] + 50.0, 23):
        u = np.linspace(x - l / 2, x + l / 2, 400001)
        h, z = prof.point(u)
        zbar, slope, cbar, dcbar, hbar, _ = prof.block(x, l)
        assert zbar == pytest.approx(np.trapezoid(z, u) / l, rel=1e-8, abs=1e-8)
        assert hbar == pytest.approx(np.trapezoid(h, u) / l, rel=1e-8, abs=1e-8)
        dh = np.gradient(h, u)
        assert cbar == pytest.approx(np.trapezoid(dh, u) / l, rel=1e-6)


def test_derivatives_are_exact_differences_front_minus_rear():
    prof = _polyline()
    l, d = 120.0, 1e-5
    x = np.linspace(prof.s[1], prof.s[-2], 57) + 0.123
    z0, s0, c0, dc0, h0, _ = prof.block(x, l)
    zp, sp, cp, dcp, hp, _ = prof.block(x + d, l)
    zm, sm, cm, dcm, hm, _ = prof.block(x - d, l)
    np.testing.assert_allclose((zp - zm) / (2 * d), s0, atol=1e-7)
    np.testing.assert_allclose((cp - cm) / (2 * d), dc0, atol=1e-7)
    np.testing.assert_allclose((hp - hm) / (2 * d), c0, atol=1e-7)  # the base moves by cbar per unit travel


def test_averages_continuous_across_every_boundary():
    prof = _polyline()
    l = 120.0
    for b in prof.boundaries(l):
        lo, hi = prof.block(b - 1e-9, l), prof.block(b + 1e-9, l)
        for k in (0, 1, 2, 4):
            assert abs(lo[k] - hi[k]) < 1e-6


def test_no_cancellation_far_from_the_origin():
    """A 1 m block 1e6 m down a 30 deg plane: the slope is exact, not a difference of large numbers."""
    prof = planes(math.radians(30), 0.0, 2e6)
    _, slope, cbar, _, _, _ = prof.block(1e6 + 0.123, 1.0)
    assert slope == -math.sin(math.radians(30)) and cbar == math.cos(math.radians(30))


def test_bad_profiles_rejected():
    with pytest.raises(ValueError, match="at least two vertices"):
        Profile(np.array([0.0]), np.array([0.0]), np.array([0.0]), toe=0.0)
    with pytest.raises(ValueError, match="increase strictly"):
        Profile(np.array([0.0, 1.0, 1.0]), np.zeros(3), np.zeros(3), toe=0.0)
    with pytest.raises(ValueError, match="finite"):
        Profile(np.array([0.0, 1.0]), np.array([0.0, np.nan]), np.zeros(2), toe=0.0)


def test_the_same_function_serves_scalars_and_arrays():
    prof = _polyline()
    xs = np.linspace(0.0, 1500.0, 11)
    arr = block_average(xs, 50.0, prof.table)
    for i, x in enumerate(xs):
        sc = block_average(float(x), 50.0, prof.table)
        for k in range(6):
            assert float(sc[k]) == pytest.approx(float(arr[k][i]), rel=1e-15, abs=1e-12)


def _turning(prof, s):
    from runout.geometry import _segment, slope_angle

    s = np.asarray(s, dtype=float)
    return slope_angle(prof.table, _segment(prof.table, s), s)


def test_bend_windows_make_the_slope_angle_linear_between_segment_midpoints():
    """On a uniformly resampled polyline the windows tile the path: psi is the straight line
    between the segment angles placed at the segment midpoints; it is continuous, kbar is too,
    and the mean curvature under a block is the turning between its ends over l (eq. of docs/paths.md)."""
    rng = np.random.default_rng(5)
    d = 7.0
    ang = np.radians(np.concatenate([[35.0], 35.0 + np.cumsum(rng.uniform(-4.0, 2.0, 59))]))
    h = np.concatenate([[0.0], np.cumsum(d * np.cos(ang))])
    z = 2000.0 - np.concatenate([[0.0], np.cumsum(d * np.sin(ang))])
    prof = Profile.from_points(h, z, bend_width=math.inf)
    mid = 0.5 * (prof.s[1:] + prof.s[:-1])
    u = np.linspace(mid[0], mid[-1], 5001)
    np.testing.assert_allclose(_turning(prof, u), np.interp(u, mid, ang), atol=1e-12)
    # beyond the first and last midpoints the end segments are straight
    np.testing.assert_allclose(_turning(prof, np.array([-50.0, 0.2 * d, prof.s[-1] - 0.2 * d, prof.s[-1] + 50.0])),
                               ang[[0, 0, -1, -1]], atol=1e-12)
    l = 30.0
    x = np.linspace(l, prof.s[-1] - l, 3001)
    kbar = prof.block(x, l)[5]
    np.testing.assert_allclose(kbar, (np.interp(x - l / 2, mid, ang) - np.interp(x + l / 2, mid, ang)) / l, atol=1e-12)
    sharp = Profile.from_points(h, z).block(x, l)[5]  # bend_width 0: steps of turn / l at the vertices
    assert np.max(np.abs(np.diff(kbar))) < 0.05 * np.max(np.abs(np.diff(sharp)))
    # the windows move the curvature, not the mean turning: over a long block both agree
    np.testing.assert_allclose(prof.block(200.0, 300.0)[5], (np.interp(50.0, mid, ang) - np.interp(350.0, mid, ang)) / 300.0, atol=1e-12)


def test_bend_width_caps_the_window_and_zero_keeps_the_vertices_sharp():
    """A single bend of 40 deg between two long segments: bend_width w spreads it over [-w/2, w/2]
    about the vertex (a ramp in psi); w = 0 gives the literal polyline, whose kbar is the
    turning under the block over l (the step the two planes have)."""
    th, al = math.radians(30.0), math.radians(-10.0)
    h = np.array([0.0, 1000.0 * math.cos(th), 1000.0 * math.cos(th) + 2000.0 * math.cos(al)])
    z = np.array([1000.0 * math.sin(th), 0.0, -2000.0 * math.sin(al)])
    for w in (0.0, 60.0, math.inf):
        prof = Profile.from_points(h, z, bend_width=w)
        half = min(w, 1000.0) / 2
        u = np.array([1000.0 - half - 1.0, 1000.0 - half / 2, 1000.0, 1000.0 + half / 2, 1000.0 + half + 1.0])
        expect = [th, th - 0.25 * (th - al), 0.5 * (th + al), al + 0.25 * (th - al), al] if w > 0 else [th, al, al, al, al]
        np.testing.assert_allclose(_turning(prof, u), expect, atol=1e-12)
        l = 10.0
        kbar = prof.block(np.array([1000.0 - 100.0, 1000.0]), l)[5]
        rate = (th - al) / (2 * half) if w > 0 else 0.0  # the window's curvature [1/m]
        assert kbar[0] == pytest.approx(rate if half > 105.0 else 0.0, abs=1e-15)  # the block [895, 905] m: in the ramp or before it
        assert kbar[1] == pytest.approx((th - al) / l if w == 0 else rate, rel=1e-12)
    with pytest.raises(ValueError, match=r"bend_width must be in \[0, inf\] m"):
        Profile.from_points(h, z, bend_width=-1.0)
    # the paper's two planes keep their sharp toe
    assert planes(th, al, 1000.0).bend_width == 0.0
