"""Random road, ISO 2631-1 weightings, response PSDs and RMS by two methods."""
import json
import math

import control
import numpy as np
import pytest
from scipy import integrate, special

import hisride
from hisride.errors import ModelError
from hisride.iso2631 import weighting, weighting_abs, weighting_block
from hisride.ride import (RMS_KEYS, adaptive_quad, band_gramian, response_psd, rms_h2,
                          rms_quadrature, rms_table, ride_system, simulate)
from hisride.road import (ISO8608_CLASSES, Road, coherence, road_block, road_filters,
                          spectral_matrix, temporal_psd, track_psds)
from hisride.statespace import freqresp

ROAD = Road()
SPEEDS = (10.0, 30.0)


@pytest.fixture(scope="module")
def tables(fleet):
    quad = rms_table(fleet.vehicles, ROAD, SPEEDS, method="quadrature",
                     resonances=fleet.resonances())
    h2 = rms_table(fleet.vehicles, ROAD, SPEEDS, method="h2")
    return quad, h2


# --- road ---------------------------------------------------------------

@pytest.mark.parametrize("w", [0.8, 1.0, 1.25, 1.7, 2.0])
@pytest.mark.parametrize("kappa", [0.01, 0.08, 0.3, 1.0])
def test_coherence_matches_integral_of_the_isotropic_2d_spectrum(w, kappa):
    """gamma = S_cross / S_direct with the 2-D spectrum ~ |k|^-(2w+1) integrated
    across the track: int cos(2 pi eta B) (kappa^2 + eta^2)^-(w+1/2) d eta."""
    track = 1.5

    def across(weight_cos):
        f = lambda eta: (kappa ** 2 + eta ** 2) ** (-(w + 0.5))  # noqa: E731
        cut = 40 * kappa  # the peak of width kappa by plain quadrature, the tail by QAWF
        if weight_cos:
            g = lambda eta: f(eta) * np.cos(2 * np.pi * track * eta)  # noqa: E731
            head = integrate.quad(g, 0, cut, limit=400, epsabs=0, epsrel=1e-10)[0]
            return head + integrate.quad(f, cut, np.inf, weight="cos", wvar=2 * np.pi * track)[0]
        return integrate.quad(f, 0, np.inf, epsabs=0, epsrel=1e-12)[0]

    assert coherence(kappa, track, w) == pytest.approx(across(True) / across(False), rel=1e-6)


def test_coherence_limits_and_track_split():
    assert coherence(0.0, 1.5, 1.25) == 1.0
    assert coherence(50.0, 1.5, 1.25) < 1e-30
    k = np.logspace(-5, 1, 200)
    s_in, s_anti = track_psds(ROAD, k, 1.5)
    # the small-x series of 1 - gamma is good to 1e-8 of itself, 1e-11 of the sum
    np.testing.assert_allclose(s_in + s_anti, ROAD.spatial_psd(k), rtol=1e-10)
    g = ROAD.spatial_psd(k)
    # the difference of two near-equal halves cancels where gamma ~ 0: absolute floor
    assert np.all(np.abs(s_in - s_anti - g * coherence(k, 1.5, 1.25)) <= 1e-10 * g)
    assert np.all(s_anti > 0)


def test_road_spectra_units_and_conventions():
    f = np.array([0.5, 2.0, 8.0])
    np.testing.assert_allclose(temporal_psd(ROAD, f, 20.0), 50e-8 * (f / 20.0) ** -2.5 / 20.0)
    sm = spectral_matrix(ROAD, f, 20.0, 1.5)
    assert sm.shape == (3, 2, 2)
    # equal direct spectra; the cross-spectrum is G gamma at kappa = f / V (not f)
    g = temporal_psd(ROAD, f, 20.0)
    np.testing.assert_allclose(sm[:, [0, 1], [0, 1]], np.column_stack([g, g]), rtol=1e-12)
    np.testing.assert_allclose(sm[:, 0, 1], g * coherence(f / 20.0, 1.5, 1.25), rtol=1e-12)
    np.testing.assert_allclose(sm[:, 1, 0], sm[:, 0, 1], rtol=1e-12)
    # a spectral matrix is positive semi-definite: 0 < gamma < 1 strictly here
    assert np.all(np.linalg.eigvalsh(sm) > 0)
    two = Road(sided="two")
    np.testing.assert_allclose(two.spatial_psd(f), 2 * ROAD.spatial_psd(f))
    c = Road.iso8608("C")
    assert c.spatial_psd(0.1) == pytest.approx(256e-6)
    assert c.spatial_psd(0.2) == pytest.approx(64e-6)
    assert ISO8608_CLASSES["A"] == 16e-6 and ISO8608_CLASSES["H"] == pytest.approx(262144e-6)
    with pytest.raises(hisride.ParameterError, match="road class"):
        Road.iso8608("Z")
    with pytest.raises(hisride.ParameterError, match="Road.w"):
        Road(w=0.3)
    with pytest.raises(hisride.ParameterError, match="speed"):
        temporal_psd(ROAD, f, -1.0)


