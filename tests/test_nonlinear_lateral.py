"""The lateral nonlinear half-car (issue 15, item 2): ``NonlinearModel(v,
lateral=True)``, the lateral acceleration a_y as a fifth input on the body-load
mechanics of :mod:`hisride.car.loads`, :class:`LateralStep` through
``simulate(..., lateral=...)``; against the linear handling model
(:mod:`hisride.handling.roll`), Radau and the energy balance."""
from dataclasses import replace

import control
import numpy as np
import pytest

import hisride
from hisride.car.loads import GRAVITY, body_loads
from hisride.car.params import Car, from_vehicle
from hisride.car.statespace import Names
from hisride.car.statespace import mechanical_block as corner_block
from hisride.errors import ParameterError
from hisride.handling.roll import roll_lti, roll_response
from hisride.nonlinear import NonlinearModel, SineInput, example_car, fast, simulate
from hisride.nonlinear.inputs import LateralStep
from hisride.nonlinear.model import ROAD_INPUTS
from hisride.params import OrificeValve, Valve
from hisride.statespace import _blocks

THETA = 3          # state index of theta (the mechanical states start with y_wl, y_wr, y, theta)


def _orifice_only(v):
    """``v`` with its circuits' valves orifices (R_0 the linear resistance, K =
    1e12 Pa s^2/m^6), the accumulators and chambers left linear."""
    def element(e):
        if isinstance(e, Valve) and not isinstance(e, OrificeValve):
            return OrificeValve(laminar_resistance=e.resistance, coefficient=1e12)
        return e
    return replace(v, name="orifice-only", hydraulics=v.hydraulics.map_elements(element))


@pytest.fixture(scope="module")
def models():
    out = {"linear": NonlinearModel(hisride.typical(), lateral=True),
           "orifice": NonlinearModel(_orifice_only(hisride.typical()), lateral=True),
           "example": NonlinearModel(example_car(), lateral=True)}
    fast.warm_up(fast.compile_model(out["orifice"]))   # numba (cached on disk) once
    return out


def _static(model, a_y):
    """The equilibrium f(x, u) = 0 under a steady a_y [m/s^2] (Newton, analytic Jacobian)."""
    u = np.array([0.0, 0.0, 0.0, 0.0, a_y])
    x = np.zeros(model.nstates)
    for _ in range(50):
        f, jx, _ = model.rhs(0.0, x, u, jac=True)
        step = np.linalg.solve(jx, -f)
        x += step
        if np.max(np.abs(step)) <= 1e-14 * max(1.0, np.max(np.abs(x))):
            break
    return x


# ------------------------------------------------------------- the model
def test_linear_lateral_model_is_the_body_load_lti(models):
    """With every element linear, f(x, u) = A x + B u of the body-load mechanics
    (hisride.car.loads, acceleration form) interconnected with the LTI network."""
    model = models["linear"]
    assert model.linear and model.input_labels == list(ROAD_INPUTS) + ["a_y"]
    assert model.ninputs == 5 and model.mech_outputs[-1] == "load_transfer_axle"
    v = model.vehicle
    full = from_vehicle(v)
    car = Car("layout", full.body, full.corners)
    names = Names(("y_wl", "y_wr", "y", "theta"), ("ydot_wl", "ydot_wr", "ydot", "thetadot"),
                  ("l", "r"), ("left", "right"), ("ydot_bl", "ydot_br"),
                  ("bounce_acc", "roll_acc"))
    mech = corner_block(car, "mech", names, loads=body_loads(car))
    b, s, o = model.order
    his = _blocks(v, b, s, o)[1]
    inputs = list(ROAD_INPUTS) + ["a_y"]
    lin = control.interconnect([mech, his], inplist=inputs, outlist=["theta"], inputs=inputs,
                               outputs=["theta"], check_unused=False)
    a, bb = np.asarray(lin.A), np.asarray(lin.B)
    assert a.shape == (model.nstates, model.nstates)
    rng = np.random.default_rng(3)
    fm = fast.compile_model(model)
    for _ in range(3):
        x = rng.standard_normal(model.nstates) * 1e-3
        u = np.array([1e-3, -2e-3, 0.1, 0.05, 0.0]) + np.array([0, 0, 0, 0, 3.0]) * rng.random()
        ref = a @ x + bb @ u
        tol = 1e-12 * (np.abs(a) @ np.abs(x) + np.abs(bb) @ np.abs(u)).max()
        assert np.allclose(model.rhs(0.0, x, u), ref, rtol=0, atol=tol)
        assert np.allclose(fm.rhs(x, u), ref, rtol=0, atol=tol)
    _, jx, ju = model.rhs(0.0, x, u, jac=True)
    assert np.allclose(jx, a, rtol=0, atol=1e-12 * np.abs(a).max())
    assert np.allclose(ju, bb, rtol=0, atol=1e-12 * np.abs(bb).max())


