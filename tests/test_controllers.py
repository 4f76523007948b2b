"""Control design on the half-car: skyhook/groundhook/damper laws, the H2 (h2syn)
and Riccati (lqr + lqe) designs, and closed_loop_rms on the exact and LTI models."""
import math
import os

import control
import numpy as np
import pytest

import hisride
from hisride import controllers as hc
from hisride.ride import RMS_KEYS

SPEED = 20.0


@pytest.fixture(scope="module")
def plant(car):
    return hisride.lti(car, actuators=True)


@pytest.fixture(scope="module")
def road():
    return hisride.Road()


@pytest.fixture(scope="module")
def designs(car, road, plant):
    gp = hc.design_plant(car, road, SPEED, sys=plant)
    return {m: hc.h2_design(car, road, SPEED, method=m, sys=plant, plant=gp)
            for m in ("h2syn", "lqg")}


@pytest.fixture(scope="module")
def passive(car, road, plant):
    return hc.closed_loop_rms(car, hc.zero_controller(), road, [SPEED], sys=plant).values[SPEED]


def test_zero_controller_is_the_passive_car(car, road, plant, passive):
    q = hisride.rms_quadrature(car, road, SPEED)
    for k in RMS_KEYS:
        assert passive[k] == pytest.approx(q[k], rel=1e-6)
    h = hc.closed_loop_rms(car, hc.zero_controller(), road, [SPEED], method="h2",
                           sys=plant).values[SPEED]
    ref = hisride.rms_h2(hisride.ride_system(car, road, SPEED), (0, 20))
    for k in RMS_KEYS:
        assert h[k] == pytest.approx(ref[k], rel=0.01)
    assert passive["force_left"] == 0 and passive["power_left"] == 0


def test_skyhook_reduces_bounce_and_agrees_exact_vs_lti(car, road, plant, passive):
    k = hc.skyhook(2000.0)
    ex = hc.closed_loop_rms(car, k, road, [SPEED], sys=plant).values[SPEED]
    lt = hc.closed_loop_rms(car, k, road, [SPEED], method="h2", sys=plant).values[SPEED]
    assert ex["bounce_acc_wk"] < 0.9 * passive["bounce_acc_wk"]
    for key in RMS_KEYS + hc.ACTUATOR_KEYS:
        assert lt[key] == pytest.approx(ex[key], rel=0.02), key


def test_passive_damper_law_absorbs_power(car, road, plant):
    for k in (hc.damper(1500.0), hc.groundhook(1000.0)):
        r = hc.closed_loop_rms(car, k, road, [10.0, SPEED], sys=plant)
        for s in r.speeds:
            assert r.values[s]["power_left"] <= 0 and r.values[s]["power_right"] <= 0
    # the damper's power is exactly -c E[edot^2]: check against the h2 evaluation
    lt = hc.closed_loop_rms(car, hc.damper(1500.0), road, [SPEED], method="h2", sys=plant)
    ex = hc.closed_loop_rms(car, hc.damper(1500.0), road, [SPEED], sys=plant)
    assert lt.values[SPEED]["power_left"] == pytest.approx(ex.values[SPEED]["power_left"],
                                                           rel=0.01)


def test_h2syn_and_riccati_agree_and_stabilise(designs):
    a, b = designs["h2syn"], designs["lqg"]
    assert a.stable and b.stable
    assert abs(a.cost / b.cost - 1) < 0.02
    # same controller: frequency responses agree over the band
    w = 2 * np.pi * np.array([0.5, 1.0, 2.0, 5.0, 10.0])
    ka = control.frequency_response(a.controller, w).complex
    kb = control.frequency_response(b.controller, w).complex
    assert np.max(np.abs(ka - kb)) < 1e-3 * np.max(np.abs(kb))


def test_h2_design_meets_ride_targets_on_the_exact_model(car, road, plant, designs, passive):
    r = hc.closed_loop_rms(car, designs["h2syn"].controller, road, [SPEED], sys=plant)
    v = r.values[SPEED]
    assert v["bounce_acc_wk"] <= 0.75 * passive["bounce_acc_wk"]
    assert v["roll_acc_we"] <= 0.75 * passive["roll_acc_we"]
    assert v["force_left"] < 300 and v["force_right"] < 300
    assert np.all(r.poles.real < 0)
    assert set(r.as_dict()["speeds"]["20"]) == set(RMS_KEYS + hc.ACTUATOR_KEYS)


