"""The LTI model as a plant: actuator inputs, road-input forms, documented signals (issue 9)."""
import control
import numpy as np
import pytest

import hisride
from hisride.mechanics import strut_rows
from hisride.statespace import ROAD_FORMS, describe, freqresp
from hisride.vehicle import dynamic_stiffness
from variants import asymmetric

FREQS_HZ = np.array([0.0, 0.7, 1.5, 4.0, 9.0, 15.0])


def _g(sys, outputs, inputs, freqs_hz=FREQS_HZ):
    rows = [sys.output_labels.index(o) for o in outputs]
    cols = [sys.input_labels.index(i) for i in inputs]
    sub = control.ss(sys.A, np.asarray(sys.B)[:, cols], np.asarray(sys.C)[rows],
                     np.asarray(sys.D)[np.ix_(rows, cols)])
    return freqresp(sub, 2 * np.pi * freqs_hz)


@pytest.mark.parametrize("which", ["canonical", "asymmetric"])
def test_actuator_forces_move_the_car_as_the_exact_model_says(car, which):
    """Y(j w) = D(j w)^-1 L^T u: the actuators act where the struts do.  The
    LTI model is within its 1 % bound of the exact answer, exactly at DC."""
    v = car if which == "canonical" else asymmetric(car)
    sys = hisride.lti(v, actuators=True)
    got = _g(sys, ["y_wl", "y_wr", "y", "theta"], ["u_l", "u_r"])
    lt = strut_rows(v.body.half_spacing).T
    exact = np.linalg.solve(dynamic_stiffness(v, 2j * np.pi * FREQS_HZ), lt[None])
    peak = np.abs(exact).max(axis=0)
    assert np.max(np.abs(got - exact) / peak) < 0.01
    np.testing.assert_allclose(got[0].real, exact[0].real, rtol=1e-8, atol=1e-12)
    # a static lift of both struts raises the body (heights up-positive)
    assert got[0, 2, 0].real > 0 and got[0, 2, 1].real > 0


def test_strut_transfer_is_reciprocal(car):
    """e = L D^-1 L^T u with D symmetric: u_l -> e_r equals u_r -> e_l (Maxwell-Betti),
    for an asymmetric car too."""
    sys = hisride.lti(asymmetric(car), actuators=True)
    g = _g(sys, ["e_l", "e_r"], ["u_l", "u_r"])
    np.testing.assert_allclose(g[:, 1, 0], g[:, 0, 1], rtol=1e-6)


def test_actuators_leave_the_road_responses_alone(car):
    plain, act = hisride.lti(car), hisride.lti(car, actuators=True)
    assert act.nstates == plain.nstates
    np.testing.assert_allclose(_g(act, plain.output_labels, plain.input_labels),
                               _g(plain, plain.output_labels, plain.input_labels), rtol=1e-12,
                               atol=1e-15)


def test_modal_road_inputs_are_sums_and_differences(car):
    """xi_s drives both tracks, xi_a drives them in anti-phase: G_s = G_l + G_r,
    G_a = G_l - G_r, with no extra states (a subtraction of two subsystems
    would double them)."""
    heights, modal = hisride.lti(car), hisride.lti(car, road="modal")
    assert modal.input_labels == list(ROAD_FORMS["modal"]) and modal.nstates == heights.nstates
    out = ["y", "theta", "tyre_force_left", "bounce_acc"]
    h = _g(heights, out, ["xi_l", "xi_r", "xidot_l", "xidot_r"])
    m = _g(modal, out, ["xi_s", "xi_a", "xidot_s", "xidot_a"])
    for k, (i, j) in enumerate([(0, 1), (0, 1), (2, 3), (2, 3)]):
        sign = 1.0 if k % 2 == 0 else -1.0
        np.testing.assert_allclose(m[:, :, k], h[:, :, i] + sign * h[:, :, j], rtol=1e-9,
                                   atol=1e-12 * np.abs(h).max())
    # a symmetric car: the in-phase road does not roll it, the anti-phase one does not bounce it
    assert np.abs(m[1:, 1, 0]).max() < 1e-9 * np.abs(m[1:, 1, 1]).max()
    assert np.abs(m[1:, 0, 1]).max() < 1e-9 * np.abs(m[1:, 0, 0]).max()