def test_the_network_is_the_ride_models(models):
    """Only the mechanics change: the hydraulic rows of f are those of the ride
    model at the same state and road (a_y reaches them through the struts)."""
    lat = models["example"]
    ride = NonlinearModel(lat.vehicle)
    assert lat.state_labels == ride.state_labels and np.array_equal(lat.units, ride.units)
    x = np.random.default_rng(4).standard_normal(lat.nstates) * 1e-3
    u = np.array([1e-3, -2e-3, 0.1, 0.05])
    f_lat = lat.rhs(0.0, x, np.append(u, 2.0))
    f_ride = ride.rhs(0.0, x, u)
    nm = lat.nm
    assert np.allclose(f_lat[nm:], f_ride[nm:], rtol=1e-12, atol=1e-12 * np.abs(f_ride).max())
    assert not np.allclose(f_lat[:nm], f_ride[:nm])


@pytest.mark.parametrize("name", ["linear", "example"])
def test_kernels_equal_the_lateral_model(models, name):
    model = models[name]
    fm = fast.compile_model(model)
    rng = np.random.default_rng(5)
    for _ in range(4):
        x = rng.standard_normal(model.nstates) * 10.0 ** rng.uniform(-4, -2)
        u = np.append(rng.standard_normal(4) * 1e-3, rng.uniform(-5, 5))
        f = model.rhs(0.0, x, u)
        assert np.allclose(fm.rhs(x, u), f, rtol=1e-11, atol=1e-11 * np.abs(f).max())
        j = model.jacobian(0.0, x, u)
        assert np.allclose(fm.jacobian(x, u), j, rtol=1e-10, atol=1e-11 * np.abs(j).max())
        p = np.array(model.power(x, u))
        assert np.allclose(fm.power(x[:, None], u[:, None])[:, 0], p, rtol=1e-10,
                           atol=1e-12 * np.abs(p).max())
        y = model.outputs(x, u)
        assert np.allclose(fm.outputs(x[:, None], u[:, None])[:, 0], y, rtol=1e-10,
                           atol=1e-12 * np.abs(y).max())
        assert np.allclose(model.outputs(x[:, None], u[:, None])[:, 0], y, rtol=1e-12,
                           atol=1e-14 * np.abs(y).max())
    # df/du's a_y column by central differences
    _, _, ju = model.rhs(0.0, x, u, jac=True)
    d = np.zeros(5)
    d[4] = 1e-3
    fd = (model.rhs(0.0, x, u + d) - model.rhs(0.0, x, u - d)) / 2e-3
    assert np.allclose(ju[:, 4], fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())


# ------------------------------------------------- roll against the linear reference
def test_small_step_roll_is_the_linear_handling_models(models):
    """0.05 g through the fast path on the linear car: the roll angle of
    hisride.handling.roll_response (the graph LTI model with the body loads) to
    1 % of its peak (measured 5e-6), the steady roll of roll_lti's DC gain and
    of static_response to 0.5 % (the model's equilibrium: 1e-10)."""
    model = models["linear"]
    ay_g = 0.05
    res = simulate(model, None, 3.0, lateral=LateralStep(ay_g * GRAVITY))
    ref = roll_response(model.vehicle, "step", ay_g, duration_s=3.0, dt_s=1e-3)
    theta = np.degrees(res.outputs["theta"])
    assert theta.shape == ref.theta_deg.shape
    assert np.max(np.abs(theta - ref.theta_deg)) <= 0.01 * ref.peak_deg
    assert abs(np.max(np.abs(theta)) / ref.peak_deg - 1) < 0.01
    steady = np.degrees(_static(model, ay_g * GRAVITY)[THETA])
    assert steady == pytest.approx(ref.steady_deg, rel=5e-3)
    dc = float(np.real(np.ravel(control.dcgain(roll_lti(model.vehicle)))[0]))
    assert steady == pytest.approx(np.degrees(dc) * ay_g * GRAVITY, rel=5e-3)
    # the lateral load transfer output: statics, m_s (h a_y + g h_r theta) + sum m_u h_u a_y over T
    lt = res.outputs["load_transfer_axle"]
    assert np.all(np.isfinite(lt)) and lt[-1] > 0