def test_h2_design_exact_vs_lti_every_key(car, road, plant, designs):
    # the velocities measured through the 0.05 Hz high-pass: nothing follows
    # the road's velocity towards DC, so the road below the LTI route's fit
    # band carries nothing and every key agrees, power included (~9 W, of the
    # order of RMS(u) RMS(edot), so a relative tolerance is meaningful)
    for m in ("h2syn", "lqg"):
        k = designs[m].controller
        ex = hc.closed_loop_rms(car, k, road, [SPEED], sys=plant).values[SPEED]
        lt = hc.closed_loop_rms(car, k, road, [SPEED], method="h2", sys=plant).values[SPEED]
        for key in RMS_KEYS + hc.ACTUATOR_KEYS:
            assert lt[key] == pytest.approx(ex[key], rel=0.02), (m, key)
        assert ex["power_left"] > 1.0


@pytest.fixture(scope="module")
def dc_design(car, road, plant):
    """The design with velocity sensors that see DC (no high-pass)."""
    w = hc.H2Weights(velocity_highpass_hz=0.0)
    return hc.h2_design(car, road, SPEED, w, method="lqg", sys=plant).controller


def test_dc_velocity_design_travel_lies_below_the_fit_band(car, road, plant, dc_design):
    """Velocity sensors that see DC: the strut follows the road's velocity
    towards DC, so part of the exact travel and force mean square lies far
    below the LTI route's fit band (where its rational road is flat).  Over
    0.01-20 Hz every key agrees within 2 %; from 0 Hz the ride signals and
    the power do, and the LTI route falls short on travel and force by no
    more than what the exact loop holds below 0.01 Hz (plus 2 %)."""
    slow = ("deflection_left", "deflection_right", "force_left", "force_right")
    ex, lt = (hc.closed_loop_rms(car, dc_design, road, [SPEED], band_hz=(0.01, 20.0),
                                 method=meth, sys=plant).values[SPEED]
              for meth in ("quadrature", "h2"))
    for key in RMS_KEYS + hc.ACTUATOR_KEYS:
        assert lt[key] == pytest.approx(ex[key], rel=0.02), key
    ex0, lt0 = (hc.closed_loop_rms(car, dc_design, road, [SPEED], method=meth,
                                   sys=plant).values[SPEED] for meth in ("quadrature", "h2"))
    for key in RMS_KEYS + hc.ACTUATOR_KEYS:
        if key not in slow:
            assert lt0[key] == pytest.approx(ex0[key], rel=0.02), key
    for key in slow:
        below = ex0[key] ** 2 - ex[key] ** 2          # exact content below 0.01 Hz
        assert below > 0.05 * ex0[key] ** 2, key
        assert lt0[key] < ex0[key]
        assert ex0[key] ** 2 - lt0[key] ** 2 <= below + 0.02 * ex0[key] ** 2, key


def test_velocity_highpass_levels_the_car_on_a_grade(car, road, plant, designs, dc_design):
    """A steady 1 % grade at 20 m/s (both tracks rising at 0.2 m/s) on the LTI
    closed loop: the DC-velocity design keeps the strut off its mean and
    drifting (> 5 mm after an hour), the high-passed one levels it (< 0.2 mm
    after an hour; the passive car: zero)."""
    t = np.linspace(0.0, 3600.0, 3601)
    u = np.zeros((4, t.size))
    u[0] = u[1] = 0.2 * t
    u[2] = u[3] = 0.2
    offset = {}
    for name, k in (("dc", dc_design), ("highpass", designs["lqg"].controller)):
        cl = hc.closed_loop(car, k, sys=plant)
        r = control.forced_response(cl, t, u)
        e = np.asarray(r.outputs)[cl.output_labels.index("deflection_left")]
        offset[name] = (abs(e[60]), abs(e[-1]))
    assert offset["dc"][1] > 5e-3 and offset["dc"][1] > offset["dc"][0]
    assert offset["highpass"][1] < 2e-4 < offset["highpass"][0]


