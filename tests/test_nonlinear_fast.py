"""The compiled nonlinear model and its fixed-step SDIRK integrator (issue 15's
fast path, :mod:`hisride.nonlinear.fast`): the kernels against the model, the
integrator against Radau, the linear FRF and the energy balance."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import hisride
from hisride.errors import ModelError, ParameterError
from hisride.nonlinear import (Bump, NonlinearModel, SineInput, example_car, random_road,
                               simulate)
from hisride.nonlinear import fast
from hisride.nonlinear.simulate import _step_grid
from hisride.params import Accumulator, Branch, OrificeValve, Valve
from hisride.statespace import assemble

MAIN = ("bounce_acc", "roll_acc", "deflection_left", "deflection_right", "tyre_force_left",
        "tyre_force_right")


# ------------------------------------------------------------------ cars
def _precharged(v):
    """``v`` with precharged accumulators (the gas law), valves and chambers linear."""
    def element(e):
        if isinstance(e, Branch) and not e.accumulator.is_precharged:
            a = e.accumulator
            p0 = 0.6 * a.pressure
            v0 = a.gas_volume * (a.pressure / p0) ** (1 / a.polytropic_index)
            return Branch(Accumulator(None, a.pressure, a.polytropic_index, p0, v0), e.elements)
        return e
    return replace(v, name="gas-only", hydraulics=v.hydraulics.map_elements(element))


def _stroke(v):
    """``v`` with both cylinders' chambers stroke-dependent, all else linear."""
    h = v.hydraulics
    h = replace(h, cylinder_left=replace(h.cylinder_left, stroke_dependent=True),
                cylinder_right=replace(h.cylinder_right, stroke_dependent=True))
    return replace(v, name="stroke-only", hydraulics=h)


def _junction(v):
    """Orifice cylinder valves, a linear valve on both sides of the accumulator's
    branch (a junction node without capacitance: an algebraic pressure) and the
    left chambers stroke-dependent."""
    def circuit(c):
        el = list(c.elements)
        el[0] = OrificeValve(laminar_resistance=el[0].resistance, coefficient=1e12)
        el[-1] = OrificeValve(laminar_resistance=el[-1].resistance, coefficient=1e12)
        el[2:3] = [Valve(5e7), el[2], Valve(4e7)]
        return replace(c, elements=tuple(el))
    h = v.hydraulics
    h = replace(h, circuits=tuple(circuit(c) for c in h.circuits),
                cylinder_left=replace(h.cylinder_left, stroke_dependent=True))
    return replace(v, name="junction", hydraulics=h)


CARS = {"linear": hisride.typical, "orifice": example_car,
        "gas": lambda: _precharged(hisride.typical()),
        "stroke": lambda: _stroke(hisride.typical()),
        "junction": lambda: _junction(hisride.typical()),
        # gas behind a capacitance-free junction: the gas node must not be renumbered twice
        "junction_gas": lambda: _precharged(_junction(hisride.typical()))}


@pytest.fixture(scope="module")
def models():
    return {}


def _model(models, name):
    if name not in models:
        models[name] = NonlinearModel(CARS[name]())
    return models[name]


@pytest.fixture(scope="module")
def nl_model(models):
    m = _model(models, "orifice")
    fast.warm_up(fast.compile_model(m))   # numba's compilation (cached on disk) once
    return m


def _states(model, rng, count):
    """Random states and inputs (strut travel within the chambers)."""
    for _ in range(count):
        x = rng.standard_normal(model.nstates) * 10.0 ** rng.uniform(-4, -2)
        u = rng.standard_normal(4) * 10.0 ** rng.uniform(-4, -2)
        yield x, u


