"""Physics and mathematics checks that kill the mutants tools/mutation.py found
surviving (issue 14).  Each test states a law, a limit, an identity or an
independent method; none pins a matrix entry or restates the code.
Keep this file fast: it runs against every mutant."""
import dataclasses

import numpy as np
import pytest

import hisride
from hisride import road as rd
from hisride.mechanics import damping_matrix, mass_matrix, stiffness_matrix
from hisride.modes import roots
from hisride.vehicle import dynamic_stiffness


@pytest.fixture(scope="module")
def canon():
    return hisride.typical()


# --------------------------------------------------------------------------
# Road
# --------------------------------------------------------------------------

@pytest.mark.parametrize("coherence", ["isotropic", "full", "none"])
def test_track_split_recombines_into_the_spectral_matrix(coherence):
    """xi_l = s + a, xi_r = s - a with s, a uncorrelated: S_ll = S_s + S_a and
    S_lr = S_s - S_a, whatever the coherence (identical tracks: no anti-phase
    part; independent tracks: equal halves)."""
    road = hisride.Road(coherence=coherence)
    kappa = np.logspace(-3, 1, 60)
    s_in, s_anti = rd.track_psds(road, kappa, 1.5)
    g = road.spatial_psd(kappa)
    gamma = rd.track_coherence(road, kappa, 1.5)
    np.testing.assert_allclose(s_in + s_anti, g, rtol=1e-10)
    np.testing.assert_allclose(s_in - s_anti, g * gamma, rtol=1e-9, atol=1e-14 * g.max())
    assert np.all(s_anti >= 0)
    if coherence == "none":
        np.testing.assert_allclose(s_anti, g / 2, rtol=1e-12)
    if coherence == "full":
        np.testing.assert_array_equal(s_anti, 0.0)


def test_profiles_hold_every_harmonic_up_to_f_max():
    """Spectral synthesis on the grid k / T: the record's DFT has every line
    1 <= k <= f_max T, none above; xidot is the derivative of xi."""
    duration, fs, f_max = 4.0, 64.0, 5.0
    t, xi, xidot = rd.profiles(hisride.Road(), 1.5, 10.0, duration, fs,
                               np.random.default_rng(1), f_max=f_max)
    spec = np.abs(np.fft.rfft(xi[0]))
    k_max = int(round(f_max * duration))
    assert np.all(spec[1:k_max + 1] > 1e-9 * spec.max())
    assert np.all(spec[k_max + 1:] < 1e-9 * spec.max())
    # derivative in the Fourier domain equals the time derivative of the record
    d = np.fft.irfft(np.fft.rfft(xi[0]) * 2j * np.pi * np.fft.rfftfreq(t.size, 1 / fs), t.size)
    np.testing.assert_allclose(xidot[0], d, atol=1e-9 * np.abs(d).max())


# --------------------------------------------------------------------------
# Modes
# --------------------------------------------------------------------------

@pytest.mark.parametrize("f_hz", [0.7, 1.3, 9.0])
def test_frozen_qep_reproduces_the_dynamic_stiffness_at_its_frequency(canon, f_hz):
    """Freezing K_his(j w) = K' + j K'' as a stiffness K' and a damping K''/w
    is exact at w: -w^2 M + j w C_f + K_f = D(j w)."""
    w = 2 * np.pi * f_hz
    m, c, k = roots._frozen_qep(canon, w)
    np.testing.assert_allclose(-w ** 2 * m + 1j * w * c + k, dynamic_stiffness(canon, [1j * w])[0],
                               rtol=1e-10, atol=1e-10 * np.abs(k).max())


def test_shaping_filter_psd_is_its_realisation_at_any_speed():
    """RoadFilter.psd (spatial, 2 |F(j 2 pi kappa)|^2) and the temporal state
    space F_V(s) = F(s / V) / sqrt(V) at speed V describe one road:
    G(kappa) = V G_t(V kappa).  Both follow the target PSD to max_error_db."""
    road = hisride.Road()
    kappa = np.logspace(-2, 0.5, 7)
    targets = rd.track_psds(road, kappa, 1.5)
    for flt, target in zip(rd.road_filters(road, 1.5), targets):
        spatial = flt.psd(kappa)
        err_db = np.abs(10 * np.log10(spatial / target))
        assert np.all(err_db <= flt.max_error_db + 1e-9)
        for speed in (5.0, 25.0):
            a, b, c = flt.ss(speed)
            f = speed * kappa
            h = np.array([(c @ np.linalg.solve(2j * np.pi * fk * np.eye(a.shape[0]) - a, b))[0, 0]
                          for fk in f])
            np.testing.assert_allclose(speed * 2 * np.abs(h) ** 2, spatial, rtol=1e-9)


# --------------------------------------------------------------------------
# Ride: quadrature and Gramians
# --------------------------------------------------------------------------

def test_adaptive_quadrature_defaults_meet_their_tolerance():
    """int_0^pi sin = 2 and int_0^1 x^4 = 1/5, with the default rtol 1e-5."""
    from hisride.ride import adaptive_quad
    val, err = adaptive_quad(lambda x: np.column_stack([np.sin(np.pi * x) * np.pi, x ** 4]), 0.0, 1.0)
    np.testing.assert_allclose(val, [2.0, 0.2], rtol=1e-5)
    assert np.all(err <= 1e-5 * np.abs(val))


def test_band_gramian_closed_form_and_additivity():
    """Two first-order states x_i' = -p_i x_i + u driven by one white noise:
    the full Gramian is P_ij = 1 / (p_i + p_j) (Lyapunov), the band [0, w]
    holds atan(w / p_i) / (pi p_i) on the diagonal (w in rad/s), and the bands
    [0, f] and [f, inf) add up to the full Gramian."""
    from hisride.ride import band_gramian
    rates = np.array([3.0, 11.0])
    a, b = np.diag(-rates), np.ones((2, 1))
    full = 1 / (rates[:, None] + rates[None, :])
    np.testing.assert_allclose(band_gramian(a, b), full, rtol=1e-12)
    w = 2 * np.pi * 0.4
    low = band_gramian(a, b, (0.0, 0.4))
    np.testing.assert_allclose(np.diag(low), np.arctan(w / rates) / (np.pi * rates), rtol=1e-10)
    np.testing.assert_allclose(low + band_gramian(a, b, (0.4, np.inf)), full, rtol=1e-10)


# --------------------------------------------------------------------------
# Hydraulics
# --------------------------------------------------------------------------

def test_static_volume_stiffness_is_the_limit_of_the_exact_chain(canon):
    """s Z(s) -> 1 1^T / C_total as s -> 0: the exact chain at s = 1e-4 j rad/s
    and the closed-form static value agree, also when a branch holds a pipe
    (the two-accumulator variant: its compressibility counts as capacitance)."""
    from variants import two_accumulators
    from hisride.hydraulics import network as net
    car = two_accumulators(canon)
    hyd = car.hydraulics
    assert any(isinstance(x, hisride.Pipe) for e in hyd.circuits[0].elements
               if isinstance(e, hisride.Branch) for x in e.elements)
    for circuit in hyd.circuits:
        near, static = net.volume_stiffness(circuit, hyd, np.array([1e-4j, 0.0]))
        np.testing.assert_allclose(near, static, rtol=1e-5)
        np.testing.assert_allclose(static, np.full((2, 2), 1 / net.total_capacitance(circuit, hyd)),
                                   rtol=1e-12)