def test_closed_loop_quadrature_resolves_the_quasi_static_travel(car, road, plant, dc_design):
    """The DC-velocity design's travel and force PSDs grow like f^-1/2 towards
    0 Hz (the strut follows the road's velocity): the adaptive quadrature (first
    panel in f = f_s t^2, the loop's poles as panel edges, the speeds on shared
    nodes) against a 16,001-point Simpson rule in log f from 1e-14 Hz, the
    rest below taken as the f^-1/2 tail 2 f S(f).  1e-5: the log-grid rule's
    own error; the plain bisection of before stopped 4 % short."""
    from scipy.integrate import simpson
    from hisride.road import spectral_matrix
    from hisride.vehicle import OUTPUTS
    k = dc_design
    got = hc.closed_loop_rms(car, k, road, [10.0, SPEED], sys=plant).values
    lf = np.linspace(math.log(1e-14), math.log(20.0), 16001)
    f = np.exp(lf)
    h, u, _ = hc.evaluation._exact_response(car, k, f)
    for speed in (10.0, SPEED):
        sx = spectral_matrix(road, f, speed, car.body.track_width)
        for key, x, i in (("deflection_left", h, OUTPUTS.index("deflection_left")),
                          ("force_left", u, 0)):
            psd = np.einsum("nj,njk,nk->n", np.conj(x[:, i]), sx, x[:, i]).real
            ms = simpson(psd * f, x=lf) + 2 * psd[0] * f[0]
            assert got[speed][key] == pytest.approx(math.sqrt(ms), rel=1e-5), (speed, key)


def test_lti_evaluation_by_modes_equals_the_band_gramian(car, road, plant, designs):
    # the closed loop's modal expansion (default) against the band Gramian of
    # the loop behind the road filters; at the design speed the H2 controller
    # holds the road filter (double poles: taken as a limit, O(1e-10))
    for k in (hc.skyhook(2000.0), designs["lqg"].controller):
        cl = hc.closed_loop(car, k, sys=plant)
        from hisride.car.h2 import ModalPlant
        modal = ModalPlant(cl)
        for speed in (SPEED, 30.0):
            gram = hc.evaluation._h2(cl, road, car, speed, (0.0, 20.0))
            fast = hc.evaluation._h2_modal(modal, road, car, speed, (0.0, 20.0))
            for key, value in gram.items():
                floor = 1.0 if key.startswith("power") else 0.0
                assert abs(fast[key] - value) <= 1e-6 * max(abs(value), floor), (k.name, key)


def _bounce_spring(k):
    """Static gain of u_l on e_l = e_r [N/m per strut] (< 0: restoring)."""
    a, b, c, d = (np.asarray(m) for m in (k.A, k.B, k.C, k.D))
    k0 = d - c @ np.linalg.solve(a, b)
    ie = [list(k.input_labels).index(n) for n in ("e_l", "e_r")]
    return k0[0, ie].sum(), k0


def test_h2_design_has_no_absolute_position_action(designs, dc_design):
    # through the high-pass the velocities have no DC gain at all, and the
    # extensions a finite spring, softer than the passive 16.6 kN/m per strut
    spring, k0 = _bounce_spring(designs["lqg"].controller)
    ie = [list(designs["lqg"].controller.input_labels).index(n) for n in ("e_l", "e_r")]
    assert np.max(np.abs(np.delete(k0, ie, axis=1))) <= 1e-9 * np.max(np.abs(k0))
    assert abs(spring) < 1.66e4
    # with sensors that see DC: a restoring spring (u = K e pulls the strut
    # together in bounce) and the velocities a finite sky damper
    spring, k0 = _bounce_spring(dc_design)
    assert -2e4 < spring < 0
    assert np.all(np.isfinite(k0)) and np.max(np.abs(k0)) < 1e5


