"""The exact axle-delay H2 route (issue 11, item 3): the band integrals against
numerical quadrature, the variance against a brute-force integral, and the car
against the first wave's H2, the Pade route and quadrature.

Tolerances: the closed forms against scipy's adaptive quadrature of the same
integrands to 1e-9 (quad's own accuracy at epsrel 1e-12 on smooth, at most
~20-oscillation integrands); routes that share the road's rational fit agree
to the Pade delay's phase tolerance (1e-4 rad -> ~1e-5 of an RMS); against
quadrature of the exact spectra the fit's hundredths of a dB leave ~0.1 %.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import integrate, special

import hisride
from hisride.car.h2 import ROUTES, car_rms_h2, car_rms_h2_table, modal_plant
from hisride.car.lti import car_lti
from hisride.car.modal_h2 import band_variance, delayed_pole_integrals, scaled_e1
from hisride.car.params import Car, CarBody, CarCorner, from_vehicle
from hisride.car.ride import car_rms_quadrature
from hisride.errors import ParameterError

from plausible import plausible_full_car

ROAD = hisride.Road()


def _quad(fun, lo, hi, points=None):
    re = integrate.quad(lambda w: fun(w).real, lo, hi, epsabs=0, epsrel=1e-12, limit=2000,
                        points=points)[0]
    im = integrate.quad(lambda w: fun(w).imag, lo, hi, epsabs=0, epsrel=1e-12, limit=2000,
                        points=points)[0]
    return re + 1j * im


def test_scaled_e1_is_continuous_across_its_two_methods_and_never_overflows():
    for theta in np.linspace(-np.pi * 0.999, np.pi * 0.999, 41):
        inside = scaled_e1(39.999 * np.exp(1j * theta))
        outside = scaled_e1(40.001 * np.exp(1j * theta))
        # g is smooth: the step of 0.002 in |w| moves it by ~ |g| 0.002 / |w|
        assert abs(inside - outside) <= 1e-4 * abs(inside), theta
    big = scaled_e1(np.array([-1e5 + 3j, 1e5 - 2e4j, -7e3 + 0j, 2e4j]))
    assert np.all(np.isfinite(big))
    # e^w E1(w) ~ 1 / w for large |w|
    np.testing.assert_allclose(big, 1 / np.array([-1e5 + 3j, 1e5 - 2e4j, -7e3, 2e4j]),
                               rtol=1e-3)
    # on the real axis against scipy's real E1 (w > 0) and -e^w Ei(-w) (w < 0)
    x = np.array([0.3, 2.0, 35.0])
    np.testing.assert_allclose(scaled_e1(x + 0j).real, np.exp(x) * special.exp1(x), rtol=1e-13)
    np.testing.assert_allclose(scaled_e1(-x + 0j).real, -np.exp(-x) * special.expi(x),
                               rtol=1e-12)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("a", [-0.7 + 9.0j, -0.05 + 30.0j, -3.0 + 0j, -1e5 + 0j,
                               -40.0 - 60.0j, 0.7 + 9.0j, 0.05 - 30.0j, 3.0 + 0j,
                               -2.0 + 2 * math.pi * 20.0 * 1j, -2.0 + 6.0j])
@pytest.mark.parametrize("tau", [0.0, 1e-3, 0.12, 0.55])
def test_pole_integrals_match_quadrature(a, tau):
    lo, hi = 6.0 if a == -2.0 + 6.0j else 0.0, 2 * math.pi * 20.0
    got = delayed_pole_integrals(np.array([a]), tau, lo, hi)[0]
    want = _quad(lambda w: np.exp(1j * w * tau) / (1j * w - a), lo, hi,
                 points=[a.imag] if lo < a.imag < hi else None)
    assert abs(got - want) <= 1e-9 * max(abs(want), 1e-3), (got, want)


def test_pole_integrals_are_continuous_in_the_delay():
    a = np.array([-0.7 + 9.0j, -3.0 + 0j, 0.7 + 9.0j, -40 - 60j])
    zero = delayed_pole_integrals(a, 0.0, 0.0, 125.0)
    tiny = delayed_pole_integrals(a, 1e-10, 0.0, 125.0)
    np.testing.assert_allclose(tiny, zero, rtol=1e-7)


def test_band_variance_against_a_brute_force_integral():
    # a random stable system with three delayed groups, two white noises
    rng = np.random.default_rng(3)
    lam = np.concatenate([-rng.uniform(0.1, 3, 3) + 1j * rng.uniform(2, 60, 3),
                          -rng.uniform(0.1, 3, 3) - 1j * rng.uniform(2, 60, 3),
                          -rng.uniform(1, 500, 2)])
    res = rng.normal(size=(3, lam.size, 4, 2)) + 1j * rng.normal(size=(3, lam.size, 4, 2))
    delays = np.array([0.0, 0.31, 0.07])
    band = (2.0, 110.0)
    got = band_variance(lam, res, delays, band)

    def psd(w):
        g = np.einsum("gimw,i,g->mw", res, 1 / (1j * w - lam), np.exp(-1j * w * delays))
        return np.sum(np.abs(g) ** 2, axis=1)

    w = np.linspace(*band, 400_001)
    want = integrate.simpson(np.array([psd(x) for x in w[::50]]).T, x=w[::50]) / math.pi
    np.testing.assert_allclose(got, want, rtol=2e-5)   # Simpson on 8,000 panels


def test_the_half_car_equals_the_first_wave_h2():
    v = hisride.typical()
    car = from_vehicle(v)
    for speed in (10.0, 30.0):
        ref = hisride.rms_h2(hisride.ride_system(v, ROAD, speed))
        got = car_rms_h2(car, ROAD, speed, route="modal")
        for key, value in ref.items():
            # both are band Gramians of the same rational model: rounding only
            assert got[key] == pytest.approx(value, rel=1e-8), key


def test_modal_route_equals_the_pade_route():
    car = hisride.preset("full_car_hydragas")
    sys = car_lti(car)
    pade = car_rms_h2(car, ROAD, 30.0, sys=sys, route="pade")
    modal = car_rms_h2(car, ROAD, 30.0, sys=sys, route="modal")
    for key, value in pade.items():
        assert modal[key] == pytest.approx(value, rel=1e-4), key   # measured 2e-5


@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_conventional",
                                  "full_car_hydragas"])
def test_modal_route_against_quadrature_every_preset_every_speed(name):
    car = hisride.preset(name)
    speeds = (5.0, 10.0, 20.0, 30.0, 40.0)
    table = car_rms_h2_table({name: car}, ROAD, speeds, route="modal")[name]
    for speed in speeds:
        q = car_rms_quadrature(car, ROAD, speed)
        h = table[f"{speed:g}"]
        assert set(h) == set(q)
        for key in q:
            assert h[key] == pytest.approx(q[key], rel=0.005), (speed, key)  # measured 0.11 %


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6))
def test_modal_route_against_quadrature_on_plausible_full_cars(seed):
    car = plausible_full_car(np.random.default_rng(seed))
    # the H2 route's road is two wheel paths: the rear wheels follow the front ones
    y = {c.name: c.y for c in car.corners}
    path = {"rl": "fl", "rr": "fr"}
    car = replace(car, corners=tuple(replace(c, y=y[path.get(c.name, c.name)])
                                     for c in car.corners))
    speed = float(np.random.default_rng(seed + 1).uniform(5.0, 40.0))
    q = car_rms_quadrature(car, ROAD, speed)
    h = car_rms_h2(car, ROAD, speed, route="modal")
    for key in q:
        assert h[key] == pytest.approx(q[key], rel=0.02), (speed, key)


def test_a_plant_is_reused_across_speeds_and_routes_are_checked():
    car = hisride.preset("full_car_conventional")
    plant = modal_plant(car)
    assert plant.cond < 1e10 and np.all(plant.poles.real < 0)
    assert car_rms_h2(car, ROAD, 20.0, plant=plant) == car_rms_h2(car, ROAD, 20.0)
    assert ROUTES == ("auto", "modal", "pade")
    with pytest.raises(ParameterError, match="route"):
        car_rms_h2(car, ROAD, 20.0, route="sylvester")
    with pytest.raises(ParameterError, match="band"):
        car_rms_h2(car, ROAD, 20.0, band_hz=(0.0, math.inf))


def test_one_wheel_path_is_refused_with_the_corners_named():
    corners = (CarCorner("front", 1.2, 0.0, 40.0, 2e5, 0.0, 2e4, 1500.0),
               CarCorner("rear", -1.4, 0.0, 40.0, 2e5, 0.0, 2e4, 1500.0))
    car = Car("pitch", CarBody(700.0, pitch_inertia=1100.0), corners)
    with pytest.raises(ParameterError, match=r"car\.corners.*two wheel paths"):
        car_rms_h2(car, ROAD, 20.0)
    car_rms_quadrature(car, ROAD, 20.0)       # the quadrature route takes it


@pytest.mark.parametrize("coherence", ["none", "full"])
def test_every_coherence_of_the_tracks(coherence):
    # independent tracks: the car cannot follow the warp of its four wheel paths,
    # so tyre-force and deflection PSDs grow like f^-1/2 towards 0 Hz (integrable:
    # the quadrature integrates its first panel in f = f_s t^2)
    road = replace(ROAD, coherence=coherence)
    car = hisride.preset("full_car_roll_his")
    q = car_rms_quadrature(car, road, 15.0)
    h = car_rms_h2(car, road, 15.0, route="modal")
    for key in q:
        if q[key] > 1e-9 * max(q.values()):         # roll of identical tracks is zero
            assert h[key] == pytest.approx(q[key], rel=0.02), key  # measured 0.46 % ("none")


def test_three_axles_each_with_its_delay():
    # six wheels on two paths: three groups of delays, every pair of them integrated
    from hisride.car.params import BodyPoint
    corners = tuple(CarCorner(f"{a}{s}", x, y, 60.0, 4e5, 200.0, 6e4, 4000.0)
                    for a, x in (("f", 2.2), ("m", -1.0), ("r", -2.4))
                    for s, y in (("l", 0.95), ("r", -0.95)))
    car = Car("truck", CarBody(6000.0, 3000.0, 20000.0), corners,
              body_points=(BodyPoint("cab", 2.6, 0.5),))
    for speed in (8.0, 25.0):
        q = car_rms_quadrature(car, ROAD, speed)
        h = car_rms_h2(car, ROAD, speed)
        for key in q:
            assert h[key] == pytest.approx(q[key], rel=0.005), (speed, key)  # measured 1.2e-4


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**6))
def test_modal_route_equals_the_band_gramian_on_plausible_half_cars(seed):
    # one rational system (the car's LTI and weightings behind the road filters)
    # two ways: the modal sums and Gawronski's band Gramian, on any plausible car
    import control

    from hisride.car.h2 import _renamed, ride_plant
    from hisride.car.ride import car_rms_keys
    from hisride.road import fit_band_for, road_block
    from plausible import plausible_car
    car = from_vehicle(plausible_car(np.random.default_rng(seed)))
    speed = float(np.random.default_rng(seed + 3).uniform(5.0, 40.0))
    sys = car_lti(car)
    track = car.corners[0].y - car.corners[1].y
    road = _renamed(road_block(ROAD, track, speed, **fit_band_for(speed, (0.0, 20.0))),
                    ["w_in", "w_anti"], ["xi_left", "xi_right", "xidot_left", "xidot_right"],
                    "road")
    keys = list(car_rms_keys(car))
    whole = control.interconnect([road, ride_plant(car, sys)], inplist=["w_in", "w_anti"],
                                 outlist=keys, outputs=keys, check_unused=False)
    ref = hisride.rms_h2(whole, (0.0, 20.0))
    got = car_rms_h2(car, ROAD, speed, sys=sys, route="modal")
    for key, value in ref.items():
        assert got[key] == pytest.approx(value, rel=1e-7), key
