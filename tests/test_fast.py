"""The compiled kernels assemble the same equations as the NumPy kernels (no drift)."""

import numpy as np
import pytest

from runout import fast
from runout.batch import _path, simulate_batch, stack_si
from runout.models import get_model


pytestmark = pytest.mark.skipif(not fast.AVAILABLE, reason="Numba not installed")


def _members(n, seed):

    rng = np.random.default_rng(seed)
    from runout.params import Params

    out = []
    while len(out) < n:
        theta = rng.uniform(8, 70)
        H = rng.uniform(2, 200)
        phi = rng.uniform(3, theta - 3)
        v = dict(theta=theta, alpha=max(rng.uniform(max(-theta + 1, -40), 40), -phi + 1), l=rng.uniform(10, 1000), H=H, Omega=rng.uniform(10, 1e6),
                 phi_b=phi, e=rng.uniform(0, 0.99), beta=rng.uniform(0, 1.99), d_p=rng.uniform(0.001, min(1.0, H / 2)), eta=rng.uniform(0.005, 0.5),
                 v_crit=rng.uniform(0, 100), nu_s=rng.uniform(0.3, 0.7), d_w=H * rng.uniform())
        v["L"] = v["l"] / 2 + rng.uniform(0, 3000)
        out.append(Params.from_mapping(v))
    return out


@pytest.mark.parametrize("model", ["general", "coulomb", "voellmy"])
def test_compiled_forces_equal_the_numpy_kernels(model):
    rng = np.random.default_rng(11)
    members = _members(300, 5)
    p = stack_si(members)
    n = len(members)
    x = rng.uniform(-100, 5000, n)
    v = np.concatenate([rng.uniform(-80, 80, n - 10), np.zeros(5), 1e-9 * np.ones(5)])
    s = np.where(v < 0, -1.0, 1.0)
    Mbar = 10 ** rng.uniform(3, 7, n)
    k = fast.rhs(model, x, v, s, fast.pack(p, Mbar))
    T = get_model(model).terms(x, v, p, _path(p), {"Mbar": Mbar})
    a = (T.F_drive - s * (T.F_fr + T.F_coll)) / T.inertia
    np.testing.assert_allclose(k[1], a, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(k[2], T.F_coll * np.abs(v), rtol=1e-12, atol=1e-6)
    np.testing.assert_allclose(k[3], T.F_fr * np.abs(v), rtol=1e-12, atol=1e-6)
    if model == "general":
        from runout.models import shear_zone

        ss = fast.shear_zone_thickness(x, np.abs(v), np.arange(n), fast.pack(p, Mbar))
        np.testing.assert_allclose(ss, shear_zone(x, np.abs(v), p, _path(p))[6], rtol=1e-12, atol=1e-12)


def test_compiled_and_numpy_batches_agree():
    members = _members(40, 9)
    for model in ("general", "coulomb"):
        a = simulate_batch(members, model, compiled=True, rtol=1e-8)
        b = simulate_batch(members, model, compiled=False, rtol=1e-8)
        for x, y in zip(a, b):
            # the kernels agree to round-off; the step sequences differ (the compiled path
            # steps onto the phase boundaries), so the results agree to the integrator accuracy
            assert x["travel_m"] == pytest.approx(y["travel_m"], rel=1e-5, abs=1e-9)
            assert x["stopped"] == y["stopped"]


def test_forces_continue_smoothly_through_a_stop():
    """Past a stop (speed along the motion u = s v < 0, only inside a trial step) the compiled
    forces are the odd continuation of eq. 6, so the acceleration is smooth through v = 0; the
    engine's kernel, a function of |v|, has a kink there (the check can tell the two apart)."""
    from runout.cases import get_case

    p = stack_si([get_case("paper-fig8").params()])
    P = fast.pack(p, np.zeros(1))
    mdl = get_model("general")

    def defect(accel, d):
        # linear extrapolation from v = 0, d to v = -d: O(d^2) if smooth, O(d) at a kink
        a = [accel(v) for v in (-d, 0.0, d)]
        return abs(a[0] - (2 * a[1] - a[2]))

    def compiled(v):
        return fast.rhs("general", np.array([300.0]), np.array([v]), np.array([1.0]), P)[1, 0]

    def engine(v):
        T = mdl.terms(np.array([300.0]), np.array([v]), p, _path(p))
        return float(((T.F_drive - (T.F_fr + T.F_coll)) / T.inertia)[0])

    smooth = defect(compiled, 1e-3) / defect(compiled, 1e-4)
    kinked = defect(engine, 1e-3) / defect(engine, 1e-4)
    assert smooth > 50.0  # second order
    assert kinked < 20.0  # first order