@pytest.mark.parametrize("n_zeros,message", [(1, "relative degree < 2"), (2, "strictly proper")])
def test_road_block_refuses_filters_of_relative_degree_below_2(monkeypatch, n_zeros, message):
    """road_filters itself never returns such filters (n_poles - n_zeros >= 2 is
    a ParameterError), so hand-made ones are slipped in: relative degree 1 is
    strictly proper (the heights have no feedthrough) but the road velocity
    s F(s) would need one, C B != 0; relative degree 0 is refused already by
    RoadFilter.ss."""
    import hisride.road as road
    good = road_filters(ROAD, 1.5)[0]
    bad = road.RoadFilter(good.gain, np.array([3.0, 30.0])[:n_zeros], np.array([1.0, 10.0]),
                          good.band, 0.0)
    monkeypatch.setattr(road, "road_filters", lambda *a, **k: (good, bad))
    with pytest.raises(ModelError, match=message):
        road.road_block(ROAD, 1.5, 10.0)
    # two poles, no zero: relative degree 2 passes, and xidot is s times xi
    fine = road.RoadFilter(good.gain, np.zeros(0), np.array([1.0, 10.0]), good.band, 0.0)
    monkeypatch.setattr(road, "road_filters", lambda *a, **k: (good, fine))
    blk = road.road_block(ROAD, 1.5, 10.0)
    g = freqresp(blk, [2.0])[0]
    np.testing.assert_allclose(g[2:], 2j * g[:2], rtol=1e-9)


def test_shaping_filters_fit_and_are_minimum_phase():
    for flt in road_filters(ROAD, 1.5):
        assert flt.max_error_db < 0.05
        assert np.all(flt.poles > 0) and np.all(flt.zeros > 0)   # roots at -poles, -zeros
        assert flt.poles.size - flt.zeros.size >= 2
    blk = road_block(ROAD, 1.5, 20.0)
    assert np.all(control.poles(blk).real < 0)
    f = np.array([0.1, 1.0, 5.0, 15.0])
    g = freqresp(blk, 2 * np.pi * f)
    # one-sided PSD of xi_l: 2 (|F_in|^2 + |F_anti|^2) for unit white noises
    psd_l = 2 * np.sum(np.abs(g[:, 0, :]) ** 2, axis=1)
    np.testing.assert_allclose(psd_l, temporal_psd(ROAD, f, 20.0), rtol=0.012)
    cross = 2 * np.sum(g[:, 0, :] * np.conj(g[:, 1, :]), axis=1).real
    # the cross-spectrum is the difference of the two fitted parts: its error is
    # bounded by theirs, i.e. relative to the direct spectrum
    exact_cross = spectral_matrix(ROAD, f, 20.0, 1.5)[:, 0, 1]
    assert np.all(np.abs(cross - exact_cross) <= 0.012 * temporal_psd(ROAD, f, 20.0))
    # road velocity is the derivative of the height
    np.testing.assert_allclose(g[:, 2], 2j * np.pi * f[:, None] * g[:, 0], rtol=1e-9)


# --- ISO 2631-1 -----------------------------------------------------------

# ISO 2631-1:1997 Tables 3 and 4, factors x 1000 at the one-third-octave centres.
TABLE_F = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5,
           3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]
TABLES = {
    "Wk": [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
           967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132],
    "Wd": [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642,
           512, 409, 323, 253, None, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1],
    "We": [62.5, 97.5, 159, 245, 368, 536, 723, 862, 939, 941, 880, 772, 632, 512, 409, 323,
           253, 202, 160, 125, 100, 80.1, 62.5, 50.0, 39.9, 31.6, 24.7, 19.4, 14.8, 10.5],
}