def test_orifice_car_rolls_as_far_as_the_linear_one_but_not_as_fast(models):
    """0.3 g: orifices carry no static flow, so the static roll is the linear
    car's (springs, chambers, gas); the transient differs (the orifices' K Q|Q|
    damps the roll overshoot harder)."""
    lin, ori = models["linear"], models["orifice"]
    ay = 0.3 * GRAVITY
    s_lin = np.degrees(_static(lin, ay)[THETA])
    s_ori = np.degrees(_static(ori, ay)[THETA])
    assert s_ori == pytest.approx(s_lin, rel=1e-9)
    step = LateralStep(ay, start=0.05)
    r_lin = simulate(lin, None, 8.0, fs=200, lateral=step)
    r_ori = simulate(ori, None, 8.0, fs=200, lateral=step)
    th_lin, th_ori = (np.degrees(r.outputs["theta"]) for r in (r_lin, r_ori))
    # settled (the roll mode of the linear car decays as exp(-1.3 t))
    assert th_lin[-1] == pytest.approx(s_lin, rel=2e-4)
    assert th_ori[-1] == pytest.approx(s_lin, rel=2e-4)
    peak_lin, peak_ori = np.max(th_lin), np.max(th_ori)
    assert peak_ori < 0.95 * peak_lin and peak_ori > s_lin
    # the full example car (gas law, stroke chambers) settles at its own equilibrium
    ex = models["example"]
    s_ex = np.degrees(_static(ex, ay)[THETA])
    assert s_ex == pytest.approx(s_lin, rel=0.02)


# ---------------------------------------------------------- fast vs Radau
def test_fast_path_agrees_with_radau_on_a_lateral_step(models):
    """A 0.3 g step at t = 0.02 s (a breakpoint) on the orifice car, with a
    small sine road: roll angle and rate, strut deflections within 1e-3 of
    their peaks (Radau at rtol 1e-7)."""
    model = models["orifice"]
    step = LateralStep(0.3 * GRAVITY, start=0.02)
    road = SineInput(2e-3, 3.0, tracks=(1.0, -0.5))
    got = simulate(model, road, 0.15, lateral=step)
    ref = simulate(model, road, 0.15, lateral=step, method="Radau", rtol=1e-7, atol=1e-10)
    assert got.u.shape == (5, got.t.size) and np.array_equal(got.u, ref.u)
    assert got.u[4, 0] == 0.0 and got.u[4, -1] == pytest.approx(0.3 * GRAVITY)
    for k in ("theta", "thetadot", "deflection_left", "deflection_right"):
        a, b = got.outputs[k], ref.outputs[k]
        assert np.max(np.abs(a - b)) <= 1e-3 * np.max(np.abs(b)), k
    # a ramp through the same paths
    ramp = LateralStep(0.3 * GRAVITY, start=0.01, rise=0.05)
    got = simulate(model, None, 0.1, lateral=ramp)
    ref = simulate(model, None, 0.1, lateral=ramp, method="Radau", rtol=1e-7, atol=1e-10)
    assert np.max(np.abs(got.outputs["theta"] - ref.outputs["theta"])) <= \
        1e-3 * np.max(np.abs(ref.outputs["theta"]))