@pytest.fixture(scope="module")
def flat_travel_design(car, road, plant):
    """The old design: the flat travel weight only, velocity sensors that see DC."""
    w = hc.H2Weights(travel_quasistatic=0.0, velocity_highpass_hz=0.0)
    return hc.h2_design(car, road, SPEED, w, method="lqg", sys=plant).controller


def test_without_quasistatic_weight_the_design_has_a_negative_spring(car, flat_travel_design):
    # u = K e pushes the struts apart at DC, more than the passive springs
    # hold them (16.6 kN/m per strut in bounce): only the absolute-height
    # feedback through the body velocities holds the body up
    spring, _ = _bounce_spring(flat_travel_design)
    assert spring > 4e4


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("HISRIDE_SLOW"), reason="~6 s; HISRIDE_SLOW=1 runs it")
def test_without_quasistatic_weight_the_design_fights_long_waves(car, road, plant,
                                                                 flat_travel_design):
    # the exact road below the fit band adds > 40 % strut travel and force
    ex = hc.closed_loop_rms(car, flat_travel_design, road, [SPEED], sys=plant).values[SPEED]
    lt = hc.closed_loop_rms(car, flat_travel_design, road, [SPEED], method="h2",
                            sys=plant).values[SPEED]
    assert ex["deflection_left"] > 1.4 * lt["deflection_left"]
    assert ex["force_left"] > 1.4 * lt["force_left"]


def test_clipped_optimal_dissipates(car, road, plant, designs):
    rng = np.random.default_rng(7)
    sim = hc.simulate_clipped(car, designs["lqg"], road, SPEED, 10.0, 400.0, rng, sys=plant)
    u, e = sim.outputs["u_l"], sim.outputs["edot_l"]
    assert np.all(u * e <= 1e-9 * np.max(np.abs(u * e)))
    assert sim.rms()["power_left"] <= 0
    assert all(math.isfinite(x) for x in sim.rms().values())


def test_errors(car, road):
    with pytest.raises(hisride.ParameterError):
        hc.skyhook(-1.0)
    with pytest.raises(hisride.ParameterError):
        hc.H2Weights(travel_corner_hz=0.0)
    with pytest.raises(hisride.ParameterError):
        hc.H2Weights(travel_quasistatic=-1.0)
    with pytest.raises(hisride.ParameterError):
        hc.closed_loop_rms(car, control.ss([], [], [], np.eye(2), inputs=["p_left_lower", "e_r"],
                                           outputs=["u_l", "u_r"]), road, [SPEED])
    with pytest.raises(hisride.ModelError):   # positive velocity feedback: unstable
        hc.closed_loop_rms(car, control.ss([], [], [], 2e5 * np.eye(2),
                                           inputs=["ydot_bl", "ydot_br"],
                                           outputs=["u_l", "u_r"]), road, [SPEED])


def test_evaluation_on_the_reduced_model_agrees_with_the_exact_model(car, road, plant, designs):
    """The H2 designs (no feedthrough) on the 18-state ride-band model
    (lti(..., actuators=True, reduce=True)) by the LTI route against the exact
    model by quadrature: every key within 2 % at 10-30 m/s (measured 0.67 %).
    A static law and the reduced model's residual feedthrough form an
    algebraic loop: refused with a ModelError saying so."""
    from hisride.errors import ModelError
    red = hisride.lti(car, actuators=True, reduce=True)
    assert red.nstates < plant.nstates
    speeds = [10.0, SPEED, 30.0]
    k = designs["lqg"].controller
    ex = hc.closed_loop_rms(car, k, road, speeds, sys=plant).values
    lr = hc.closed_loop_rms(car, k, road, speeds, method="h2", sys=red).values
    for s in speeds:
        for key in RMS_KEYS + hc.ACTUATOR_KEYS:
            floor = 1.0 if key.startswith("power") else 0.0
            assert abs(lr[s][key] - ex[s][key]) <= 0.02 * max(abs(ex[s][key]), floor), (s, key)
    with pytest.raises(ModelError, match="algebraic loop"):
        hc.closed_loop_rms(car, hc.skyhook(2000.0), road, [SPEED], method="h2", sys=red)