def test_velocity_road_integrates_the_road(car):
    """Road velocities in, heights as states: G_v(s) = G_xi(s) / s + G_xidot(s)."""
    heights, vel = hisride.lti(car), hisride.lti(car, road="velocity")
    assert vel.input_labels == ["xidot_l", "xidot_r"] and vel.nstates == heights.nstates + 2
    f = FREQS_HZ[1:]
    s = 2j * np.pi * f
    out = ["y", "tyre_force_left", "deflection_right"]
    h = _g(heights, out, ["xi_l", "xi_r", "xidot_l", "xidot_r"], f)
    g = _g(vel, out, ["xidot_l", "xidot_r"], f)
    np.testing.assert_allclose(g, h[:, :, :2] / s[:, None, None] + h[:, :, 2:], rtol=1e-8)
    # the road heights are integrators: two poles at the origin
    assert np.sum(np.abs(control.poles(vel)) < 1e-9) == 2


def test_body_velocities_above_the_struts(car):
    sys = hisride.lti(car)
    g = _g(sys, ["ydot_bl", "ydot_br", "ydot", "thetadot"], ["xi_l"])
    b = car.body.half_spacing
    tol = 1e-12 * np.abs(g).max()   # roundoff of the diagonalised resolvent
    np.testing.assert_allclose(g[:, 0], g[:, 2] + b * g[:, 3], rtol=1e-10, atol=tol)
    np.testing.assert_allclose(g[:, 1], g[:, 2] - b * g[:, 3], rtol=1e-10, atol=tol)


@pytest.mark.parametrize("road", list(ROAD_FORMS))
def test_every_signal_and_state_is_documented(car, road):
    for v in (car, car.conventional(20e3, 1500.0)):
        rows = describe(hisride.lti(v, actuators=True, road=road))
        unknown = [r for r in rows if r[2] == "?"]
        assert not unknown
        units = {name: unit for _, name, unit, _ in rows}
        assert units["u_l"] == "N" and units["bounce_acc"] == "m/s^2"
        assert units.get("his_A_p0", "MPa") == "MPa"


def test_bad_plant_options_are_parameter_errors(car):
    with pytest.raises(hisride.ParameterError, match="road"):
        hisride.lti(car, road="bogus")
    with pytest.raises(hisride.ParameterError, match="actuators"):
        hisride.lti(car, actuators="yes")


def test_reduced_plant_with_actuators_meets_the_bound(car):
    """lti(car, reduce=True, actuators=True): a small model, no pole above 20x the
    band edge, within 1 % / 1 deg of the exact model on the road and on the
    actuator channels."""
    from hisride.accuracy import accuracy
    red = hisride.lti(car, reduce=True, actuators=True)
    assert red.input_labels == ["xi_l", "xi_r", "xidot_l", "xidot_r", "u_l", "u_r"]
    assert red.nstates <= 20 < hisride.lti(car).nstates
    assert np.abs(control.poles(red)).max() <= 20 * 2 * np.pi * 20.0
    assert accuracy(car, (0.0, 20.0), sys=red).within()
    got = _g(red, ["y_wl", "y_wr", "y", "theta"], ["u_l", "u_r"])
    exact = np.linalg.solve(dynamic_stiffness(car, 2j * np.pi * FREQS_HZ),
                            strut_rows(car.body.half_spacing).T[None])
    assert np.max(np.abs(got - exact) / np.abs(exact).max(axis=0)) < 0.01
    with pytest.raises(hisride.ParameterError, match="reduce"):
        hisride.lti(car, reduce="yes")


def test_freqresp_refuses_a_sampled_system(car):
    sysd = control.sample_system(hisride.lti(car, reduce=True), 1e-3, method="tustin")
    with pytest.raises(hisride.ParameterError, match="continuous"):
        freqresp(sysd, [1.0])
