"""Property-based tests over random plausible cars (issue 8, item 5).

The population is :mod:`plausible` (every parameter of the canonical car
scaled by a log-uniform factor in [0.3, 3], mirrored sides within +-25 %);
hypothesis draws the seed, derandomised and bounded so the suite stays fast.
"""
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hisride
from hisride.hydraulics.network import his_stiffness
from plausible import plausible_car

SETTINGS = settings(max_examples=10, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
FREQS_HZ = np.linspace(0.05, 20.0, 400)


def _car(seed):
    return plausible_car(np.random.default_rng(seed), name=f"plausible-{seed}")


@SETTINGS
@given(st.integers(0, 10**6))
def test_his_is_passive_and_reciprocal(seed):
    """K_his(j w) / (j w) has a positive semi-definite real part (the fluid
    only dissipates: valves, pipe friction) and is symmetric (reciprocity)."""
    car = _car(seed)
    s = 2j * np.pi * FREQS_HZ
    k = his_stiffness(car.hydraulics, car.body.half_spacing, s)
    np.testing.assert_allclose(k, np.swapaxes(k, 1, 2), rtol=1e-9, atol=1e-9 * np.abs(k).max())
    z = k / s[:, None, None]
    herm = 0.5 * (z + np.conj(np.swapaxes(z, 1, 2)))
    lowest = np.linalg.eigvalsh(herm).min(axis=1)
    assert np.all(lowest >= -1e-9 * np.abs(herm).max(axis=(1, 2)))


@SETTINGS
@given(st.integers(0, 10**6))
def test_modes_are_sane(seed):
    """Four distinct labelled roots; body modes below 30 Hz; every structural
    root stable; equivalents either fit their target or say why."""
    car = _car(seed)
    fl = hisride.fleet(car)
    poles = [m.pole for m in fl.modes]
    assert len({complex(round(p.real, 6), round(p.imag, 6)) for p in poles}) == 4
    assert all(p.real < 0 for p in poles)
    assert fl.modes.bounce.f_hz < 30 and fl.modes.roll.f_hz < 30
    for name, eq in fl.equivalents.items():
        assert abs(eq.modes[eq.mode].pole - eq.target) <= 1e-6 * abs(eq.target)
    for name, why in fl.errors.items():
        assert why and "\n" not in why


@SETTINGS
@given(st.integers(0, 10**6))
def test_lti_meets_its_bound_and_h2_matches_quadrature(seed):
    """The self-sized LTI model meets 1 % / 1 deg, or refuses with ModelError;
    H2 and quadrature RMS agree within 2 %; everything finite."""
    from hisride.accuracy import MAG_BOUND, PHASE_BOUND_DEG, accuracy
    car = _car(seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            sys = hisride.lti(car)
    except hisride.ModelError as err:
        assert "exact" in str(err)
        return
    acc = accuracy(car, (0.0, 20.0), sys=sys)
    assert acc.max_mag <= MAG_BOUND and acc.max_phase_deg <= PHASE_BOUND_DEG
    road = hisride.Road()
    quad = hisride.rms_quadrature(car, road, 20.0)
    h2 = hisride.rms_h2(hisride.ride_system(car, road, 20.0, sys=sys), (0.0, 20.0))
    for key, q in quad.items():
        assert np.isfinite(q) and np.isfinite(h2[key])
        assert h2[key] == pytest.approx(q, rel=0.02), key