@pytest.mark.parametrize("name", ["Wk", "Wd", "We"])
def test_weightings_match_the_standards_tables(name):
    """Within the tables' 3-digit rounding (0.5 %) plus 0.3 %.  (Wd at 10 Hz is
    left out: secondary sources print 212, the formula and its neighbours give 202.)"""
    f = np.array([x for x, t in zip(TABLE_F, TABLES[name]) if t is not None])
    ref = np.array([t for t in TABLES[name] if t is not None]) / 1000
    np.testing.assert_allclose(weighting_abs(name, f), ref, rtol=0.008)


def test_weighting_block_equals_its_transfer_function():
    f = np.logspace(-1, 2, 30)
    for name in ("Wk", "We", "Wd"):
        blk = weighting_block(name, "a", "b")
        tf = weighting(name)
        np.testing.assert_allclose(np.abs(freqresp(blk, 2 * np.pi * f)[:, 0, 0]),
                                   np.abs(tf(2j * np.pi * f)), rtol=1e-9)
        assert blk.input_labels == ["a"] and blk.output_labels == ["b"]
    with pytest.raises(hisride.ParameterError, match="weighting"):
        weighting("Wz")


# --- quadrature and H2 ---------------------------------------------------

def test_adaptive_quadrature_on_a_closed_form():
    """int_0^20 f^1.5 exp(-f) df = lower incomplete gamma(2.5, 20)."""
    val, err = adaptive_quad(lambda x: (x ** 1.5 * np.exp(-x))[:, None], 0.0, 20.0, rtol=1e-10)
    exact = special.gamma(2.5) * special.gammainc(2.5, 20.0)
    assert val[0] == pytest.approx(exact, rel=1e-10)


def test_quadrature_is_converged_and_matches_fine_simpson(car):
    fine = rms_quadrature(car, ROAD, 10.0, rtol=1e-9)
    default = rms_quadrature(car, ROAD, 10.0)
    for k in RMS_KEYS:
        assert default[k] == pytest.approx(fine[k], rel=1e-4)   # converged to 0.01 %
    f = np.linspace(0, 20, 200_001)[1:]
    psd = response_psd(car, ROAD, 10.0, f)
    for k in RMS_KEYS:
        simpson = math.sqrt(integrate.simpson(np.concatenate([[0.0], psd[k]]),
                                              x=np.concatenate([[0.0], f])))
        assert simpson == pytest.approx(fine[k], rel=1e-3)


def test_band_gramian_matches_direct_integral():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(6, 6))
    a -= (np.max(np.linalg.eigvals(a).real) + 0.5) * np.eye(6)
    b = rng.normal(size=(6, 2))
    band = (0.05, 0.4)
    p = band_gramian(a, b, band)

    def integrand(w):
        r = np.linalg.solve(1j * w * np.eye(6) - a, b)
        return (r @ r.conj().T).real

    w = np.linspace(2 * np.pi * band[0], 2 * np.pi * band[1], 20_001)
    vals = np.array([integrand(x) for x in w])
    direct = 2 * integrate.simpson(vals, x=w, axis=0) / (2 * np.pi)  # +/- w halves
    np.testing.assert_allclose(p, direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())
    full = band_gramian(a, b, (0, math.inf))
    np.testing.assert_allclose(band_gramian(a, b, (0, 1e6)), full, rtol=1e-5, atol=1e-9)


def test_h2_agrees_with_quadrature_within_2_percent(tables):
    quad, h2 = tables
    worst = 0.0
    for name in quad.values:
        for s in SPEEDS:
            for k in RMS_KEYS:
                rel = abs(h2.values[name][s][k] / quad.values[name][s][k] - 1)
                worst = max(worst, rel)
    assert worst <= 0.02, worst


def test_rms_table_plots_itself(tables):
    fig, axes = tables[0].plot()
    assert len(axes) == 2 and len(axes[0].patches) == 3 * 4
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_papers_qualitative_findings(tables):
    quad, _ = tables
    for s in SPEEDS:
        v = {n: quad.values[n][s] for n in quad.values}
        his, eb, er = v["his"], v["equivalent_bounce"], v["equivalent_roll"]
        assert eb["bounce_acc_wk"] <= his["bounce_acc_wk"] < er["bounce_acc_wk"]
        assert his["tyre_force_left"] < er["tyre_force_left"]
        assert er["deflection_left"] < his["deflection_left"] < eb["deflection_left"]


