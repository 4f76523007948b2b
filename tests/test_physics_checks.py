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


def test_roughness_range_is_closed_and_records_need_four_samples():
    """Road.c lies in (0, C_MAX]: the roughest road accepted is C_MAX itself,
    just above is refused; a profile needs at least 4 samples (duration * fs)."""
    assert hisride.Road(c=rd.C_MAX).c == rd.C_MAX
    for bad in (rd.C_MAX * 1.01, 0.0):
        with pytest.raises(hisride.ParameterError, match="Road.c"):
            hisride.Road(c=bad)
    with pytest.raises(hisride.ParameterError, match="4 samples"):
        rd.profiles(hisride.Road(), 1.5, 10.0, 0.1, 29.0, np.random.default_rng(0))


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


# --------------------------------------------------------------------------
# Third sample's survivors (seed 2026, 170 mutants)
# --------------------------------------------------------------------------

def test_profiles_default_to_every_harmonic_below_nyquist_on_a_periodic_grid():
    """Without f_max the synthesis fills every line 1 <= k < n/2 of the DFT
    (up to fs/2); the record is sampled at fs from t = 0 and spans exactly one
    period, n / fs = duration."""
    duration, fs = 2.0, 32.0
    t, xi, _ = rd.profiles(hisride.Road(), 1.5, 10.0, duration, fs, np.random.default_rng(3))
    n = t.size
    assert n == duration * fs and t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), 1 / fs, rtol=1e-12)
    spec = np.abs(np.fft.rfft(xi[0]))
    assert np.all(spec[1:n // 2] > 1e-9 * spec.max())


def test_shaping_filters_roll_off_at_their_relative_degree():
    """F(p) with n_p poles and n_z zeros falls as p^-(n_p - n_z) far above its
    corners: the PSD as kappa^-2(n_p - n_z), and the realisation has n_p states."""
    road = hisride.Road()
    for n_poles, n_zeros in ((9, 7), (7, 4)):
        for flt in rd.road_filters(road, 1.5, n_poles=n_poles, n_zeros=n_zeros):
            psd = flt.psd(np.array([1e5, 1e6]))
            slope = np.log10(psd[1] / psd[0])
            assert slope == pytest.approx(-2 * (n_poles - n_zeros), abs=1e-3)
            assert flt.ss(10.0)[0].shape == (n_poles, n_poles)


def test_shaping_filter_fits_a_band_of_long_waves_only():
    """The fit works over any band, also one of long waves only (wavelengths
    100 m to 1 km, a decade: 5 poles, 3 zeros): the filter follows the exact
    PSD there to hundredths of a dB."""
    road = hisride.Road()
    kappa = np.logspace(-3, -2, 9)
    fits = rd.road_filters(road, 1.5, band=(1e-3, 1e-2), n_poles=5, n_zeros=3)
    for flt, target in zip(fits, rd.track_psds(road, kappa, 1.5)):
        assert flt.max_error_db < 0.05
        assert np.all(np.abs(10 * np.log10(flt.psd(kappa) / target)) <= flt.max_error_db + 1e-9)


@pytest.fixture(scope="module")
def canon_modes(canon):
    return hisride.exact_modes(canon)


def test_frozen_stiffness_starts_approximate_the_exact_roots(canon, canon_modes):
    """The frozen-stiffness iteration (K_his frozen at the current modal
    frequency) is an approximate method for det D(s) = 0: its four starts lie
    within 15 % of the exact roots (upper half-plane, like the roots)."""
    starts = roots.frozen_starts(canon)
    assert len(starts) == 4
    for m in canon_modes:
        assert min(abs(s - m.pole) for s in starts) < 0.15 * abs(m.pole), m.label


def test_lti_starts_split_the_poles_into_real_and_oscillatory(canon):
    """A real system's poles are real or come in conjugate pairs: the real
    starts are exactly the LTI model's real poles, in order of |s|, and the
    oscillatory starts lie in the upper half-plane."""
    osc, real = roots.lti_starts(canon)
    lam = np.linalg.eigvals(np.asarray(roots._start_system(canon).A))
    n_real = int(np.sum(lam.imag == 0))
    assert n_real > 0 and len(real) == n_real
    assert all(s.imag == 0 for s in real) and np.all(np.diff(np.abs(real)) >= 0)
    assert all(s.imag > 0 for s in osc)


def test_exact_search_finds_the_hydraulic_roots_of_the_lti_model(canon):
    """Two accumulators per circuit: the fluid between them rings near 4.7 Hz.
    Each oscillatory hydraulic pole of the LTI model below twice the highest
    structural frequency is also found as an exact (hydraulic) root, within
    the LTI model's accuracy."""
    from variants import two_accumulators
    from hisride.modes import lti_modes
    v = two_accumulators(canon)
    exact, ss = hisride.exact_modes(v), lti_modes(v)
    top = 2 * max(m.f_hz for m in ss)
    wanted = [m for m in ss.hydraulic if m.f_hz <= top]
    assert wanted
    for m in wanted:
        assert min(abs(x.pole / m.pole - 1) for x in exact.hydraulic) < 5e-3
    # and only those: the LTI model's faster poles are not searched
    assert len(exact.hydraulic) == len(wanted)


def test_equivalent_newton_polish_recovers_the_closed_form(canon, canon_modes):
    """Newton's method on (k_e, c_e) is an independent route to the equivalent
    car's closed form (the quadratic in kappa): started 10 % off it returns the
    same spring and damper, and that conventional car's eigenvalue is the
    target to 1e-10."""
    import importlib
    from hisride.mechanics import mechanical_block
    eqm = importlib.import_module("hisride.modes.equivalents")
    for mode in ("bounce", "roll"):
        lam = canon_modes[mode].pole
        eq = hisride.equivalent(canon, mode, lam)
        k, c, res = eqm._polish(canon, mode, lam, 1.1 * eq.k, eq.c / 1.1, 1e-10)
        assert k == pytest.approx(eq.k, rel=1e-9) and c == pytest.approx(eq.c, rel=1e-9)
        eig = np.linalg.eigvals(np.asarray(mechanical_block(canon.conventional(k, c)).A))
        assert np.min(np.abs(eig - lam)) <= 1e-10 * abs(lam) and res <= 1e-10


def test_an_unreachable_eigenvalue_tolerance_is_a_convergence_error(canon, canon_modes):
    """No floating-point eigenvalue matches its target to 1e-30: equivalent()
    reports the residual each candidate reached instead of returning a car."""
    with pytest.raises(hisride.ConvergenceError, match="residual"):
        hisride.equivalent(canon, "bounce", canon_modes.bounce.pole, tol=1e-30)
    for tol in (0.0, -1e-12):   # an exact (or negative) tolerance is no tolerance
        with pytest.raises(hisride.ParameterError, match="tol"):
            hisride.equivalent(canon, "bounce", canon_modes.bounce.pole, tol=tol)


def test_the_equivalent_of_a_conventional_car_is_that_car(canon):
    """Inverse problem: the conventional car whose bounce eigenvalue equals the
    bounce eigenvalue of a conventional twin is the twin itself, however soft
    its spring (0.5 N/m: the body almost floats on its tyres at 0.006 Hz)."""
    for k, c in ((0.5, 1.0), (2.5e4, 1.5e3)):
        twin = canon.conventional(k, c)
        eq = hisride.equivalent(canon, "bounce", hisride.exact_modes(twin).bounce.pole)
        assert eq.k == pytest.approx(k, rel=1e-8) and eq.c == pytest.approx(c, rel=1e-8)


def test_exact_residues_match_a_contour_integral(canon, canon_modes):
    """Cauchy: the residue of T = D^-1 F at a simple root s_k is
    (1 / 2 pi j) of the integral of T around a small circle about s_k; the
    trapezoid rule on 16 points of radius 1e-3 |s_k| converges geometrically."""
    from hisride.modes import exact_residues
    from hisride.vehicle import road_forcing
    for m in canon_modes:
        r = 1e-3 * abs(m.pole)
        e = r * np.exp(2j * np.pi * np.arange(16) / 16)
        t = np.linalg.solve(dynamic_stiffness(canon, m.pole + e), road_forcing(canon, m.pole + e))
        contour = np.mean(t * e[:, None, None], axis=0)
        res = exact_residues(canon, [m.pole])[0][0]
        assert np.abs(res - contour).max() <= 1e-7 * np.abs(contour).max(), m.label


def test_effective_mass_is_half_the_second_derivative_of_the_stiffness(canon, canon_modes):
    """M_eff(s) - M = K_his''(s) / 2, checked against an independent
    three-point difference along the real direction (K_his is holomorphic)."""
    from hisride.hydraulics.network import his_stiffness
    from hisride.mechanics import mass_matrix
    from hisride.modes.identify import effective_mass
    for m in canon_modes:
        s, h = m.pole, 1e-3 * abs(m.pole)
        k = his_stiffness(canon.hydraulics, canon.body.half_spacing, [s + h, s, s - h])
        half_second = (k[0] - 2 * k[1] + k[2]) / (2 * h ** 2)
        added = effective_mass(canon, [s])[0] - mass_matrix(canon)
        assert np.abs(added - half_second).max() <= 1e-5 * np.abs(half_second).max(), m.label


# --------------------------------------------------------------------------
# Rational hydraulics
# --------------------------------------------------------------------------

def test_rational_circuit_without_pipes_is_exact(canon):
    """The rational model approximates only the pipes: a circuit of valves and
    accumulator branches alone has the exact volume stiffness, to roundoff."""
    import dataclasses
    from hisride.hydraulics import network as net, rational
    hyd = canon.hydraulics
    circuits = tuple(dataclasses.replace(c, elements=tuple(e for e in c.elements
                                                            if not isinstance(e, hisride.Pipe)))
                     for c in hyd.circuits)
    hyd = dataclasses.replace(hyd, circuits=circuits)
    s = 2j * np.pi * np.array([0.1, 1.0, 10.0, 100.0])
    for circuit in circuits:
        np.testing.assert_allclose(rational.volume_stiffness(circuit, hyd, s),
                                   net.volume_stiffness(circuit, hyd, s), rtol=1e-12)


def test_orders_for_an_unknown_pipe_are_refused(canon):
    """Input contract: an order for a pipe the car does not have is a
    ParameterError that lists the pipes it has."""
    from hisride.hydraulics import rational
    paths = [p for p, _ in rational.pipe_paths(canon.hydraulics)]
    with pytest.raises(hisride.ParameterError, match="must be a pipe path") as err:
        rational.check_orders(canon.hydraulics, {"no.such.pipe": (1, 1)})
    assert all(p in str(err.value) for p in paths)


def test_port_impedance_has_a_pole_at_rest(canon):
    """A closed circuit is a compliance: Z(s) ~ 1 1^T / (s C_total) as s -> 0,
    so s Z(s) at s = 1e-4 j rad/s is the static volume stiffness (to 1e-4,
    the valves' loss s R C), and Z(0) itself (infinite) is refused."""
    from hisride.hydraulics import network as net
    hyd = canon.hydraulics
    for circuit in hyd.circuits:
        s = 1e-4j
        np.testing.assert_allclose(s * net.port_impedance(circuit, hyd, [s])[0],
                                   np.full((2, 2), 1 / net.total_capacitance(circuit, hyd)),
                                   rtol=1e-4)
        with pytest.raises(hisride.ParameterError, match="non-zero"):
            net.port_impedance(circuit, hyd, [1.0j, 0.0])


def test_adaptive_quadrature_keeps_to_its_interval_budget():
    """2 + cos(w x) on [0, 1] with w = 2 pi 301.3 (integral 2 + sin(w) / w)
    needs hundreds of intervals at once: the default budget reaches it, a
    budget of 16 cannot and says so (ModelError), never evaluating more than
    15 nodes per allowed interval in one sweep."""
    from hisride.ride import adaptive_quad
    w, sizes = 2 * np.pi * 301.3, []

    def wave(x):
        sizes.append(x.size)
        return (2 + np.cos(w * x))[:, None]

    val, _ = adaptive_quad(wave, 0.0, 1.0)
    assert val[0] == pytest.approx(2 + np.sin(w) / w, rel=1e-5)
    sizes.clear()
    with pytest.raises(hisride.ModelError, match="did not reach"):
        adaptive_quad(wave, 0.0, 1.0, max_intervals=16)
    assert max(sizes) <= 15 * 16


# --------------------------------------------------------------------------
# Mechanics
# --------------------------------------------------------------------------

def test_mechanical_block_outputs_obey_the_kinematics(canon):
    """In the frequency domain the rates are s times the positions and the body
    accelerations s^2 times them: bounce_acc = s^2 y, roll_acc = s^2 theta,
    ydot = s y, and the body points above the struts move at
    ydot_bl/br = s (y +- b theta), for every input (road, strut and actuator
    forces); the tyre forces are (k_t + s c_t) (xi - y_w)."""
    from hisride.mechanics import mechanical_block
    blk = mechanical_block(canon)
    out = list(blk.output_labels)
    b = canon.body.half_spacing
    for f in (0.5, 3.0, 20.0):
        s = 2j * np.pi * f
        h = np.asarray(blk(s))
        row = {name: h[out.index(name)] for name in out}
        # the road-velocity inputs feed only the tyre forces: keep the others
        cols = [i for i, n in enumerate(blk.input_labels) if not n.startswith("xidot")]
        scale = np.abs(h[:, cols]).max()

        def same(a, c):
            np.testing.assert_allclose(a[cols], c[cols], rtol=1e-9, atol=1e-12 * scale)

        same(row["bounce_acc"], s ** 2 * row["y"])
        same(row["roll_acc"], s ** 2 * row["theta"])
        same(row["ydot"], s * row["y"])
        same(row["ydot_bl"], s * (row["y"] + b * row["theta"]))
        same(row["ydot_br"], s * (row["y"] - b * row["theta"]))
        # tyre force (positive = more compression) = (k_t + s c_t) (xi - y_w): for
        # a road height xi_l with its rate s xi_l, and for the strut/actuator forces
        for side, corner in (("left", canon.left), ("right", canon.right)):
            tyre = corner.tyre_stiffness + s * corner.tyre_damping
            i, j = (blk.input_labels.index(f"{n}_{side[0]}") for n in ("xi", "xidot"))
            f_row, y_row = row[f"tyre_force_{side}"], row[f"y_w{side[0]}"]
            assert f_row[i] + s * f_row[j] == pytest.approx(tyre * (1 - y_row[i] - s * y_row[j]),
                                                            rel=1e-9)
            forces = [blk.input_labels.index(n) for n in ("F_l", "F_r", "u_l", "u_r")]
            np.testing.assert_allclose(f_row[forces], -tyre * y_row[forces], rtol=1e-9)


def test_rational_pipe_keeps_its_volume_and_resistance_for_any_number_of_sections(canon):
    """However many Pi-sections N a pipe is lumped into, at rest it holds its
    whole volume's compressibility, c / s -> A L / beta, and the Poiseuille
    resistance of its whole length, b -> 8 mu L / (pi r^4); and it stays
    reciprocal, a d - b c = 1."""
    from hisride.hydraulics import rational
    fluid = canon.hydraulics.fluid
    pipe = hisride.Pipe(2.0, 0.012)
    s = np.array([1e-3j])
    for n in (1, 2, 3, 5):
        a, b, c, d = rational.pipe_chain(pipe, fluid, s, segments=n)
        np.testing.assert_allclose((c / s).real, pipe.area * pipe.length / fluid.bulk_modulus,
                                   rtol=1e-9)
        np.testing.assert_allclose(b.real, 8 * fluid.dynamic_viscosity * pipe.length
                                   / (np.pi * pipe.radius ** 4), rtol=1e-6)
        np.testing.assert_allclose(a * d - b * c, 1.0, atol=1e-12)


def test_full_band_ride_mean_squares_add_over_bands(canon):
    """A ride system built for the full band (0, inf) (its own LTI model):
    mean squares are additive over frequency, MS(0, 20) + MS(20, inf) =
    MS(0, inf), and the 0-20 Hz band carries most of each."""
    import math
    from hisride.ride import ride_system, rms_h2
    sys = ride_system(canon, hisride.Road(), 20.0, band_hz=(0.0, math.inf))
    full, low, high = (rms_h2(sys, band) for band in ((0.0, math.inf), (0.0, 20.0),
                                                      (20.0, math.inf)))
    for key in full:
        assert full[key] ** 2 == pytest.approx(low[key] ** 2 + high[key] ** 2, rel=1e-9), key
        assert low[key] > 0.9 * full[key], key


def test_an_undamped_car_has_the_normal_modes_of_k_and_m(canon):
    """No dampers, no tyre damping: the poles are j omega with omega^2 the
    eigenvalues of K x = omega^2 M x (a symmetric definite pencil), zeta = 0,
    and the infinite resonant peaks still give each mode its label (bounce and
    wheel hop in phase are mirror-symmetric shapes, roll and roll hop antisymmetric)."""
    import dataclasses
    from scipy.linalg import eigh
    from hisride.mechanics import mass_matrix, stiffness_matrix
    v = canon.conventional(16e3, 0.0)
    v = dataclasses.replace(v, left=dataclasses.replace(v.left, tyre_damping=0.0),
                            right=dataclasses.replace(v.right, tyre_damping=0.0))
    omega = np.sqrt(eigh(stiffness_matrix(v), mass_matrix(v), eigvals_only=True))
    modes = hisride.exact_modes(v)
    np.testing.assert_allclose(sorted(m.pole.imag for m in modes), omega, rtol=1e-9)
    for m in modes:
        assert abs(m.zeta) < 1e-12
        y_wl, y_wr, _, theta = m.shape
        symmetric = abs(y_wl - y_wr) < 1e-9 and abs(theta) < 1e-9
        assert symmetric == (m.label in ("bounce", "hop_bounce")), m.label


def test_an_equivalent_needing_negative_damping_does_not_exist(canon):
    """A target eigenvalue just beyond the undamped-strut one (what c_e = -0.5
    N s/m would give, by linear extrapolation from c_e = 0 and 1) needs a
    negative damper: no passive conventional car has it."""
    lam0, lam1 = (hisride.exact_modes(canon.conventional(16e3, c)).bounce.pole for c in (0.0, 1.0))
    with pytest.raises(hisride.ConvergenceError, match="not positive"):
        hisride.equivalent(canon, "bounce", lam0 - 0.5 * (lam1 - lam0))


def test_a_lossless_rational_pipe_is_its_inertance_and_compliance(canon):
    """Without friction a pipe lumped into N Pi-sections is, at low frequency,
    the plug-flow inertance rho L / A in series (b / s) and the compliance
    A L / beta in shunt (c / s), for any N."""
    from hisride.hydraulics import rational
    fluid = canon.hydraulics.fluid
    pipe = hisride.Pipe(2.0, 0.012, friction="lossless")
    s = np.array([1e-3j])
    for n in (1, 3):
        a, b, c, d = rational.pipe_chain(pipe, fluid, s, segments=n)
        np.testing.assert_allclose((b / s).real, fluid.density * pipe.length / pipe.area, rtol=1e-9)
        np.testing.assert_allclose((c / s).real, pipe.area * pipe.length / fluid.bulk_modulus,
                                   rtol=1e-9)


def test_lti_modes_of_a_conventional_car_are_exact(canon):
    """Without hydraulics the LTI model is the exact mechanics: its modes are
    the exact modes (upper half-plane), to rounding."""
    from hisride.modes import lti_modes
    v = canon.conventional(16e3, 1.2e3)
    for a, b in zip(lti_modes(v), hisride.exact_modes(v)):
        assert a.label == b.label and abs(a.pole - b.pole) <= 1e-9 * abs(b.pole)


def test_an_empty_or_reversed_band_is_refused():
    """A frequency band needs 0 <= low < high: (f, f) and (high, low) hold no band."""
    from hisride.vehicle import check_band
    assert check_band((0.0, 20.0)) == (0.0, 20.0)
    for bad in ((20.0, 20.0), (20.0, 0.5), (-1.0, 20.0)):
        with pytest.raises(hisride.ParameterError, match="low < high"):
            check_band(bad)


def test_quadrature_ignores_breakpoints_outside_its_interval():
    """Breakpoints outside (a, b) (modes above the band) must not extend the
    interval: int_1^2 x dx = 1.5 whatever points are offered."""
    from hisride.ride import adaptive_quad
    val, _ = adaptive_quad(lambda x: x[:, None], 1.0, 2.0, rtol=1e-12,
                           breakpoints=(0.25, 0.5, 1.5, 3.0, 1.0))
    assert val[0] == pytest.approx(1.5, rel=1e-12)


def test_h2_names_the_outputs_with_feedthrough():
    """White noise through a feedthrough has infinite variance: the error names
    exactly the outputs that have one."""
    import control
    from hisride.errors import ModelError
    sys = control.ss([[-1.0]], [[1.0]], [[1.0], [1.0]], [[0.0], [0.5]], outputs=["a", "b"])
    with pytest.raises(ModelError, match=r"\['b'\]"):
        hisride.rms_h2(sys)


def test_the_frequency_limit_is_inclusive():
    """MAX_FREQS frequencies per call are accepted, one more is refused."""
    from hisride.vehicle import MAX_FREQS, check_freqs_hz
    assert check_freqs_hz(np.zeros(MAX_FREQS)).size == MAX_FREQS
    with pytest.raises(hisride.ParameterError):
        check_freqs_hz(np.zeros(MAX_FREQS + 1))


def test_label_coordinates_measure_roll_and_pitch_at_the_corners():
    """The label coordinates express roll and pitch as the displacement they give
    at the corners: half the track times theta, half the wheelbase times phi (so
    body and wheel coordinates are comparable in metres)."""
    from hisride.modes.identify import frame
    car = hisride.preset("full_car_roll_his")
    fr = frame(car)
    shape = np.zeros(len(car.dofs))
    shape[car.dofs.index("theta")] = 1.0
    assert fr.coords[fr.labels.index("roll")] @ shape == pytest.approx(0.74)
    shape[:] = 0.0
    shape[car.dofs.index("phi")] = 1.0
    assert fr.coords[fr.labels.index("pitch")] @ shape == pytest.approx((1.13 + 1.47) / 2)


def test_a_layout_off_the_rectangle_labels_its_wheels_by_corner():
    """Four corners not on two axles and two sides (a diamond) have no
    four-wheel patterns: each wheel mode is named by its corner."""
    from hisride.car.params import Car, CarBody, CarCorner
    from hisride.modes.identify import wheel_patterns
    corners = tuple(CarCorner(n, x, y, 40.0, 2e5, 0.0, 2e4, 1000.0) for n, x, y in
                    (("front", 1.2, 0.0), ("rear", -1.2, 0.0), ("left", 0.0, 0.7),
                     ("right", 0.0, -0.7)))
    car = Car("diamond", CarBody(800.0, 300.0, 900.0), corners)
    labels, patterns = wheel_patterns(car)
    assert labels == ("hop_front", "hop_rear", "hop_left", "hop_right")
    np.testing.assert_array_equal(patterns, np.eye(4))