# ---------------------------------------------------------------- energy
def test_energy_balance_counts_the_lateral_work(models):
    """The work of a_y's inertial load (a_y Q . Ydot) is the input on a flat
    road: the balance W_in - W_diss = Delta E closes to the integration error
    (below 1e-6 at rtol 1e-8, 1e-4 at the default step), with the roll's
    m_s h_r^2 inertia and gravity's -m_s g h_r stiffness in E."""
    model = models["example"]
    step = LateralStep(0.3 * GRAVITY, start=0.005, rise=0.01)
    res = simulate(model, None, 0.1, energy=True, rtol=1e-8, atol=1e-12, lateral=step)
    assert res.work_in[-1] > 0 and res.dissipated[-1] > 0
    assert res.energy_residual() < 1e-6, res.energy_residual()
    default = simulate(model, None, 0.1, energy=True, lateral=step)
    assert default.energy_residual() < 1e-4, default.energy_residual()
    # the stored energy is the model's, the road gives no work
    ref = [model.power(res.x[:, i], res.u[:, i])[2] for i in range(0, res.t.size, 9)]
    assert np.allclose(res.stored[::9], ref, rtol=1e-10, atol=1e-12 * max(map(abs, ref)))
    p_in = [model.power(res.x[:, i], np.append(res.u[:4, i], 0.0))[0] for i in range(5, 100, 9)]
    assert np.allclose(p_in, 0.0, atol=1e-12)
    # with a road too
    both = simulate(model, SineInput(2e-3, 4.0, tracks=(1.0, -1.0)), 0.1, energy=True,
                    rtol=1e-8, atol=1e-12, lateral=step)
    assert both.energy_residual() < 1e-6, both.energy_residual()


# --------------------------------------------------------------- refusals
def test_refusals(models):
    v = hisride.typical()
    with pytest.raises(ParameterError) as err:
        NonlinearModel(replace(v, body=replace(v.body, cg_height=None)), lateral=True)
    assert err.value.field == "body.cg_height"
    with pytest.raises(ParameterError) as err:
        NonlinearModel(replace(v, right=replace(v.right, roll_centre_height=None)),
                       lateral=True)
    assert err.value.field == "right.roll_centre_height"
    with pytest.raises(ParameterError, match="lateral"):
        NonlinearModel(v, lateral="yes")
    # a car without them still makes a ride model
    assert NonlinearModel(replace(v, body=replace(v.body, cg_height=None))).ninputs == 4
    lat = models["linear"]
    ride = NonlinearModel(v)
    step = LateralStep(1.0)
    with pytest.raises(ParameterError, match="lateral model"):
        simulate(ride, SineInput(1e-3, 2.0), 0.01, lateral=step)
    with pytest.raises(ParameterError, match="road"):
        simulate(ride, None, 0.01)
    with pytest.raises(ParameterError, match="lateral"):
        simulate(lat, None, 0.01, lateral=1.0)
    with pytest.raises(ParameterError, match="u"):
        lat.rhs(0.0, np.zeros(lat.nstates), np.zeros(4))
    with pytest.raises(ParameterError, match="u"):
        ride.power(np.zeros(ride.nstates), np.zeros(5))
    fm = fast.compile_model(lat)
    with pytest.raises(ParameterError):
        fm.rhs(np.zeros(lat.nstates), np.zeros(4))
    with pytest.raises(ParameterError):
        fast.integrate(fm, np.zeros(lat.nstates), np.array([1e-3]), np.zeros(4),
                       np.zeros((4, 1)), np.zeros((4, 1)), np.array([0, 1]), 2)
    for kwargs in ({"a_y": float("nan")}, {"a_y": 1.0, "rise": -0.1},
                   {"a_y": 1.0, "start": "0"}):
        with pytest.raises(ParameterError):
            LateralStep(**kwargs)


def test_lateral_step_values_and_breakpoints():
    s = LateralStep(2.0, start=0.1)
    assert s.breakpoints == (0.1,)
    assert s(0.0) == 0.0 and s(0.1) == 2.0 and s(0.1, left=True) == 0.0 and s(0.2) == 2.0
    assert np.array_equal(s.many([0.0, 0.1, 0.2]), [0.0, 2.0, 2.0])
    r = LateralStep(-3.0, start=0.1, rise=0.2)
    assert r.breakpoints == (0.1, pytest.approx(0.3))
    assert r(0.2) == pytest.approx(-1.5) and r(1.0) == -3.0 and r(0.0) == 0.0
    assert np.allclose(r.many([0.0, 0.2, 1.0]), [0.0, -1.5, -3.0])