def test_two_sided_reading_scales_rms_by_sqrt2(car):
    one = rms_quadrature(car, ROAD, 10.0)
    two = rms_quadrature(car, Road(sided="two"), 10.0)
    for k in RMS_KEYS:
        assert two[k] == pytest.approx(math.sqrt(2) * one[k], rel=1e-6)


def test_full_band_h2_exceeds_the_band(car):
    sys = ride_system(car, ROAD, 10.0)
    band, full = rms_h2(sys, (0, 20)), rms_h2(sys, (0, math.inf))
    for k in RMS_KEYS:
        assert full[k] >= band[k]
    # tyre force: c_t xi_dot keeps content above 20 Hz that only the road roll-off limits
    assert full["tyre_force_left"] > 1.01 * band["tyre_force_left"]


def test_rms_h2_refuses_infinite_variance():
    unstable = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], outputs=["y"])
    with pytest.raises(ModelError, match="not asymptotically stable"):
        rms_h2(unstable)
    improper = control.ss([[-1.0]], [[1.0]], [[1.0]], [[1.0]], outputs=["y"])
    with pytest.raises(ModelError, match="feedthrough"):
        rms_h2(improper)


@pytest.mark.parametrize("band", [(0.0, 20.0), (0.0, math.inf)])
def test_rms_h2_refuses_a_gramian_that_is_not_positive_semi_definite(band):
    """Two systems that pass the stability test but whose band Gramian is no
    variance.  A numerically marginal pole, s = -1e-300: the true Gramian
    1 / (2e-300) is finite, but scipy's Lyapunov solver perturbs the
    near-singular equation and returns a negative number (without the check
    rms_h2 reports an RMS of 0 instead of 7e149; should a solver ever get it
    right, that right answer is accepted).  And an output row of 1e200 on a
    Gramian of 1/2: C P C^T overflows to inf, deterministically."""
    import warnings
    marginal = control.ss([[-1e-300]], [[1.0]], [[1.0]], [[0.0]], outputs=["y"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # scipy's "perturbing the coefficients"
        try:
            rms = rms_h2(marginal, band)["y"]
        except ModelError as err:
            assert "not positive semi-definite" in str(err)
        else:   # nearly all of the variance is below 1e-290 Hz: band = full band
            assert rms == pytest.approx(math.sqrt(0.5e300), rel=1e-6)
    huge = control.ss([[-1.0]], [[1.0]], [[1e200]], [[0.0]], outputs=["y"])
    with pytest.raises(ModelError, match="not positive semi-definite"):
        rms_h2(huge, band)
    # the same systems, scaled to sane numbers, pass: sigma^2 = c^2 b^2 / (2 |a|) full band
    assert rms_h2(control.ss([[-2.0]], [[1.0]], [[3.0]], [[0.0]], outputs=["y"]),
                  (0.0, math.inf))["y"] == pytest.approx(3 / 2, rel=1e-12)


def test_bad_band_and_method(car):
    with pytest.raises(hisride.ParameterError, match="band_hz"):
        rms_quadrature(car, ROAD, 10.0, band_hz=(5.0, 5.0))
    with pytest.raises(hisride.ParameterError, match="method"):
        rms_table({"his": car}, ROAD, [10.0], method="monte-carlo")


# --- time domain -----------------------------------------------------------

def test_time_domain_simulation_is_the_response_to_its_own_road(car):
    """A seeded 60 s Gaussian road at 400 Hz through control.forced_response,
    all eight outputs, left and right.

    Instead of the ensemble (whose mean square a 60 s record only pins to
    4 sigma = 17-46 %: few lines fall in each resonance, and 4x the record
    would only halve that), the record is compared with the response to the
    road it was actually given: the FFT lines X of both tracks' heights.

    1. Against the LTI model it simulates, line by line: forced_response holds
       the input linearly between samples, so a line at f reaches the
       strictly proper part as lines at f + m fs weighted sinc^2((f + m fs)/fs)
       (images |m| <= 3 kept; the rest are < 1e-7 of the output) and the
       feedthrough D exactly; the periodic steady state has no transient
       (e^-78 after one period).  Tolerance 1e-5 of the largest line.
    2. Against the exact model, the mean squares: 1 %.  The LTI model is
       within 1 % per FRF entry and the hold lowers a line's power by
       1 - sinc^4(f/fs) (at most 3.3 %, at 20 Hz); these outputs carry little
       power near 20 Hz (measured: <= 0.4 %).
    3. Simulation.welch band powers against Welch of the exact response to
       the same lines: 2 %, for the reasons of 2 (measured <= 0.6 %)."""
    from hisride.iso2631 import weighting
    from hisride.ride import weighted_vehicle
    from hisride.vehicle import OUTPUTS, output_frf
    duration, fs, speed = 60.0, 400.0, 10.0
    sim = simulate(car, ROAD, speed, duration, fs, np.random.default_rng(2026))
    n = sim.t.size
    assert set(sim.outputs) == set(RMS_KEYS)
    x = np.fft.rfft(sim.xi, axis=1)
    f_all = np.fft.rfftfreq(n, 1 / fs)
    k = np.where((f_all > 0) & (f_all <= 20.0 + 1e-9))[0]    # the synthesised lines
    f = f_all[k]
    assert np.all(np.abs(np.delete(x, k, axis=1)) <= 1e-12 * np.abs(x).max())
    y = {name: np.fft.rfft(sig) for name, sig in sim.outputs.items()}

    # 1. the LTI system, first-order hold and its images included
    sysw = weighted_vehicle(car)
    u = np.vstack([x[:, k], 2j * np.pi * f * x[:, k]])    # xi_l, xi_r, xidot_l, xidot_r
    d = np.asarray(sysw.D)
    pred = d @ u
    for m in range(-3, 4):
        g = freqresp(sysw, 2 * np.pi * (f + m * fs)) - d
        pred = pred + np.einsum("nij,jn->in", g, u) * np.sinc((f + m * fs) / fs) ** 2
    for i, name in enumerate(sysw.output_labels):
        line = y[name][k]
        np.testing.assert_allclose(line, pred[i], rtol=0, atol=1e-5 * np.abs(line).max(),
                                   err_msg=name)
        assert np.all(np.abs(np.delete(y[name], k)) <= 1e-9 * np.abs(line).max()), name

    # 2. the exact model on the same lines
    h = output_frf(car, f)
    exact = {name: np.einsum("nj,jn->n", h[:, i], x[:, k]) for i, name in enumerate(OUTPUTS)}
    exact["bounce_acc_wk"] = exact["bounce_acc"] * weighting("Wk")(2j * np.pi * f)
    exact["roll_acc_we"] = exact["roll_acc"] * weighting("We")(2j * np.pi * f)
    rms = sim.rms()
    for name in RMS_KEYS:
        ms = 2 / n ** 2 * np.sum(np.abs(exact[name]) ** 2)   # one-sided lines, none at 0 or fs/2
        assert rms[name] ** 2 == pytest.approx(ms, rel=0.01), name

    # 3. Simulation.welch: band powers against the same estimator applied to the
    # exact model's response to the same lines (the estimator's own scatter,
    # up to 20 % on a 60 s record, is common to both and cancels)
    from scipy import signal
    fw, pw = sim.welch(nperseg=8192)
    for name in ("bounce_acc_wk", "tyre_force_left", "tyre_force_right", "deflection_right"):
        spec = np.zeros(f_all.size, complex)
        spec[k] = exact[name]
        fr, pr = signal.welch(np.fft.irfft(spec, n), fs=fs, nperseg=8192)
        np.testing.assert_array_equal(fw, fr)
        for lo, hi in ((0.5, 2.0), (2.0, 6.0), (6.0, 12.0)):
            bins = (fw >= lo) & (fw < hi)
            assert pw[name][bins].sum() == pytest.approx(pr[bins].sum(), rel=0.02), (name, lo)


def test_both_synthesised_tracks_have_the_road_spectra_and_coherence():
    """A 20,000 s two-track record (Welch, Hann, 4096 points = 0.0122 Hz bins,
    ~490 segments) in octave bands from 0.25 to 16 Hz, against the model:
    each track's power G(f) df, the co-spectrum G gamma df (gamma from
    hisride.road.coherence at kappa = f / V), no quadrature spectrum.

    The record is a sum of lines f_k = k / T with independent Gaussian
    in-phase and anti-phase parts of powers E_s = G (1 + gamma)/2 df and
    E_a = G (1 - gamma)/2 df (exponentially distributed), so a band's
    direct power has the standard deviation sqrt(sum (E_s + E_a)^2), its
    co-power (= P_s - P_a per line) sqrt(sum E_s^2 + E_a^2) and its
    quadrature power sqrt(sum 2 E_s E_a).  Bound: 4.5 of those (over 100
    seeds the largest of these 24 z-scores was 3.8, their mean |bias| 0.2).
    Relative to the band power that is 7 % in the lowest band, 1.3 % in the
    highest; the co-spectrum to <= 2 % of the direct power."""
    from scipy import signal
    from hisride.road import profiles
    speed, track, duration, fs = 10.0, 1.5, 20_000.0, 50.0
    t, xi, xidot = profiles(ROAD, track, speed, duration, fs, np.random.default_rng(8608))
    fw, p_l = signal.welch(xi[0], fs=fs, nperseg=4096)
    _, p_r = signal.welch(xi[1], fs=fs, nperseg=4096)
    _, c_lr = signal.csd(xi[0], xi[1], fs=fs, nperseg=4096)
    dfw, df = fw[1] - fw[0], 1 / duration
    f = np.arange(1, int(fs / 2 / df)) * df
    g = temporal_psd(ROAD, f, speed) * df
    gam = coherence(f / speed, track, ROAD.w)
    e_s, e_a = g * (1 + gam) / 2, g * (1 - gam) / 2
    for lo, hi in ((0.25, 0.5), (0.5, 1.0), (1.0, 2.0), (2.0, 4.0), (4.0, 8.0), (8.0, 16.0)):
        bins = (fw >= lo) & (fw < hi)
        lines = (f >= fw[bins][0] - dfw / 2) & (f < fw[bins][-1] + dfw / 2)   # the bins' span
        direct, cross = g[lines].sum(), (g * gam)[lines].sum()
        sd_direct = math.sqrt(np.sum(g[lines] ** 2))
        sd_cross = math.sqrt(np.sum(e_s[lines] ** 2 + e_a[lines] ** 2))
        sd_quad = math.sqrt(np.sum(2 * e_s[lines] * e_a[lines]))
        for side, p in (("left", p_l), ("right", p_r)):
            assert abs(p[bins].sum() * dfw - direct) <= 4.5 * sd_direct, (side, lo)
        assert abs(c_lr[bins].real.sum() * dfw - cross) <= 4.5 * sd_cross, lo
        assert abs(c_lr[bins].imag.sum() * dfw) <= 4.5 * sd_quad, lo
        # the band coherence the record carries, read back: co-power / direct power
        est = c_lr[bins].real.sum() / math.sqrt(p_l[bins].sum() * p_r[bins].sum())
        assert est == pytest.approx(cross / direct, abs=4.5 * (sd_cross + sd_direct) / direct), lo
    # the rates are the time derivatives of the heights, track by track: on the
    # record's lines, FFT(xidot) = j 2 pi f FFT(xi) (a periodic trigonometric sum)
    spec, rate = np.fft.rfft(xi, axis=1), np.fft.rfft(xidot, axis=1)
    jw = 2j * np.pi * np.fft.rfftfreq(t.size, 1 / fs)
    np.testing.assert_allclose(rate, jw * spec, rtol=0, atol=1e-9 * np.abs(rate).max())


def test_profiles_need_a_generator():
    from hisride.road import profiles
    with pytest.raises(hisride.ParameterError, match="rng"):
        profiles(ROAD, 1.5, 10.0, 10.0, 100.0, rng=42)
    t, xi, xidot = profiles(ROAD, 1.5, 10.0, 10.0, 100.0, np.random.default_rng(0))
    t2, xi2, _ = profiles(ROAD, 1.5, 10.0, 10.0, 100.0, np.random.default_rng(0))
    np.testing.assert_array_equal(xi, xi2)
    assert xi.shape == xidot.shape == (2, t.size)


# --- CLI and figures -------------------------------------------------------

@pytest.mark.parametrize("method", ["quadrature", "h2"])
def test_cli_rms_json(capsys, method):
    from hisride.cli import main
    assert main(["rms", "--speed", "10", "--speed", "30", "--method", method, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["band_hz"] == [0.0, 20.0] and data["method"] == method
    assert data["road"] == {"c": 50e-8, "w": 1.25, "sided": "one"}
    assert set(data["vehicles"]) == {"his", "equivalent_bounce", "equivalent_roll"}
    for per in data["vehicles"].values():
        assert set(per) == {"10", "30"}
        assert {"bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left",
                "bounce_acc", "roll_acc"} <= set(per["10"])


def test_cli_weighting_and_errors(capsys):
    from hisride.cli import main
    assert main(["weighting", "Wk", "--freqs", "1,4,8", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["freqs_hz"] == [1.0, 4.0, 8.0]
    np.testing.assert_allclose(data["abs"], [0.482, 0.967, 1.036], rtol=2e-3)
    for argv in (["rms", "--speed", "-5"], ["rms", "--band", "3,1"], ["weighting", "Wq",
                                                                      "--freqs", "1"]):
        assert main(argv) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_response_psd_figure(fleet, tmp_path):
    from hisride.plots import plot_response_psd, save
    f = np.linspace(0.05, 20, 200)
    psds = {n: response_psd(v, ROAD, 10.0, f) for n, v in fleet.vehicles.items()}
    fig, axes = plot_response_psd(f, psds, 10.0)
    assert axes.shape == (2, 2) and len(axes[0, 0].get_lines()) == 3
    assert save(fig, tmp_path / "f3.png").stat().st_size > 10_000


def test_band_gramian_logm_path_equals_eigen_path(monkeypatch):
    import hisride.ride as ride
    rng = np.random.default_rng(9)
    a = rng.normal(size=(5, 5)) - 4 * np.eye(5)
    b = rng.normal(size=(5, 1))
    eig = band_gramian(a, b, (0.1, 0.9))
    monkeypatch.setattr(ride, "_force_logm", True)
    np.testing.assert_allclose(band_gramian(a, b, (0.1, 0.9)), eig, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("speed", [2.0, 60.0])
def test_h2_refits_the_road_filters_outside_the_default_band(car, speed):
    """At 2 and 60 m/s the default spatial band does not cover 0-20 Hz; the
    filters are refitted and H2 still agrees with quadrature."""
    from hisride.road import fit_band_for
    assert fit_band_for(speed, (0, 20))
    h2 = rms_table({"his": car}, ROAD, [speed], method="h2").values["his"][speed]
    quad = rms_quadrature(car, ROAD, speed)
    for k in RMS_KEYS:
        assert h2[k] == pytest.approx(quad[k], rel=0.02)


def test_ride_system_itself_refits_for_its_band(car):
    """ride_system at 2 m/s chooses the wider filter band on its own."""
    sys = ride_system(car, ROAD, 2.0, band_hz=(0, 20))
    assert sys.nstates > ride_system(car, ROAD, 10.0).nstates
    assert rms_h2(sys)["bounce_acc_wk"] == pytest.approx(
        rms_quadrature(car, ROAD, 2.0)["bounce_acc_wk"], rel=0.02)


def test_road_filter_psd_takes_a_scalar():
    from hisride.road import road_filters
    f_in, _ = road_filters(hisride.Road(), 1.5)
    grid = f_in.psd(np.array([0.1, 0.2]))
    assert np.ndim(f_in.psd(0.1)) == 0
    assert float(f_in.psd(0.1)) == pytest.approx(grid[0], rel=1e-15)


def test_weighted_vehicle_is_joined_once_per_model_and_fresh_each_call(car):
    """weighted_vehicle caches the join by the model's values: two calls give
    equal systems that are distinct objects, a model changed in place (same
    object) gets its own join, and the weighted outputs are the model's
    accelerations through Wk / We (its FRF times the weighting)."""
    from hisride.iso2631 import weighting
    from hisride.ride import weighted_vehicle
    from hisride.statespace import freqresp
    sys = hisride.lti(car)
    a1, a2 = weighted_vehicle(car, sys), weighted_vehicle(car, sys)
    assert a1 is not a2
    for m in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(a1, m), getattr(a2, m))
    w = 2 * np.pi * np.array([0.5, 2.0, 8.0])
    ga, gs = freqresp(a1, w), freqresp(sys, w)
    i_w, i_s = a1.output_labels.index("bounce_acc_wk"), sys.output_labels.index("bounce_acc")
    wk = np.array([complex(weighting("Wk")(1j * x)) for x in w])
    np.testing.assert_allclose(ga[:, i_w, :], gs[:, i_s, :] * wk[:, None], rtol=1e-9)
    changed = sys.copy()
    changed.A[...] = np.asarray(sys.A) * 1.01     # in place: the same labels, other values
    b = weighted_vehicle(car, changed)
    assert not np.allclose(np.asarray(b.A), np.asarray(a1.A))
