"""Ride of any car on the four-wheel road (issue 11, first part): tests from physics.

Tolerances: quadrature to rtol 1e-5 on each mean square, so two routes over
the same integrand agree to ~1e-8; symmetry identities hold to rounding."""
from dataclasses import replace

import numpy as np
import pytest

import hisride
from hisride.car import from_vehicle
from hisride.car.params import BodyPoint, Car, CarBody, CarCorner
from hisride.car.ride import car_response_psd, car_rms_keys, car_rms_quadrature, \
    corner_spectral_matrix
from hisride.cli import main

ROAD = hisride.Road()


def test_the_half_car_is_the_case_without_longitudinal_offsets():
    v = hisride.typical()
    car = from_vehicle(v)
    for speed in (10.0, 30.0):
        half = hisride.rms_quadrature(v, ROAD, speed)
        full = car_rms_quadrature(car, ROAD, speed)
        for key, value in half.items():
            assert full[key] == pytest.approx(value, rel=1e-8), key


@pytest.mark.parametrize("coherence", ["isotropic", "full", "none"])
def test_road_matrix_is_hermitian_psd_with_unit_coherence_on_one_path(coherence):
    road = replace(ROAD, coherence=coherence)
    car = hisride.preset("full_car_roll_his")
    f = np.linspace(0.05, 20.0, 120)
    for speed in (5.0, 20.0):
        s = corner_spectral_matrix(road, car, f, speed)
        assert np.abs(s - np.conj(np.swapaxes(s, 1, 2))).max() <= 1e-15 * np.abs(s).max()
        lam = np.linalg.eigvalsh(s)
        assert lam.min() >= -1e-12 * lam.max()
        g = hisride.road.temporal_psd(road, f, speed)
        np.testing.assert_allclose(s[:, 0, 0].real, g, rtol=1e-14)
        # rear-left on front-left's path: the same road (x_f - x_r) / V later
        tau = (1.13 + 1.47) / speed
        np.testing.assert_allclose(s[:, 2, 0], g * np.exp(-2j * np.pi * f * tau), rtol=1e-12)


def _fore_aft_symmetric(points=()):
    corners = tuple(CarCorner(n, x, y, 40.0, 2e5, 50.0, 2e4, 1500.0) for n, x, y in
                    (("fl", 1.3, 0.75), ("fr", 1.3, -0.75), ("rl", -1.3, 0.75),
                     ("rr", -1.3, -0.75)))
    return Car("sym", CarBody(1000.0, 400.0, 1600.0), corners, body_points=points)


def test_wheelbase_filtering_cancels_pitch_and_heave_where_the_delay_says():
    car = _fore_aft_symmetric()
    road = replace(ROAD, coherence="full")
    speed, wheelbase = 10.0, 2.6
    # in phase (V k / L): no pitch input; in anti-phase (V (k + 1/2) / L): no heave input
    f_pitch0 = np.array([1.0, 2.0]) * speed / wheelbase
    f_heave0 = np.array([0.5, 1.5]) * speed / wheelbase
    near = np.linspace(0.05, 8.0, 400)
    psd = car_response_psd(car, road, speed, np.concatenate([f_pitch0, f_heave0, near]))
    typical_pitch = np.median(psd["pitch_acc"][4:])
    typical_heave = np.median(psd["bounce_acc"][4:])
    assert np.all(np.abs(psd["pitch_acc"][:2]) <= 1e-12 * typical_pitch)   # rounding
    assert np.all(np.abs(psd["bounce_acc"][2:4]) <= 1e-12 * typical_heave)


def test_body_points():
    car = _fore_aft_symmetric((BodyPoint("cg", 0.0, 0.0), BodyPoint("seat", 0.3, 0.4)))
    assert car_rms_keys(car)[-2:] == ("point_acc_wk_cg", "point_acc_wk_seat")
    rms = car_rms_quadrature(car, ROAD, 20.0)
    assert rms["point_acc_wk_cg"] == pytest.approx(rms["bounce_acc_wk"], rel=1e-9)
    assert rms["point_acc_wk_seat"] > rms["point_acc_wk_cg"]   # roll and pitch add


