"""Property-based tests over random plausible full cars (issue 10).

The population is :func:`plausible.plausible_full_car` (the preset
``full_car_roll_his`` with every parameter scaled log-uniformly in [0.3, 3],
corners within +-25 % of each other, geometry within [0.7, 1.4]); hypothesis
draws the seed, derandomised and bounded so the suite stays fast.
"""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hisride
from hisride.car.model import dynamic_stiffness, frf, road_forcing
from plausible import plausible_full_car

SETTINGS = settings(max_examples=8, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


def _car(seed):
    return plausible_full_car(np.random.default_rng(seed), name=f"plausible-full-{seed}")


@SETTINGS
@given(st.integers(0, 10**6))
def test_reciprocal_passive_and_rigid_at_rest(seed):
    car = _car(seed)
    s = 2j * np.pi * np.linspace(0.05, 30.0, 120)
    d = dynamic_stiffness(car, s)
    assert np.abs(d - np.swapaxes(d, 1, 2)).max() <= 1e-9 * np.abs(d).max()
    n = len(car.corners)
    f = road_forcing(car, s)
    sm = f[:, :n] - np.einsum("nji,njk,nkl->nil", f, np.linalg.inv(d), f)
    z = sm / s[:, None, None]
    lam = np.linalg.eigvalsh(0.5 * (z + np.conj(np.swapaxes(z, 1, 2))))
    assert lam.min() >= -1e-8 * np.abs(lam).max()
    t0 = frf(car, [0.0])[0].real
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    for xi, body in ((np.ones(n), [1, 0, 0]), (y, [0, 1, 0]), (-x, [0, 0, 1])):
        resp = t0 @ xi
        np.testing.assert_allclose(resp, np.concatenate([xi, body]), atol=1e-8)


@SETTINGS
@given(st.integers(0, 10**6))
def test_modes_and_stiffness_exist(seed):
    car = _car(seed)
    modes = hisride.exact_modes(car)
    assert set(modes.labels) == {"bounce", "roll", "pitch", "hop_bounce", "hop_pitch",
                                 "hop_roll", "hop_warp"}
    for m in modes:
        assert 0 < m.f_hz and np.isfinite(m.zeta)
    assert max(modes[k].f_hz for k in ("bounce", "roll", "pitch")) < 30.0
    k = hisride.stiffness(car)
    bare = hisride.stiffness(car.without_hydraulics())
    assert all(np.isfinite(v) and v > 0 for v in k.values())
    # the HIS only adds stiffness (a passive network's static volume stiffness is PSD)
    assert all(k[n] >= bare[n] * (1 - 1e-9) for n in k)
