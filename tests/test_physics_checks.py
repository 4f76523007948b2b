"""Physics and mathematics checks that kill the mutants tools/mutation.py found
surviving (issue 14).  Each test states a law, a limit, an identity or an
independent method; none pins a matrix entry or restates the code.
Keep this file fast: it runs against every mutant."""
import numpy as np
import pytest

import hisride
from hisride import road as rd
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


def _one_minus_gamma_exact(x, w):
    """1 - gamma(x) from the full power series of K_w = pi (I_-w - I_w) / (2 sin w pi)
    (non-integer w), with the leading 1 cancelled analytically:
    gamma = sum_k G(1-w) h^k / (k! G(k+1-w)) - sum_k G(1-w) h^(k+w) / (k! G(k+w+1)), h = x^2/4."""
    from scipy.special import factorial, gamma as G
    h = (np.asarray(x, dtype=float) / 2) ** 2
    k = np.arange(12)[:, None]
    first = G(1 - w) * h ** k / (factorial(k) * G(k + 1 - w))
    second = G(1 - w) * h ** (k + w) / (factorial(k) * G(k + w + 1))
    return -first[1:].sum(axis=0) + second.sum(axis=0)


@pytest.mark.parametrize("w", [1.25, 1.7])
def test_anti_phase_psd_at_long_wavelengths_keeps_its_digits(w):
    """For kappa B << 1 the tracks are almost identical and 1 - gamma ~ x^2 is
    tiny: the anti-phase PSD must follow the exact series to 1e-9 (a direct
    1 - gamma would keep only |1 - gamma| / eps digits)."""
    road = hisride.Road(w=w)
    kappa = np.logspace(-6, -4, 9)
    x = 2 * np.pi * kappa * 1.5
    anti = rd.track_psds(road, kappa, 1.5)[1]
    np.testing.assert_allclose(anti, road.spatial_psd(kappa) * _one_minus_gamma_exact(x, w) / 2,
                               rtol=1e-9)


def test_integer_waviness_anti_phase_psd_is_finite_and_grows_with_kappa():
    """ISO 8608 roads (w = 1): the anti-phase share (1 - gamma)/2 of the PSD is
    finite, positive and grows from 0 (identical tracks) towards 1/2."""
    road = hisride.Road.iso8608("C")
    kappa = np.logspace(-5, 1, 40)
    s_in, s_anti = rd.track_psds(road, kappa, 1.5)
    share = s_anti / (s_in + s_anti)
    assert np.all(np.isfinite(share)) and np.all(share > 0) and np.all(share < 0.5 + 1e-12)
    assert np.all(np.diff(share) >= 0) and share[0] < 1e-6 and share[-1] == pytest.approx(0.5)


@pytest.mark.parametrize("coherence", ["isotropic", "full", "none"])
def test_road_json_form_round_trips(coherence):
    """Road(**road.as_dict()) is the same road, for every coherence choice."""
    road = hisride.Road(c=2e-7, w=1.1, sided="two", coherence=coherence)
    assert hisride.Road(**road.as_dict()) == road


def test_identical_tracks_excite_no_roll_and_carry_the_whole_psd():
    """coherence "full": xi_l = xi_r for every noise input, and the one-sided
    PSD of each track, 2 sum_j |H_j|^2, is the road's G(f/V)/V (to the fit)."""
    road = hisride.Road(coherence="full")
    speed = 10.0
    blk = rd.road_block(road, 1.5, speed)
    f = np.array([0.3, 2.0, 11.0])
    h = np.array([blk(2j * np.pi * fk) for fk in f])   # (n, 4 outputs, 2 inputs)
    np.testing.assert_allclose(h[:, 0], h[:, 1], rtol=1e-12, atol=0)
    psd = 2 * np.sum(np.abs(h[:, 0]) ** 2, axis=1)
    target = rd.temporal_psd(road, f, speed)
    assert np.all(np.abs(10 * np.log10(psd / target)) < 0.05)


def test_speed_range_is_closed():
    """SPEED_RANGE is a closed interval: both ends accepted, just outside refused."""
    lo, hi = rd.SPEED_RANGE
    assert rd.check_speed(lo) == lo and rd.check_speed(hi) == hi
    for bad in (lo * 0.99, hi * 1.01, float("nan")):
        with pytest.raises(hisride.ParameterError):
            rd.check_speed(bad)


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

def test_damped_frequency_of_every_mode(canon):
    """For a pole s = -zeta w_n + j w_n sqrt(1 - zeta^2): f_d = f_n sqrt(1 - zeta^2)."""
    modes = hisride.exact_modes(canon)
    for mode in (modes.bounce, modes.roll, modes.hop_bounce, modes.hop_roll):
        assert mode.f_damped_hz == pytest.approx(mode.f_hz * np.sqrt(1 - mode.zeta ** 2), rel=1e-12)


def test_long_thin_lines_hop_modes_are_mostly_wheel_energy(canon):
    """On long thin lines each wheel pumps its line's oil slug (an added mass of
    tens of kg, README): that kinetic energy belongs to the wheel coordinates,
    so in both hop modes the wheels carry most of the energy."""
    from variants import long_thin
    from hisride.modes.identify import energy_shares
    car = long_thin(canon)
    modes = hisride.exact_modes(car)
    lam = np.array([m.pole for m in modes])
    shares = energy_shares(car, lam, np.array([m.shape for m in modes]))
    np.testing.assert_allclose(shares.sum(axis=1), 1.0, rtol=1e-12)
    hop = [i for i, m in enumerate(modes) if m.label.startswith("hop")]
    assert len(hop) == 2
    # columns: body bounce, body roll, wheel bounce, wheel roll
    assert np.all(shares[hop][:, 2:].sum(axis=1) > 0.5)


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


def test_adaptive_quadrature_refines_locally_on_a_narrow_resonance():
    """A Lorentzian of half-width 1e-4 (a lightly damped resonance):
    int_0^1 dx / ((x - 0.4)^2 + e^2) = (atan(0.6/e) + atan(0.4/e)) / e.  Only
    local bisection reaches 1e-5 within the interval budget."""
    from hisride.ride import adaptive_quad
    e = 1e-4
    val, _ = adaptive_quad(lambda x: (1 / ((x - 0.4) ** 2 + e ** 2))[:, None], 0.0, 1.0)
    np.testing.assert_allclose(val[0], (np.arctan(0.6 / e) + np.arctan(0.4 / e)) / e, rtol=1e-5)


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