def test_rms_cli_for_a_full_car(tmp_path, capsys):
    import json
    path = tmp_path / "f.toml"
    assert main(["vehicle", "--preset", "full_car_roll_his", "--write", str(path)]) == 0
    capsys.readouterr()
    assert main(["rms", "--vehicle", str(path), "--speed", "10", "--speed", "30",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"band_hz", "method", "road", "vehicles"}
    assert set(data["vehicles"]) == {"his", "equivalent_bounce", "equivalent_roll",
                                     "equivalent_realistic"}
    keys = set(data["vehicles"]["his"]["10"])
    assert keys == {"bounce_acc_wk", "pitch_acc_we", "roll_acc_we", "bounce_acc", "pitch_acc",
                    "roll_acc", "point_acc_wk_driver"} | \
        {f"{k}_{c}" for k in ("tyre_force", "deflection") for c in ("fl", "fr", "rl", "rr")}
    # faster is rougher on this road (the temporal PSD grows with V)
    assert data["vehicles"]["his"]["30"]["bounce_acc_wk"] > \
        data["vehicles"]["his"]["10"]["bounce_acc_wk"]
    assert main(["rms", "--vehicle", str(path), "--band", "0,inf"]) == 2
    assert "finite" in capsys.readouterr().err


def test_corner_profiles_have_the_four_wheel_spectra():
    from scipy import signal
    from hisride.car.ride import corner_profiles
    car = hisride.preset("full_car_roll_his")
    speed, fs, dur = 20.0, 64.0, 4096.0
    t, xi, xidot = corner_profiles(ROAD, car, speed, dur, fs, np.random.default_rng(7))
    assert xi.shape == (4, t.size) and np.all(np.isfinite(xi))
    nper = 1024
    f, pxx = signal.welch(xi, fs, nperseg=nper, axis=1)
    band = (f > 0.5) & (f < 15.0)
    s = corner_spectral_matrix(ROAD, car, f[band], speed)
    # Welch with 2 * T / nperseg - 1 ~ 15 half-overlapping segments: ~10 % scatter
    # per bin; the band average is far tighter.
    for i in range(4):
        ratio = pxx[i, band] / s[:, i, i].real
        assert abs(np.mean(ratio) - 1) < 0.03, i
    # the rear wheel is the front wheel (x_f - x_r) / V later: S_rl,fl = G e^{-j w tau}
    _, p_rf = signal.csd(xi[0], xi[2], fs, nperseg=nper)      # E[X_fl^* X_rl] = S_rl,fl
    tau = (1.13 + 1.47) / speed
    expect = s[:, 2, 0]
    rel = np.abs(p_rf[band] - expect) / np.abs(expect)
    assert np.median(rel) < 0.15
    phase_err = np.angle(p_rf[band] * np.exp(2j * np.pi * f[band] * tau))
    assert np.median(np.abs(phase_err)) < 0.05
    # rates are the derivatives of the heights (band-limited to 2 Hz so that a central
    # difference at 64 Hz is accurate to (2 pi 2 / 64)^2 / 6 = 1.6 %)
    t, xi, xidot = corner_profiles(ROAD, car, speed, 64.0, fs, np.random.default_rng(8),
                                   f_max=2.0)
    np.testing.assert_allclose(np.gradient(xi[1], t)[10:-10], xidot[1][10:-10],
                               atol=0.03 * np.abs(xidot[1]).max())



def test_h2_with_the_axle_delay_matches_quadrature():
    from hisride.car.h2 import car_rms_h2, delay_sections
    # the delay's sections: they sum to tau, and more of them at lower speeds
    assert delay_sections(0.5, 20.0).sum() == pytest.approx(0.5, rel=1e-14)
    assert delay_sections(0.5, 20.0).size > delay_sections(0.05, 20.0).size
    car = hisride.preset("full_car_hydragas")
    q = car_rms_quadrature(car, ROAD, 30.0)
    h = car_rms_h2(car, ROAD, 30.0)
    assert set(h) == set(q)
    for key in q:
        assert h[key] == pytest.approx(q[key], rel=0.005), key   # measured 0.07 %


@pytest.mark.skipif(not __import__("os").environ.get("HISRIDE_SLOW"),
                    reason="the full campaign takes minutes; HISRIDE_SLOW=1 runs it")
@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_conventional",
                                  "full_car_hydragas"])
def test_h2_campaign_every_preset_every_speed(name):
    from hisride.car.h2 import car_rms_h2
    from hisride.car.lti import car_lti
    car = hisride.preset(name)
    sys = car_lti(car)
    for speed in (5.0, 10.0, 20.0, 30.0, 40.0):
        q = car_rms_quadrature(car, ROAD, speed)
        h = car_rms_h2(car, ROAD, speed, sys=sys)
        for key in q:
            assert h[key] == pytest.approx(q[key], rel=0.02), (speed, key)


