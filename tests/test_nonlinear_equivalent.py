"""Equivalent (statistical) linearisation of orifice valves (issue 15, item 4)."""

import math

import control
import numpy as np
import pytest

import hisride
from hisride.errors import ModelError, ParameterError
from hisride.io import vehicle_from_toml, vehicle_to_toml
from hisride.nonlinear import NonlinearModel, example_car
from hisride.nonlinear.equivalent import (_orifices, _with_valves, equivalent_linear,
                                          equivalent_rms_table, flow_rms)
from hisride.params import OrificeValve, Valve
from hisride.ride import rms_h2
from hisride.road import Road, road_block


@pytest.fixture(scope="module")
def car():
    return example_car()


def test_formula_is_the_mean_square_optimum():
    # R = E[Q f(Q)] / E[Q^2] for Gaussian Q, by 80-point Gauss-Hermite (exact for
    # polynomials to degree 159; |Q|^3 is smooth enough for 1e-6 here)
    x, w = np.polynomial.hermite_e.hermegauss(80)
    w = w / w.sum()
    for sigma, r0, k in ((1e-4, 1.5e8, 1e12), (3e-4, 1e7, 5e11), (1e-5, 1e9, 1e13)):
        q = sigma * x
        f = r0 * q + k * q * np.abs(q)
        best = (w @ (q * f)) / (w @ q ** 2)
        valve = OrificeValve(laminar_resistance=r0, coefficient=k, linearisation_flow=sigma)
        assert valve.resistance == pytest.approx(best, rel=2e-4)
        assert valve.resistance == pytest.approx(r0 + math.sqrt(8 / math.pi) * k * sigma,
                                                 rel=1e-15)


def test_linearisation_flow_field():
    assert OrificeValve(laminar_resistance=2e8, coefficient=1e12).resistance == 2e8
    with pytest.raises(ParameterError, match="linearisation_flow"):
        OrificeValve(laminar_resistance=2e8, discharge_coefficient=0.7, area=3e-5,
                     linearisation_flow=1e-4)
    with pytest.raises(ParameterError, match="linearisation_flow"):
        OrificeValve(laminar_resistance=2e8, coefficient=1e12, linearisation_flow=-1.0)
    with pytest.raises(ParameterError, match="linearisation_flow"):
        OrificeValve(laminar_resistance=2e8, coefficient=1e12, linearisation_flow=math.nan)


def test_file_round_trip_keeps_the_linearisation(car):
    eq = equivalent_linear(car, Road(), 20.0)
    back = vehicle_from_toml(vehicle_to_toml(eq.car))
    assert back == eq.car
    assert "linearisation_flow" in vehicle_to_toml(eq.car)
    assert "linearisation_flow" not in vehicle_to_toml(car)


def test_linear_car_is_its_own_equivalent():
    v = hisride.typical()
    eq = equivalent_linear(v, Road(), 20.0)
    assert eq.car is v and eq.iterations == 0 and eq.sigma_q == {}


def test_fixed_point(car):
    road = Road.iso8608("C")
    eq = equivalent_linear(car, road, 20.0, tol=1e-8)
    assert eq.residuals[-1] <= 1e-8
    assert len(eq.sigma_q) == 6          # three orifices per circuit
    again = flow_rms(eq.car, road, 20.0)
    for p, s in eq.sigma_q.items():
        # the flows of the equivalent car are the flows it was linearised at
        assert again[p] == pytest.approx(s, rel=1e-7)
        assert eq.resistance[p] == pytest.approx(
            eq.laminar[p] + math.sqrt(8 / math.pi) * 1e12 * s, rel=1e-12)
        assert eq.resistance[p] > eq.laminar[p]
    # convergence is monotone after the first step (the map G decreases in R)
    assert all(b < a for a, b in zip(eq.residuals[1:], eq.residuals[2:]))


def test_rougher_road_stiffer_valves(car):
    r = [equivalent_linear(car, Road.iso8608(c), 20.0).resistance for c in "ABC"]
    for p in r[0]:
        assert r[0][p] < r[1][p] < r[2][p]


def test_weak_orifice_is_the_linear_car():
    lin = hisride.typical()
    weak = example_car(coefficient=1e6)     # K sigma ~ 1e-6 R_0
    table, fixed = equivalent_rms_table({"weak": weak}, Road(), [20.0])
    want = hisride.rms_quadrature(lin, Road(), 20.0)
    for k, val in table.values["weak"][20.0].items():
        assert val == pytest.approx(want[k], rel=1e-5)
    assert fixed["weak"][20.0].iterations >= 1


def test_flow_rms_against_h2(car):
    """The quadrature of the flow FRF against the two-track spectral matrix, vs
    an independent H2 route: the LTI flows driven through the rational road
    filters, band-limited Gramian (the road fit is good to ~1 %)."""
    road, speed = Road(), 20.0
    orifices = _orifices(car)
    linear = _with_valves(car, {p: Valve(e.resistance) for p, e in orifices.items()})
    model = NonlinearModel(linear)
    n = model.nstates
    _, a, b = model.rhs(0.0, np.zeros(n), np.zeros(4), jac=True)
    _, c, d = model.valve_flows(np.zeros(n), np.zeros(4), jac=True)
    assert np.all(d == 0)
    names = [f"q{i}" for i in range(c.shape[0])]
    sys = control.ss(a, b, c, d, inputs=list(hisride.nonlinear.ROAD_INPUTS), outputs=names,
                     name="flows")
    rb = road_block(road, car.body.track_width, speed)
    ride = control.interconnect([rb, sys], inplist=["w_in", "w_anti"], outlist=names,
                                inputs=["w_in", "w_anti"], outputs=names)
    h2 = rms_h2(ride, (0.0, 20.0))
    quad = flow_rms(car, road, speed)
    for k, (_, paths, _, _) in enumerate(model.resistors):
        for p in paths:
            assert quad[p] == pytest.approx(h2[f"q{k}"], rel=0.02)


def test_quadrature_and_h2_tables_agree(car):
    kw = dict(band_hz=(0.0, 20.0))
    quad, _ = equivalent_rms_table({"his": car}, Road(), [10.0, 30.0], **kw)
    h2, _ = equivalent_rms_table({"his": car}, Road(), [10.0, 30.0], via="h2", **kw)
    for s in (10.0, 30.0):
        for k, val in quad.values["his"][s].items():
            assert h2.values["his"][s][k] == pytest.approx(val, rel=0.02), (s, k)
    assert quad.method == "equivalent-linear"


def test_refusals(car):
    with pytest.raises(ParameterError, match="tol"):
        equivalent_linear(car, Road(), 20.0, tol=0.0)
    with pytest.raises(ParameterError, match="band_hz"):
        equivalent_linear(car, Road(), 20.0, band_hz=(0.0, math.inf))
    with pytest.raises(ParameterError, match="via"):
        equivalent_rms_table({"his": car}, Road(), [20.0], via="exact")
    with pytest.raises(ModelError, match="did not converge"):
        equivalent_linear(car, Road.iso8608("E"), 30.0, max_iter=2)
