"""The nonlinear model (issue 15): consistency with the LTI model, Jacobian, energy."""
import math
import os

import numpy as np
import pytest

import hisride
from hisride.nonlinear import (Bump, NonlinearModel, SineInput, example_car, random_road,
                               simulate)
from hisride.params import OrificeValve
from hisride.statespace import assemble

SLOW = os.environ.get("HISRIDE_SLOW") == "1"


@pytest.fixture(scope="module")
def linear_model(car):
    return NonlinearModel(car)


@pytest.fixture(scope="module")
def nl_car():
    return example_car()


@pytest.fixture(scope="module")
def nl_model(nl_car):
    return NonlinearModel(nl_car)


def _lti(model):
    b, s, o = model.order
    return assemble(model.vehicle, b, s, orders=o)


def test_all_linear_rhs_is_the_lti_a_x_plus_b_u(linear_model):
    lin = _lti(linear_model)
    assert linear_model.linear
    assert linear_model.state_labels == lin.state_labels
    assert linear_model.input_labels == lin.input_labels
    a, b = np.asarray(lin.A), np.asarray(lin.B)
    rng = np.random.default_rng(15)
    for _ in range(20):
        x = rng.standard_normal(a.shape[0]) * 10.0 ** rng.uniform(-4, 0)
        u = rng.standard_normal(4) * 10.0 ** rng.uniform(-4, -1)
        f, jx, ju = linear_model.rhs(0.0, x, u, jac=True)
        ref = a @ x + b @ u
        scale = np.abs(a) @ np.abs(x) + np.abs(b) @ np.abs(u)
        assert np.all(np.abs(f - ref) <= 1e-13 * scale + 1e-300)
        assert np.allclose(jx, a, rtol=0, atol=1e-13 * np.abs(a).max())
        assert np.allclose(ju, b, rtol=0, atol=1e-13 * np.abs(b).max())


def test_the_example_car_linearises_to_the_canonical_car(car, nl_car, nl_model):
    assert not nl_model.linear
    assert all(isinstance(e, OrificeValve) for c in nl_car.hydraulics.circuits
               for e in (c.elements[0], c.elements[2].elements[0], c.elements[4]))
    lin, ref = _lti(nl_model), assemble(car, *NonlinearModel(car).order[:2],
                                        orders=NonlinearModel(car).order[2])
    assert np.allclose(np.asarray(lin.A), np.asarray(ref.A), rtol=1e-12, atol=0)
    # the nonlinear model's Jacobian at rest is the LTI model of the linearised car
    j0, ju0 = nl_model.rhs(0.0, np.zeros(nl_model.nstates), np.zeros(4), jac=True)[1:]
    a = np.asarray(lin.A)
    assert np.allclose(j0, a, rtol=0, atol=1e-11 * np.abs(a).max())
    assert np.allclose(ju0, np.asarray(lin.B), rtol=0, atol=1e-11 * np.abs(lin.B).max())


def test_analytic_jacobian_matches_finite_differences(nl_model):
    rng = np.random.default_rng(3)
    n = nl_model.nstates
    for amp in (1e-3, 1e-1):
        x = rng.standard_normal(n) * amp
        x[:nl_model.nm] *= 0.3       # strokes inside the chambers (the model refuses beyond)
        u = rng.standard_normal(4) * 1e-2
        f, jx, ju = nl_model.rhs(0.0, x, u, jac=True)
        fd = np.zeros_like(jx)
        for i in range(n):
            h = 1e-6 * max(1.0, abs(x[i]))
            d = np.zeros(n)
            d[i] = h
            fd[:, i] = (nl_model.rhs(0.0, x + d, u) - nl_model.rhs(0.0, x - d, u)) / (2 * h)
        fu = np.zeros_like(ju)
        for i in range(4):
            d = np.zeros(4)
            d[i] = 1e-7
            fu[:, i] = (nl_model.rhs(0.0, x, u + d) - nl_model.rhs(0.0, x, u - d)) / 2e-7
        # entrywise against the size of each row (FD noise ~ 1e-9 of it)
        row = np.abs(jx).max(axis=1, keepdims=True)
        assert np.all(np.abs(fd - jx) <= 1e-6 * row)
        assert np.all(np.abs(fu - ju) <= 1e-6 * np.maximum(np.abs(ju).max(axis=1, keepdims=True), 1e-30))


def _dwell_fit(model, f_hz, amplitude, tracks, periods=1):
    """Steady sine dwell: start from the linear periodic solution, fit the last period."""
    lin = _lti(model)
    a, b = np.asarray(lin.A), np.asarray(lin.B)
    w = 2 * np.pi * f_hz
    tr = np.asarray(tracks, dtype=float)
    # u = Im(U e^{jwt}): xi = A tr sin, xidot = A tr w cos
    uc = np.concatenate([amplitude * tr, 1j * w * amplitude * tr])
    xc = np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b @ uc)
    x0 = xc.imag
    dur = periods / f_hz
    res = simulate(model, SineInput(amplitude, f_hz, tracks), dur, fs=100 * f_hz, x0=x0,
                   rtol=1e-6, atol=1e-6 * amplitude)
    keep = res.t >= dur - 1 / f_hz - 1e-12
    t = res.t[keep]
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
    out = {}
    c, d = np.asarray(lin.C), np.asarray(lin.D)
    for name in ("bounce_acc", "roll_acc", "deflection_left", "tyre_force_left"):
        i = lin.output_labels.index(name)
        ref = c[i] @ xc + d[i] @ uc            # complex amplitude of Im(. e^{jwt})
        coef = np.linalg.lstsq(basis, res.outputs[name][keep], rcond=None)[0]
        got = coef[0] + 1j * coef[1]           # Im(G e^{jwt}) = Re G sin + Im G cos
        out[name] = (got, ref)
    return out