def test_filtering_speeds_cancel_the_body_mode_inputs():
    from hisride.car.ride import filtering_speeds, wheelbase
    car = _fore_aft_symmetric()
    modes = hisride.exact_modes(car)
    marks = filtering_speeds(car, modes, (1.0, 60.0))
    assert marks["bounce"] and marks["pitch"]
    road = replace(ROAD, coherence="full")
    for label, key in (("bounce", "bounce_acc"), ("pitch", "pitch_acc")):
        for v in marks[label]:
            f = modes[label].f_hz
            psd = car_response_psd(car, road, v, [f, 1.1 * f])[key]
            assert abs(psd[0]) <= 1e-12 * psd[1], (label, v)
    assert wheelbase(car) == pytest.approx(2.6)


def test_decoupled_axles_are_two_half_cars_with_the_delay():
    # pitch inertia m_s a b (dynamic index 1): in the pitch plane the body's mass
    # splits onto the two axles, which then move independently.  On identical
    # tracks (no roll input; roll would couple the axles through the rigid body)
    # each identical axle is the half-car of mass m_s / 2, the rear one on the same
    # road (x_f - x_r) / V later, so every per-corner RMS equals the half-car's.
    a = b = 1.3
    ms, ix = 1000.0, 400.0
    kw = dict(unsprung_mass=40.0, tyre_stiffness=2e5, tyre_damping=50.0,
              spring_stiffness=2e4, damper=1500.0)
    corners = tuple(CarCorner(n, x, y, **kw) for n, x, y in
                    (("fl", a, 0.75), ("fr", a, -0.75), ("rl", -b, 0.75), ("rr", -b, -0.75)))
    car = Car("decoupled", CarBody(ms, ix, ms * a * b), corners)
    half = hisride.Vehicle("axle", hisride.Body(ms / 2, ix / 2, 0.75, 1.5),
                           hisride.Corner(**kw), hisride.Corner(**kw))
    road = replace(ROAD, coherence="full")
    for speed in (8.0, 25.0):
        full = car_rms_quadrature(car, road, speed)
        one = hisride.rms_quadrature(half, road, speed)
        for corner, side in (("fl", "left"), ("rr", "right"), ("rl", "left")):
            for kind in ("tyre_force", "deflection"):
                assert full[f"{kind}_{corner}"] == pytest.approx(one[f"{kind}_{side}"],
                                                                 rel=1e-6), (speed, corner)
        assert full["roll_acc"] < 1e-9 * full["bounce_acc"]
    # with a pitch inertia off m_s a b the axles couple and the equality fails
    coupled = car_rms_quadrature(replace(car, body=CarBody(ms, ix, 0.7 * ms * a * b)), road, 8.0)
    assert abs(coupled["tyre_force_fl"] / one["tyre_force_left"] - 1) > 1e-3


def test_time_domain_rms_within_the_records_statistical_error():
    # the LTI model (with its weightings) driven by one seeded realisation of the
    # four-wheel road, in steady state (the synthesis is periodic: the second of
    # two periods), against quadrature of the exact model.  Each bin's power is
    # its mean times an exponential variable, so the record's mean square has
    # the standard error sqrt(sum_k p_k^2), p_k = PSD(f_k) df; allowed: four of
    # them plus 2 % (the LTI model's 1 % bound on an RMS).
    import control

    from hisride.car.h2 import ride_plant
    from hisride.car.lti import car_lti
    from hisride.car.ride import corner_profiles
    car = hisride.preset("full_car_roll_his")
    speed, fs, period = 20.0, 200.0, 300.0
    t, xi, xidot = corner_profiles(ROAD, car, speed, period, fs, np.random.default_rng(5),
                                   f_max=20.0)
    plant = ride_plant(car, car_lti(car))
    u = np.hstack([np.vstack([xi, xidot])] * 2)
    y = control.forced_response(plant, T=np.arange(u.shape[1]) / fs, U=u).outputs[:, t.size:]
    names = list(plant.output_labels)
    quad = car_rms_quadrature(car, ROAD, speed, (0.0, 20.0))
    fk = np.arange(1, int(20.0 * period) + 1) / period
    psd = car_response_psd(car, ROAD, speed, fk)
    for key, rms in quad.items():
        ms = np.mean(y[names.index(key)] ** 2)
        se = np.sqrt(np.sum((psd[key] / period) ** 2))
        assert abs(ms - rms ** 2) <= 4 * se + 0.02 * rms ** 2, key   # measured |z| <= 1.6