# ------------------------------------------------------------- the kernels
@pytest.mark.parametrize("car", list(CARS))
def test_kernels_equal_the_model(models, nl_model, car):
    model = _model(models, car)
    fm = fast.compile_model(model)
    assert fast.compile_model(model) is fm
    rng = np.random.default_rng(15)
    xs, us = [], []
    for x, u in _states(model, rng, 25):
        f, jx, ju = model.rhs(0.0, x, u, jac=True)
        # against the size of each row's terms (the pressures differ by cancellation)
        scale = np.abs(jx) @ np.abs(x) + np.abs(ju) @ np.abs(u)
        assert np.all(np.abs(fm.rhs(x, u) - f) <= 1e-12 * scale), car
        row = np.abs(jx).max(axis=1, keepdims=True)
        assert np.all(np.abs(fm.jacobian(x, u) - jx) <= 1e-12 * row), car
        xs.append(x)
        us.append(u)
    x, u = np.column_stack(xs), np.column_stack(us)
    ref = np.column_stack([model.outputs(x[:, i], u[:, i]) for i in range(x.shape[1])])
    assert np.allclose(fm.outputs(x, u), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    ref = np.array([model.power(x[:, i], u[:, i]) for i in range(x.shape[1])]).T
    got = fm.power(x, u)
    assert np.allclose(got, ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max(axis=1, keepdims=True))


def test_linear_car_kernel_is_the_lti_model(models, nl_model):
    model = _model(models, "linear")
    b, s, o = model.order
    lin = assemble(model.vehicle, b, s, orders=o)
    a, bb = np.asarray(lin.A), np.asarray(lin.B)
    fm = fast.compile_model(model)
    x = np.random.default_rng(2).standard_normal(model.nstates) * 1e-3
    u = np.array([1e-3, -2e-3, 0.1, 0.05])
    assert np.allclose(fm.rhs(x, u), a @ x + bb @ u, rtol=0,
                       atol=1e-13 * (np.abs(a) @ np.abs(x) + np.abs(bb) @ np.abs(u)).max())
    assert np.allclose(fm.jacobian(x, u), a, rtol=0, atol=1e-13 * np.abs(a).max())


def test_states_outside_the_model_are_model_errors(nl_model):
    fm = fast.compile_model(nl_model)
    x = np.zeros(nl_model.nstates)
    x[nl_model.state_labels.index("mech_y_wl")] = 0.3   # left strut 0.3 m into its stroke
    assert fm.limits(x, np.zeros(4))["chamber_fraction"] < 0
    with pytest.raises(ModelError):
        fm.rhs(x, np.zeros(4))
    with pytest.raises(ModelError):
        fm.jacobian(x, np.zeros(4))
    with pytest.raises(ModelError):
        fm.outputs(x[:, None], np.zeros((4, 1)))
    with pytest.raises(ParameterError):
        fm.rhs(x[:-1], np.zeros(4))


# ------------------------------------------------------------------ the grid
def test_step_grid_has_a_boundary_on_every_breakpoint():
    t_out = np.arange(11) / 100.0
    tg, hs, out_at, brk, m, h = _step_grid(t_out, 100.0, 2.6e-3, (0.0123, 0.05, 0.5, -1.0))
    assert m == 4 and h == 2.5e-3
    assert np.all(hs > 0) and np.allclose(np.diff(tg), hs, rtol=0, atol=1e-15)
    assert np.isclose(tg[brk], [0.0123, 0.05], rtol=0, atol=1e-12).all()   # 0.05 was on the grid
    assert np.array_equal(tg[out_at >= 0], t_out) and np.array_equal(out_at[out_at >= 0],
                                                                      np.arange(11))
    # the regular steps are bit-equal (the integrator keeps its matrix while h is)
    assert np.unique(hs).size == 3


# ------------------------------------------------------------- vs Radau
def _radau(fm, road, duration, rtol=1e-7, fs=1000.0):
    """Radau (scipy, error-controlled) on the compiled right-hand side and
    Jacobian (equal to the model's, above), stopping at the breakpoints."""
    t_out = np.arange(int(round(duration * fs)) + 1) / fs
    cuts = [0.0] + [b for b in road.breakpoints if 0 < b < duration] + [duration]
    x0 = np.zeros(fm.nstates)
    xs = [x0[:, None]]
    for a, b in zip(cuts[:-1], cuts[1:]):
        inside = t_out[(t_out > a + 1e-12) & (t_out < b - 1e-12)]
        on_grid = np.isclose(t_out, b, rtol=0, atol=1e-12).any()
        sol = solve_ivp(lambda t, x: fm.rhs(x, road(t)), (a, b), x0, method="Radau",
                        jac=lambda t, x: fm.jacobian(x, road(t)), rtol=rtol, atol=rtol * 1e-3,
                        t_eval=np.append(inside, b))
        assert sol.success
        x0 = sol.y[:, -1]
        xs.append(sol.y if on_grid else sol.y[:, :-1])
    x = np.hstack(xs)
    assert x.shape[1] == t_out.size
    return t_out, x


_REFS = {}


def _case(nl_model, name):
    if name not in _REFS:
        if name == "bump":     # starts off the grid, one wheel more than the other
            road, dur = Bump(0.03, 0.5, 10.0, start=0.0123, tracks=(1.0, 0.3)), 0.1
        else:                  # a rough road (ISO 8608 class C) at 20 m/s
            road, dur = random_road(nl_model.vehicle, hisride.Road.iso8608("C"), 20.0, 0.2,
                                    np.random.default_rng(5)), 0.2
        fm = fast.compile_model(nl_model)
        t, x = _radau(fm, road, dur)
        y = fm.outputs(x, road.many(t))
        _REFS[name] = road, dur, {k: y[nl_model.mech_outputs.index(k)] for k in MAIN}
    return _REFS[name]


def _rel(got, ref, band=False):
    """RMS(got - ref) / RMS(ref); with ``band`` of the 0-20 Hz content (the ride
    band, over which the model's pipe order is fitted), from Hann-windowed
    spectra (the window keeps the 220-250 Hz content out of the band)."""
    if band:
        win = np.hanning(ref.size)
        keep = np.fft.rfftfreq(ref.size, 1e-3) <= 20.0
        d, r = (np.abs(np.fft.rfft(win * z))[keep] for z in (got - ref, ref))
        return math.sqrt(np.sum(d ** 2) / np.sum(r ** 2))
    return math.sqrt(np.mean((got - ref) ** 2) / np.mean(ref ** 2))


@pytest.mark.parametrize("case", ["bump", "road"])
def test_fast_path_agrees_with_radau_and_converges_at_order_two(nl_model, case):
    """At the default step (1 ms) the strut deflections and tyre forces are
    within 1e-3 of Radau (RMS difference over RMS; measured <= 5e-4); the
    accelerations carry the pipe modes at 220-250 Hz (damping ratios
    0.003-0.05), which a 1 ms step shifts by ~8 % in frequency: their
    broadband difference is up to ~25 % for the bounce acceleration, while in
    the ride band (0-20 Hz) every output is within 2e-3 (measured <= 4e-4).
    Halving the step divides every difference by ~4 (order 2)."""
    road, dur, ref = _case(nl_model, case)
    res = simulate(nl_model, road, dur)
    assert res.info["method"] == "fast" and res.info["step_s"] == 1e-3
    err = {k: _rel(res.outputs[k], ref[k]) for k in MAIN}
    for k in ("deflection_left", "deflection_right", "tyre_force_left", "tyre_force_right"):
        assert err[k] < 1e-3, (k, err[k])
    assert err["roll_acc"] < 5e-2, err
    assert err["bounce_acc"] < 0.4, err
    for k in MAIN:
        assert _rel(res.outputs[k], ref[k], band=True) < 2e-3, k
    fine = {h: simulate(nl_model, road, dur, max_step=h) for h in (2e-4, 1e-4)}
    for k in ("bounce_acc", "roll_acc"):
        e2, e1 = (_rel(fine[h].outputs[k], ref[k]) for h in (2e-4, 1e-4))
        assert e1 < 0.03 and 3.0 < e2 / e1 < 5.5, (k, e2, e1)


def test_radau_path_agrees_with_the_compiled_reference(nl_model):
    """simulate(method="Radau") runs the model's own Python right-hand side:
    the same trajectory as Radau on the compiled kernels."""
    road = Bump(0.03, 0.5, 10.0, start=0.0023, tracks=(1.0, 0.3))
    res = simulate(nl_model, road, 0.008, method="Radau", rtol=1e-7, atol=1e-10)
    t, x = _radau(fast.compile_model(nl_model), road, 0.008)
    assert np.array_equal(res.t, t)
    assert np.allclose(res.x, x, rtol=0, atol=1e-5 * np.abs(x).max(axis=1, keepdims=True))
    y = np.column_stack([nl_model.outputs(res.x[:, i], res.u[:, i]) for i in range(t.size)])
    for i, k in enumerate(nl_model.mech_outputs):
        assert np.allclose(res.outputs[k], y[i], rtol=1e-12, atol=1e-12 * np.abs(y[i]).max())


def test_pieces_continue_one_record(nl_model):
    """A record simulated in two pieces (the second from the first's last state)
    is the record simulated at once, to the Newton iteration's error (at the
    default rtol 1e-5 some 1e-4 of each state's largest value)."""
    f, w = 3.0, 2 * math.pi * 3.0
    whole = simulate(nl_model, SineInput(5e-3, f, (1.0, 0.5)), 0.2)
    a = simulate(nl_model, SineInput(5e-3, f, (1.0, 0.5)), 0.1)
    b = simulate(nl_model, SineInput(5e-3, f, (1.0, 0.5), phase=w * 0.1), 0.1, x0=a.x[:, -1])
    x = np.hstack([a.x, b.x[:, 1:]])
    assert np.allclose(x, whole.x, rtol=0, atol=1e-3 * np.abs(whole.x).max(axis=1, keepdims=True))


# ---------------------------------------------------------- linear FRF
def _dwell_fit(model, f_hz, amplitude, tracks):
    """Steady sine dwell from the linear periodic solution, one period fitted
    (the method of tests/test_nonlinear.py), on the fast path's defaults."""
    b, s, o = model.order
    lin = assemble(model.vehicle, b, s, orders=o)
    a, bb = np.asarray(lin.A), np.asarray(lin.B)
    w = 2 * np.pi * f_hz
    tr = np.asarray(tracks, dtype=float)
    uc = np.concatenate([amplitude * tr, 1j * w * amplitude * tr])
    xc = np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, bb @ uc)
    res = simulate(model, SineInput(amplitude, f_hz, tracks), 1 / f_hz, fs=100 * f_hz,
                   x0=xc.imag, method="fast")
    basis = np.column_stack([np.sin(w * res.t), np.cos(w * res.t)])
    c, d = np.asarray(lin.C), np.asarray(lin.D)
    out = {}
    for name in ("bounce_acc", "roll_acc", "deflection_left", "tyre_force_left"):
        i = lin.output_labels.index(name)
        coef = np.linalg.lstsq(basis, res.outputs[name], rcond=None)[0]
        out[name] = (coef[0] + 1j * coef[1], c[i] @ xc + d[i] @ uc)
    return out