@pytest.mark.parametrize("f_hz", [1.0, 2.0, 5.0, 9.0])
def test_small_amplitude_sine_dwell_reproduces_the_linear_frf(nl_model, f_hz):
    # 2 um, left wheel only (bounce and roll both excited)
    fits = _dwell_fit(nl_model, f_hz, 2e-6, (1.0, 0.0))
    for name, (got, ref) in fits.items():
        assert abs(abs(got) / abs(ref) - 1) < 5e-3, (name, abs(got) / abs(ref))
        assert abs(np.degrees(np.angle(got / ref))) < 0.5, name


def test_frf_reference_is_hisride_frf(car, nl_model):
    """The LTI reference of the dwell is the canonical car's (hisride.frf) response."""
    lin = _lti(nl_model)
    f = np.array([1.0, 2.0, 5.0, 9.0])
    g = hisride.statespace.freqresp(lin, 2 * np.pi * f)
    ref = hisride.statespace.freqresp(assemble(car, *NonlinearModel(car).order[:2],
                                               orders=NonlinearModel(car).order[2]), 2 * np.pi * f)
    assert np.allclose(g, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_large_amplitude_is_not_linear(nl_model):
    """The orifices stiffen the response at large amplitude: the check has teeth."""
    fits = _dwell_fit(nl_model, 5.0, 1e-3, (1.0, 0.0))
    got, ref = fits["deflection_left"]
    assert abs(abs(got) / abs(ref) - 1) > 5e-3


def test_energy_balance_over_a_bump_record(nl_model):
    road = Bump(0.05, 0.3, 10.0, start=0.005, tracks=(1.0, 0.4))
    res = simulate(nl_model, road, 0.04, fs=1000, energy=True, rtol=1e-8, atol=1e-12)
    assert res.work_in[-1] > 0
    assert res.energy_residual() < 1e-6, res.energy_residual()
    # it dissipates, and valves are nonlinear at this amplitude
    assert res.dissipated[-1] > 0


def test_pothole_under_both_wheels_and_the_nlsys(nl_model):
    import control
    road = Bump(-0.03, 0.4, 15.0, start=0.0)
    res = simulate(nl_model, road, 0.04, fs=1000)
    sys = nl_model.nlsys()
    assert sys.state_labels == nl_model.state_labels
    assert sys.input_labels == ["xi_l", "xi_r", "xidot_l", "xidot_r"]
    # the nlsys updfcn is the model's rhs
    x = res.x[:, 30]
    u = res.u[:, 30]
    assert np.array_equal(sys._rhs(res.t[30], x, u), nl_model.rhs(0.0, x, u))
    # control.input_output_response on the nlsys agrees with the fast path (short record)
    t = res.t[:31]
    resp = control.input_output_response(sys, t, res.u[:, :31], X0=np.zeros(sys.nstates),
                                         solve_ivp_method="Radau",
                                         solve_ivp_kwargs={"rtol": 1e-8, "atol": 1e-12})
    i = sys.output_labels.index("deflection_left")
    ref = res.outputs["deflection_left"][:31]
    assert np.allclose(resp.outputs[i], ref, atol=1e-3 * np.abs(ref).max())


def test_random_road_is_the_seeded_synthesis(car):
    road = random_road(car, hisride.Road.iso8608("C"), 20.0, 2.0, np.random.default_rng(1))
    from hisride.road import profiles
    t, xi, xidot = profiles(hisride.Road.iso8608("C"), car.body.track_width, 20.0, 2.0, 1000.0,
                            np.random.default_rng(1), 20.0)
    u = road.many(t)
    assert np.allclose(u[:2], xi, atol=1e-15)
    assert np.allclose(u[2:], xidot, rtol=0, atol=2e-3 * np.abs(xidot).max())


@pytest.mark.slow
def test_random_road_record_energy_and_small_amplitude(nl_model):
    """A seeded class-A road record: energy balance over the record."""
    dur = 1.0 if SLOW else 0.03
    road = random_road(nl_model.vehicle, hisride.Road.iso8608("A"), 20.0, dur,
                       np.random.default_rng(2))
    res = simulate(nl_model, road, dur, fs=1000, energy=True, rtol=1e-9, atol=1e-13)
    assert res.energy_residual() < 1e-6


def test_bad_inputs_are_parameter_errors(nl_model):
    with pytest.raises(hisride.ParameterError):
        simulate(nl_model, "road", 1.0)
    with pytest.raises(hisride.ParameterError):
        Bump(0.05, 0.0, 10.0)
    with pytest.raises(hisride.ParameterError):
        SineInput(1e-3, -1.0)
    with pytest.raises(hisride.ParameterError):
        NonlinearModel(hisride.typical().conventional(3e4, 2e3))
    assert math.isfinite(nl_model.power(np.zeros(nl_model.nstates), np.zeros(4))[2])