@pytest.mark.parametrize("f_hz", [1.0, 2.0, 5.0, 9.0])
def test_small_amplitude_sine_dwell_is_the_linear_frf(nl_model, f_hz):
    # 2 um under the left wheel (bounce and roll); the fast path measures
    # within 0.1 % and 0.04 deg at these frequencies
    for name, (got, ref) in _dwell_fit(nl_model, f_hz, 2e-6, (1.0, 0.0)).items():
        assert abs(abs(got) / abs(ref) - 1) < 5e-3, (name, abs(got) / abs(ref))
        assert abs(np.degrees(np.angle(got / ref))) < 0.5, name


# ---------------------------------------------------------------- energy
def test_energy_balance_closes_at_order_two(nl_model):
    """The energy test's bump record: the road's work and the dissipation are
    the method's own quadrature of P_in and P_diss, so the balance's residual
    is the integration error (SDIRK2 is not algebraically stable): 6.5e-5 at
    the default 1 ms step, falling as h^2; below 1e-6 at rtol = 1e-8 (its
    step, 31 us)."""
    road = Bump(0.05, 0.3, 10.0, start=0.005, tracks=(1.0, 0.4))
    res = simulate(nl_model, road, 0.04, fs=1000, energy=True, rtol=1e-8, atol=1e-12)
    assert res.work_in[-1] > 0 and res.dissipated[-1] > 0
    assert res.energy_residual() < 1e-6, res.energy_residual()
    coarse = [simulate(nl_model, road, 0.04, energy=True, max_step=h, rtol=1e-9, atol=1e-13)
              for h in (2e-4, 1e-4)]
    r2, r1 = (c.energy_residual() for c in coarse)
    assert 3.0 < r2 / r1 < 5.0, (r2, r1)
    default = simulate(nl_model, road, 0.04, energy=True)
    assert default.energy_residual() < 1e-4
    # the stored energy is the model's at every sample
    ref = [nl_model.power(res.x[:, i], res.u[:, i])[2] for i in range(0, res.t.size, 7)]
    assert np.allclose(res.stored[::7], ref, rtol=1e-10, atol=1e-12 * max(map(abs, ref)))


# ------------------------------------------------------------- failures
def test_an_impossible_road_is_a_model_error_naming_the_time(nl_model):
    """A 2 m bump under one wheel drives the left strut through its stroke: the
    lower chamber empties at t ~ 0.047 s (Radau stops there too, its step
    underflowing); the fast path raises ModelError there, never NaN."""
    with pytest.raises(ModelError, match=r"t = 0\.04\d+ s.*chamber holds") as err:
        simulate(nl_model, Bump(2.0, 1.0, 10.0, start=0.01, tracks=(1.0, 0.0)), 0.1)
    assert "0.0" in str(err.value)


def test_result_and_arguments(nl_model):
    res = simulate(nl_model, SineInput(1e-3, 2.0), 0.05, fs=500)
    assert res.t.size == 26 and res.x.shape == (nl_model.nstates, 26)
    assert res.realtime_factor == pytest.approx(0.05 / res.elapsed_s)
    assert res.info["substeps"] == 2 and res.info["steps"] == 50
    assert res.nfev >= 2 * res.info["steps"] and res.njev >= 1
    assert set(res.outputs) == set(nl_model.mech_outputs)
    assert simulate(nl_model, SineInput(1e-3, 2.0), 0.05, outputs=False).outputs == {}
    for kwargs in ({"method": "RK45"}, {"max_step": 0.0}, {"max_step": True}, {"rtol": -1.0},
                   {"atol": float("nan")}):
        with pytest.raises(ParameterError):
            simulate(nl_model, SineInput(1e-3, 2.0), 0.05, **kwargs)
    # rtol sets the step: 1 ms at 1e-5, as sqrt(rtol) below, never above 1 ms
    assert simulate(nl_model, SineInput(1e-3, 2.0), 0.01, rtol=1e-7).info["step_s"] == 1e-4
    assert simulate(nl_model, SineInput(1e-3, 2.0), 0.01, rtol=1e-2).info["step_s"] == 1e-3
