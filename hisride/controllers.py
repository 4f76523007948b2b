"""Active and semi-active suspension control of the half-car, evaluated on the
full LTI model and on the exact model.

Sign conventions
----------------
The actuator forces ``u_l, u_r`` [N] act at the struts, pushing body and wheel
apart (:data:`hisride.statespace.ACTUATOR_INPUTS`); the generalised force is
L^T u with L the strut rows (:func:`hisride.mechanics.strut_rows`).  The
**actuator power** is the power it delivers into the suspension,

    P_j = u_j edot_j   [W],

positive when the actuator drives the motion and negative when it absorbs
energy: a damper law u = -c edot gives P = -c edot^2 <= 0.  A controller is
a ``control.StateSpace`` whose inputs are measured signals of
:func:`hisride.lti` (names from :data:`MEASURABLE`) and whose outputs are
``u_l, u_r``, with u = K(s) y (positive feedback, as ``control.h2syn``).

Laws
----
* :func:`skyhook`: u_j = -c_sky ydot_bj (a damper to the sky at each strut's
  body point); :func:`groundhook`: u_j = +c_gnd ydot_wj (a damper from the
  wheel to the ground: the force on the wheel is -u_j); :func:`damper`:
  u_j = -c edot_j (a passive damper).  All static gains.
* :func:`h2_design`: the H2-optimal (LQG) active suspension for the random
  road at one speed, by ``control.h2syn`` or by ``control.lqr`` +
  ``control.lqe`` (two Riccati equations), on the generalised plant of
  :func:`design_plant`.
* :func:`simulate_clipped`: the clipped-optimal semi-active law (the LQG
  force only when it dissipates, u_j edot_j <= 0), nonlinear, by simulation.

Evaluation
----------
:func:`closed_loop_rms` gives the ride table of any linear controller either
by band-limited H2 on the full LTI model (``method="h2"``) or by quadrature
on the exact model with the controller's frequency response
(``method="quadrature"``, the default).  Both evaluate the road response only
(noise-free sensors); the sensor noise of :func:`design_plant` is a design
device.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy import linalg

from .errors import ModelError, ParameterError
from .iso2631 import weighting_abs, weighting_block
from .mechanics import strut_rows
from .params import Vehicle, safe_name
from .ride import (RMS_KEYS, WEIGHTED, adaptive_quad_psd, band_gramian, check_road,
                   check_speeds,
                   weighted_vehicle)
from .road import Road, check_speed, profiles, road_block, spectral_matrix
from .statespace import ACTUATOR_INPUTS, ROAD_INPUTS, freqresp, lti
from .vehicle import (OUTPUTS, check_band, check_vehicle, dynamic_stiffness, outputs_from_frf,
                      road_forcing)

__all__ = ["MEASURABLE", "ACTUATOR_KEYS", "DEFAULT_MEASUREMENTS", "skyhook", "groundhook",
           "damper", "zero_controller", "H2Weights", "DesignPlant", "design_plant",
           "EVAL_FIT_BAND", "road_fit", "ActiveDesign", "h2_design", "closed_loop", "ClosedLoopRMS", "closed_loop_rms",
           "SemiActiveSimulation", "simulate_clipped"]

#: Signals a controller may read: outputs of :func:`hisride.lti` that the exact
#: model also gives (the chamber pressures are not among them).
MEASURABLE = ("y_wl", "y_wr", "y", "theta", "ydot_wl", "ydot_wr", "ydot", "thetadot",
              "e_l", "e_r", "edot_l", "edot_r", "bounce_acc", "roll_acc", "tyre_force_left",
              "tyre_force_right", "deflection_left", "deflection_right", "ydot_bl", "ydot_br")
#: Keys :func:`closed_loop_rms` adds to :data:`hisride.ride.RMS_KEYS`: RMS
#: actuator forces [N] and mean actuator powers P = E[u edot] [W] (> 0: power
#: delivered into the suspension).
ACTUATOR_KEYS = ("force_left", "force_right", "power_left", "power_right")
#: Measurements of the H2 / LQG design: strut extensions [m] (position
#: sensors) and body velocities above the struts [m/s] (integrated
#: accelerometers).
DEFAULT_MEASUREMENTS = ("e_l", "e_r", "ydot_bl", "ydot_br")


def _gain(value, name: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or value < 0:
        raise ParameterError(name, value, f"must be a finite number >= 0 [{unit}]")
    return float(value)


def _static(gain: np.ndarray, inputs: list, name: str) -> control.StateSpace:
    return control.ss(np.zeros((0, 0)), np.zeros((0, len(inputs))), np.zeros((2, 0)), gain,
                      inputs=inputs, outputs=list(ACTUATOR_INPUTS), name=name)


def skyhook(c_sky: float, c_ground: float = 0.0) -> control.StateSpace:
    """Skyhook (and optionally groundhook) damping as a static gain.

    u_j = -c_sky ydot_bj + c_ground ydot_wj,  j = l, r,

    the force of a damper c_sky [N s/m] from each strut's body point to an
    inertial reference (the force on the body is u_j) plus one of c_ground
    from each wheel to the ground (the force on the wheel is -u_j).

    Returns
    -------
    control.StateSpace
        Inputs ``ydot_bl, ydot_br, ydot_wl, ydot_wr`` [m/s], outputs
        ``u_l, u_r`` [N], no states.
    """
    cs = _gain(c_sky, "c_sky", "N s/m")
    cg = _gain(c_ground, "c_ground", "N s/m")
    gain = np.hstack([-cs * np.eye(2), cg * np.eye(2)])
    return _static(gain, ["ydot_bl", "ydot_br", "ydot_wl", "ydot_wr"], "skyhook")


def groundhook(c_ground: float) -> control.StateSpace:
    """Groundhook damping u_j = c_ground ydot_wj [N]: inputs ``ydot_wl, ydot_wr``."""
    cg = _gain(c_ground, "c_ground", "N s/m")
    return _static(cg * np.eye(2), ["ydot_wl", "ydot_wr"], "groundhook")


def damper(c: float) -> control.StateSpace:
    """A passive damper at each strut, u_j = -c edot_j [N]: inputs ``edot_l, edot_r``.

    It absorbs power: P_j = u_j edot_j = -c edot_j^2 <= 0.
    """
    cd = _gain(c, "c", "N s/m")
    return _static(-cd * np.eye(2), ["edot_l", "edot_r"], "damper")


def zero_controller(inputs=("ydot_bl", "ydot_br")) -> control.StateSpace:
    """u = 0: the passive car through the controller path (a check of the evaluation)."""
    inputs = _check_inputs(list(inputs))
    return _static(np.zeros((2, len(inputs))), inputs, "zero")


def _check_inputs(names) -> list:
    bad = [n for n in names if n not in MEASURABLE]
    if bad or not names:
        raise ParameterError("controller.inputs", names,
                             f"must be signals of hisride.lti among {', '.join(MEASURABLE)}")
    return list(names)


def _check_controller(k) -> control.StateSpace:
    if not isinstance(k, control.StateSpace) or k.isdtime(strict=True):
        raise ParameterError("controller", k, "must be a continuous-time control.StateSpace "
                             "(inputs: measured signals, outputs: u_l, u_r)")
    if list(k.output_labels) != list(ACTUATOR_INPUTS):
        raise ParameterError("controller.outputs", k.output_labels,
                             f"must be {list(ACTUATOR_INPUTS)} in that order")
    _check_inputs(list(k.input_labels))
    return k


# ---------------------------------------------------------------------------
# H2 / LQG design
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class H2Weights:
    """Weights of the H2 cost (dimensionless; each signal relative to the passive car).

    J = E[ sum_i (q_i z_i / z_i,passive)^2
           + sum_j (q_qs (W_qs e_j) / e_j,passive)^2 + rho^2 sum_j (u_j / u_ref)^2 ]

    over the regulated signals z = (bounce_acc_wk, roll_acc_we, tyre forces,
    strut extensions), each normalised by the passive car's RMS at the
    design speed (full band), so the weights are relative importances, plus
    the quasi-static strut travel W_qs(s) e_j, with the first-order low-pass

        W_qs(s) = w_c / (s + w_c),   w_c = 2 pi travel_corner_hz,

    normalised by the passive car's (full-band) RMS extension.

    Why the quasi-static travel weight.  The road keeps rising below the
    ride band (displacement PSD ~ f^-2.5 on the paper's road: hills and
    grades, with content below 0.002 Hz at 20 m/s), and a car must follow
    it there: the strut stroke is finite (centimetres, not the metres of a
    long wave) and a real active suspension sits on a levelling loop that
    keeps the mean ride height.  The flat travel weight alone does not say
    so, because the design's road filters (fitted down to
    :data:`EVAL_FIT_BAND`, 0.002 Hz at 20 m/s) carry little power there;
    the optimum then puts a negative static spring across the struts
    (u_l = 32.8 e_l + 23.4 e_r kN/m on the canonical car: -56 kN/m per strut
    in bounce against the passive 16.6 kN/m) and holds the body up by its
    integrated velocity, i.e. by its ABSOLUTE height (a controller pole at
    -5e-6 rad/s), so it fights the long waves: on the exact road its strut
    travel is 17.1 mm and its force 289 N RMS, 66 % and 61 % above what the
    LTI model (whose road stops at the fit band) predicts.  Weighting
    W_qs e, large below w_c and negligible in the ride band (|W_qs| = 0.05
    at 1 Hz for the default 0.05 Hz corner, where Wk has already rolled
    off), makes the optimal loop let the body ride most of the long waves:
    the static extension gain becomes a positive spring (+4.6 kN/m per
    strut in bounce) and the velocity gain a sky damper, at a slightly
    smaller ride benefit.

    Why the velocity high-pass.  With a sensor that sees DC the optimum
    still feeds back the absolute velocity at DC (a controller pole at
    -5e-6 rad/s): on a steady grade the strut then sits off its mean (2 mm
    after a minute and 7 mm after an hour on a 1 % grade at 20 m/s, still
    drifting), the travel and force follow the road's velocity towards
    0 Hz (PSD ~ f^-1/2), and 8 % of their exact mean square lies below
    0.01 Hz (64 % with ``travel_quasistatic=0``), where the LTI route's road
    (fitted down to 0.002 Hz) no longer reaches: it reads them 3.4-4.9 %
    low.  Measuring the velocities through the 0.05 Hz high-pass (what an
    integrated accelerometer gives anyway) costs 0.01 % of the H2 cost and
    nothing of the ride benefit; the grade offset then decays (0.45 mm
    after 15 minutes, none after an hour) and the exact and LTI evaluations
    agree within 0.6 % on every key at 10-30 m/s.

    Attributes
    ----------
    bounce, roll, tyre, travel : float
        q of the Wk-weighted bounce and We-weighted roll accelerations, of
        each dynamic tyre force and of each strut extension.
    travel_quasistatic : float
        q_qs of each low-passed extension W_qs e_j (0: no such term).
    travel_corner_hz : float
        Corner of W_qs [Hz] (> 0): 0.05 Hz, a 400 m wave at 20 m/s, below the
        body modes (~1 Hz) and the band edge of Wk (0.4 Hz).
    force : float
        rho, the actuator force penalty, relative to ``force_ref``.
    force_ref : float
        u_ref [N].
    noise_extension : float
        Intensity sigma_e [m s^0.5] of the white noise on each measured
        extension (one-sided PSD 2 sigma_e^2 per Hz: 0.63 mm RMS over 20 Hz
        at the default 1e-4).
    noise_velocity : float
        sigma_v [m/s s^0.5] on each measured body velocity (6.3 mm/s over
        20 Hz at the default 1e-3).
    velocity_highpass_hz : float
        Corner w_h / 2 pi [Hz] of the first-order high-pass s / (s + w_h)
        through which the absolute velocities are measured (an integrated,
        AC-coupled accelerometer, as real ones are); >= 0, 0 for a sensor
        that sees DC.  The controller returned includes it (it takes the
        signals themselves).
    """

    bounce: float = 2.0
    roll: float = 1.0
    tyre: float = 1.0
    travel: float = 0.5
    force: float = 0.3
    force_ref: float = 300.0
    noise_extension: float = 1e-4
    noise_velocity: float = 1e-3
    travel_quasistatic: float = 3.0
    travel_corner_hz: float = 0.05
    velocity_highpass_hz: float = 0.05

    def __post_init__(self):
        if _gain(self.travel_corner_hz, "H2Weights.travel_corner_hz", "Hz") == 0:
            raise ParameterError("H2Weights.travel_corner_hz", self.travel_corner_hz, "must be > 0")
        _gain(self.velocity_highpass_hz, "H2Weights.velocity_highpass_hz", "Hz")
        for name in ("bounce", "roll", "tyre", "travel", "travel_quasistatic"):
            _gain(getattr(self, name), f"H2Weights.{name}", "-")
        for name in ("force", "force_ref", "noise_extension", "noise_velocity"):
            if _gain(getattr(self, name), f"H2Weights.{name}", "-") == 0:
                raise ParameterError(f"H2Weights.{name}", getattr(self, name),
                                     "must be > 0 (the H2 problem needs a full-rank "
                                     "force penalty and sensor noise)")


#: Regulated signals of the design, in order.
_REGULATED = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "tyre_force_right",
              "e_l", "e_r")
#: Low-passed strut extensions W_qs(s) e_l, W_qs(s) e_r (quasi-static travel).
_QUASISTATIC = ("e_l_qs", "e_r_qs")


@dataclass(frozen=True)
class DesignPlant:
    """The generalised plant of the H2 problem, in balanced state coordinates.

    ::

        w_in, w_anti --> [road] --xi, xidot--> [vehicle] --bounce_acc--> [Wk] --+
        n_<y> (sensor noise) ------------------+      ^  --roll_acc----> [We] --+--> [q/z_ref] --> z_*
                                               |      |  --tyre forces, e ------+
                                               |      |  --e --> [W_qs] --------+    (z_e_l_qs, z_e_r_qs)
                                 m_<y> <--(+)--+-- y  +-- u_l, u_r --> [rho/u_ref] ---------> z_u_l, z_u_r

    Attributes
    ----------
    system : control.StateSpace
        Inputs ``w_in, w_anti`` (road white noise), ``n_<y>`` (sensor
        noise), ``u_l, u_r``; outputs ``z_<signal>`` (regulated, with
        ``z_e_l_qs, z_e_r_qs`` for the quasi-static travel when its weight is
        > 0, then ``z_u_l, z_u_r``) then ``m_<y>`` (measured).  States are those of the interconnection,
        each scaled by its open-loop RMS (x = T x_s, T = diag(sqrt P_ii),
        A P + P A^T + B_w B_w^T = 0), which leaves every norm unchanged and
        is what lets the Riccati solvers reach the optimum (unscaled,
        ``h2syn`` returns a controller 33 % worse in cost on the canonical
        car).
    n_w, n_z, n_y, n_u : int
        Numbers of disturbance inputs, regulated outputs, measurements, controls.
    measurements : tuple of str
    passive : dict
        {signal: full-band RMS of the passive car at the design speed}, the
        normalisers z_ref.
    speed : float
        [m/s]
    """

    system: control.StateSpace
    n_w: int
    n_z: int
    n_y: int
    n_u: int
    measurements: tuple
    passive: dict
    speed: float
    highpass_hz: float = 0.0

    def parts(self):
        """(A, B1, B2, C1, C2, D11, D12, D21, D22) of the partition."""
        a, b, c, d = (np.asarray(m) for m in (self.system.A, self.system.B, self.system.C,
                                                  self.system.D))
        w, z = self.n_w, self.n_z
        return (a, b[:, :w], b[:, w:], c[:z], c[z:], d[:z, :w], d[:z, w:], d[z:, :w],
                d[z:, w:])


#: Measurable absolute velocities (what an AC-coupled sensor measures).
_ABSOLUTE_VELOCITIES = ("ydot_bl", "ydot_br", "ydot", "thetadot", "ydot_wl", "ydot_wr")


def _velocity_highpass(meas, hz: float):
    """s / (s + w_h) on each absolute velocity among ``meas`` (outputs
    ``<name>_ac``), w_h = 2 pi hz; None when there is none or hz = 0."""
    names = [n for n in meas if n in _ABSOLUTE_VELOCITIES]
    if hz <= 0 or not names:
        return None
    wh, k = 2 * np.pi * hz, len(names)
    return control.ss(-wh * np.eye(k), np.eye(k), -wh * np.eye(k), np.eye(k), inputs=names,
                      outputs=[f"{n}_ac" for n in names], states=[f"{n}_ac_x" for n in names],
                      name="velocity_highpass")


def design_plant(v: Vehicle, road: Road, speed: float = 20.0, weights: H2Weights = H2Weights(),
                 sys: control.StateSpace | None = None,
                 measurements=DEFAULT_MEASUREMENTS) -> DesignPlant:
    """The generalised plant of the H2 active-suspension problem (:class:`DesignPlant`).

    Parameters
    ----------
    v : Vehicle
    road : Road
        The random road the design is for (its shaping filters,
        :func:`hisride.road.road_block`, at ``speed``).
    speed : float
        Design speed [m/s].
    weights : H2Weights
    sys : control.StateSpace, optional
        The design model: the car with actuator inputs, signals as
        ``hisride.lti(v, actuators=True)`` (the default).  Not a reduced
        model: its residualised modes leave a feedthrough from u to the
        measured signals (~1e-5 of their band response), which the H2
        problem's form refuses, and with it dropped both Riccati routes fail
        on the canonical car; the reduced model is for evaluation and
        sampled-data work (:func:`closed_loop_rms` with ``sys=``).
    measurements : sequence of str
        Measured signals (default :data:`DEFAULT_MEASUREMENTS`); they must have
        no feedthrough from u (extensions, velocities).
    """
    check_vehicle(v)
    check_road(road)
    speed = check_speed(speed)
    if not isinstance(weights, H2Weights):
        raise ParameterError("weights", weights, "must be a hisride.controllers.H2Weights")
    meas = _check_inputs(list(measurements))
    plant = lti(v, actuators=True) if sys is None else _check_plant(sys)
    rb = road_block(road, v.body.track_width, speed, **road_fit(speed))
    wk = weighting_block("Wk", "bounce_acc", "bounce_acc_wk")
    we = weighting_block("We", "roll_acc", "roll_acc_we")
    # the passive car (u = 0) at this speed: the normalisers, full band
    passive_sys = control.interconnect([rb, plant, wk, we], inplist=["w_in", "w_anti"],
                                       outlist=list(_REGULATED), check_unused=False)
    p0 = band_gramian(np.asarray(passive_sys.A), np.asarray(passive_sys.B))
    c0 = np.asarray(passive_sys.C)
    passive = {k: float(math.sqrt(c0[i] @ p0 @ c0[i])) for i, k in enumerate(_REGULATED)}
    q = (weights.bounce, weights.roll, weights.tyre, weights.tyre, weights.travel,
         weights.travel)
    reg_in = list(_REGULATED)
    g_list = [qi / passive[k] for qi, k in zip(q, _REGULATED)]
    blocks = []
    if weights.travel_quasistatic > 0:
        # first-order low-pass of each extension: the quasi-static travel
        wc = 2 * np.pi * weights.travel_corner_hz
        blocks.append(control.ss(-wc * np.eye(2), wc * np.eye(2), np.eye(2), np.zeros((2, 2)),
                                 inputs=["e_l", "e_r"], outputs=list(_QUASISTATIC),
                                 name="travel_quasistatic"))
        reg_in += list(_QUASISTATIC)
        g_list += [weights.travel_quasistatic / passive[k] for k in ("e_l", "e_r")]
    z_names = [f"z_{k}" for k in reg_in] + [f"z_{u}" for u in ACTUATOR_INPUTS]
    gains = np.diag(g_list + [weights.force / weights.force_ref] * 2)
    n_reg = len(z_names)
    regulated = control.ss(np.zeros((0, 0)), np.zeros((0, n_reg)), np.zeros((n_reg, 0)), gains,
                           inputs=reg_in + list(ACTUATOR_INPUTS), outputs=z_names,
                           name="regulated")
    noise = [weights.noise_extension if n in ("e_l", "e_r", "deflection_left",
                                              "deflection_right", "y_wl", "y_wr", "y", "theta")
             else weights.noise_velocity for n in meas]
    n_y = len(meas)
    hp = _velocity_highpass(meas, weights.velocity_highpass_hz)
    if hp is not None:
        blocks.append(hp)
    sensed = [f"{m}_ac" if hp is not None and m in hp.input_labels else m for m in meas]
    sensors = control.ss(np.zeros((0, 0)), np.zeros((0, 2 * n_y)), np.zeros((n_y, 0)),
                         np.hstack([np.eye(n_y), np.diag(noise)]),
                         inputs=sensed + [f"n_{m}" for m in meas],
                         outputs=[f"m_{m}" for m in meas], name="sensors")
    w_names = ["w_in", "w_anti"] + [f"n_{m}" for m in meas]
    inputs = w_names + list(ACTUATOR_INPUTS)
    outputs = z_names + [f"m_{m}" for m in meas]
    g = control.interconnect([rb, plant, wk, we, *blocks, regulated, sensors], inplist=inputs,
                             outlist=outputs, inputs=inputs, outputs=outputs,
                             name=safe_name(f"design_{v.name}_{speed:g}"), check_unused=False)
    a, b, c, d = (np.asarray(m) for m in (g.A, g.B, g.C, g.D))
    if np.max(np.abs(d[len(z_names):, len(w_names):])) > 0:
        raise ParameterError("measurements", meas, "must have no feedthrough from u_l, u_r "
                             "(use extensions or velocities, not accelerations; a reduced "
                             "model's residualised modes leave some: design on the full "
                             "model)")
    pw = linalg.solve_continuous_lyapunov(a, -b[:, :2] @ b[:, :2].T)
    t = np.sqrt(np.maximum(np.diag(pw), 1e-30 * np.max(np.diag(pw))))
    scaled = control.ss(a * (t[None, :] / t[:, None]), b / t[:, None], c * t[None, :], d,
                        inputs=inputs, outputs=outputs, states=list(g.state_labels),
                        name=g.name)
    return DesignPlant(scaled, len(w_names), len(z_names), n_y, 2, tuple(meas), passive, speed,
                       float(weights.velocity_highpass_hz) if hp is not None else 0.0)


#: Spatial band of the shaping filters of the H2 closed-loop evaluation
#: [cycles/m], a decade below :data:`hisride.road.FIT_BAND` (11 poles, 9
#: zeros; 0.002 Hz at 20 m/s).  A controller that feeds back absolute
#: velocities (skyhook, the H2 designs) makes the force and the strut travel
#: follow the road's velocity at low frequency (PSD ~ f^-0.5 on the paper's
#: road, integrable but slow to die out): the passive car's fit, down to
#: 0.03 Hz (:func:`hisride.road.fit_band_for`), misses 1-2 % of their RMS,
#: this one about 0.7 % on the canonical car with skyhook (and 3-5 % of an
#: H2 design whose velocity sensors see DC, whose travel follows the road's
#: velocity further down; see :class:`H2Weights`).  The band does not
#: depend on the speed, so one fit serves every speed (it is cached).
EVAL_FIT_BAND = (1e-4, 10.0)


def road_fit(speed: float, band_hz=(0.0, 20.0)) -> dict:
    """Shaping-filter fit settings of the closed-loop evaluation at ``speed``.

    :data:`EVAL_FIT_BAND`, widened above when 1.5 ``band_hz[1]`` / ``speed``
    exceeds it (two poles and zeros per extra decade, as
    :func:`hisride.road.fit_band_for`); keyword arguments of
    :func:`hisride.road.road_block`.
    """
    v = check_speed(speed)
    k_lo, k_hi = EVAL_FIT_BAND
    hi = float(band_hz[1])
    if math.isfinite(hi):
        k_hi = max(k_hi, 1.5 * hi / v)
    extra = math.log10(k_hi / EVAL_FIT_BAND[1])
    n_poles = 11 + 2 * math.ceil(extra - 1e-9)
    return {"band": (k_lo, k_hi), "n_poles": n_poles, "n_zeros": n_poles - 2}


def _check_plant(sys) -> control.StateSpace:
    need = list(ROAD_INPUTS) + list(ACTUATOR_INPUTS)
    if not isinstance(sys, control.StateSpace) or not set(need) <= set(sys.input_labels):
        raise ParameterError("sys", sys, "must be the car with actuators, "
                             "hisride.lti(v, actuators=True) or a model with its signals")
    return sys


@dataclass(frozen=True)
class ActiveDesign:
    """An H2-optimal active suspension.

    Attributes
    ----------
    controller : control.StateSpace
        u = K(s) y: inputs the measured signals, outputs ``u_l, u_r`` [N].
    method : str
        ``"h2syn"`` or ``"lqg"``.
    cost : float
        J = ||T_zw||_2^2 of the closed loop on the design plant (full band,
        road and sensor noise), dimensionless.
    poles : ndarray
        Poles of the closed loop of :func:`closed_loop` (the car's LTI model
        the design was made on, with the controller) [rad/s].
    plant : DesignPlant
    state_gain, observer_gain : ndarray or None
        For ``"lqg"``: u = -K_x x_hat and x_hat' = A x_hat + B2 u + L (y - C2 x_hat)
        in the scaled coordinates of ``plant`` (None for ``"h2syn"``).
    """

    controller: control.StateSpace
    method: str
    cost: float
    poles: np.ndarray = field(repr=False)
    plant: DesignPlant = field(repr=False)
    state_gain: np.ndarray | None = field(default=None, repr=False)
    observer_gain: np.ndarray | None = field(default=None, repr=False)

    @property
    def stable(self) -> bool:
        """All closed-loop poles in the open left half-plane."""
        return bool(np.all(self.poles.real < 0))


def _lfc(parts, ak, bk, ck, dk):
    """Closed loop of the partitioned plant with u = K y (D22 = 0): (A, B, C)."""
    a, b1, b2, c1, c2, _, d12, d21, _ = parts
    acl = np.block([[a + b2 @ dk @ c2, b2 @ ck], [bk @ c2, ak]])
    bcl = np.vstack([b1 + b2 @ dk @ d21, bk @ d21])
    ccl = np.hstack([c1 + d12 @ dk @ c2, d12 @ ck])
    return acl, bcl, ccl


def h2_design(v: Vehicle, road: Road, speed: float = 20.0, weights: H2Weights = H2Weights(),
              method: str = "h2syn", sys: control.StateSpace | None = None,
              measurements=DEFAULT_MEASUREMENTS,
              plant: DesignPlant | None = None) -> ActiveDesign:
    """H2-optimal active suspension for the random road at one speed.

    Minimises J = ||T_zw||_2^2 over the generalised plant of
    :func:`design_plant` (x' = A x + B1 w + B2 u, z = C1 x + D12 u,
    y = C2 x + D21 w).

    * ``method="h2syn"``: ``control.h2syn`` (slycot SB10HD).
    * ``method="lqg"``: the separation principle with two Riccati equations,
      ``control.lqr(A, B2, C1^T C1, D12^T D12, C1^T D12)`` (the cross term
      is zero for this plant, whose z rows weight either signals or forces,
      so it is left out: SB02MD instead of SG02AD, which flags the
      70-state plant as badly scaled for some weights) for the state
      gain K_x and ``control.lqe(A, B1, C2, I, D21 D21^T)`` for the Kalman
      gain L (the road noise enters through B1 only and the sensor noise
      through D21 only, so B1 D21^T = 0), giving

          x_hat' = (A - B2 K_x - L C2) x_hat + L y,   u = -K_x x_hat.

    Both are the same optimum; their costs agree to rounding on the
    canonical car.

    Parameters
    ----------
    v : Vehicle
    road : Road
    speed : float
        Design speed [m/s].
    weights : H2Weights
    method : {"h2syn", "lqg"}
    sys : control.StateSpace, optional
        The design model (default ``hisride.lti(v, actuators=True)``).
    measurements : sequence of str
    plant : DesignPlant, optional
        A generalised plant from :func:`design_plant` to reuse (then ``road``,
        ``speed``, ``weights``, ``sys`` and ``measurements`` are its own).

    Raises
    ------
    ModelError
        If the synthesis fails or the closed loop is unstable.
    """
    if method not in ("h2syn", "lqg"):
        raise ParameterError("method", method, "must be 'h2syn' or 'lqg'")
    if plant is None:
        plant = design_plant(v, road, speed, weights, sys, measurements)
    elif not isinstance(plant, DesignPlant):
        raise ParameterError("plant", plant, "must be a DesignPlant from design_plant()")
    parts = plant.parts()
    a, b1, b2, c1, c2, _, d12, d21, _ = parts
    kx = ell = None
    try:
        if method == "h2syn":
            k = control.h2syn(plant.system, plant.n_y, plant.n_u)
            ak, bk, ck, dk = (np.asarray(m) for m in (k.A, k.B, k.C, k.D))
        else:
            cross = c1.T @ d12
            if np.any(cross):
                kx, _, _ = control.lqr(a, b2, c1.T @ c1, d12.T @ d12, cross)
            else:   # the standard Riccati equation (SB02MD): better conditioned than SG02AD
                kx, _, _ = control.lqr(a, b2, c1.T @ c1, d12.T @ d12)
            ell, _, _ = control.lqe(a, b1, c2, np.eye(b1.shape[1]), d21 @ d21.T)
            kx, ell = np.asarray(kx), np.asarray(ell)
            ak, bk, ck = a - b2 @ kx - ell @ c2, ell, -kx
            dk = np.zeros((plant.n_u, plant.n_y))
    except (ArithmeticError, ValueError, control.ControlSlycot) as err:
        raise ModelError(f"H2 synthesis ({method}) failed for vehicle {v.name!r} at "
                         f"{plant.speed:g} m/s: {err}") from None
    except Exception as err:  # slycot's own errors and warnings-as-errors
        if type(err).__module__.startswith("slycot"):
            raise ModelError(f"H2 synthesis ({method}) failed for vehicle {v.name!r} at "
                             f"{plant.speed:g} m/s: {str(err).strip()}") from None
        raise
    acl, bcl, ccl = _lfc(parts, ak, bk, ck, dk)
    if np.max(np.linalg.eigvals(acl).real) >= 0:
        raise ModelError(f"the {method} closed loop is unstable")
    p = linalg.solve_continuous_lyapunov(acl, -bcl @ bcl.T)
    cost = float(np.trace(ccl @ p @ ccl.T))
    meas = list(plant.measurements)
    hp = _velocity_highpass(meas, plant.highpass_hz)
    sensed = [f"{m}_ac" if hp is not None and m in hp.input_labels else m for m in meas]
    controller = control.ss(ak, bk, ck, dk, inputs=sensed, outputs=list(ACTUATOR_INPUTS),
                            states=[f"k{i}" for i in range(ak.shape[0])], name=method)
    if hp is not None:      # the sensors' high-pass is part of the law: it takes the signals
        ic = control.interconnect([hp, controller], inplist=meas, outlist=list(ACTUATOR_INPUTS),
                                  check_unused=False)
        controller = control.ss(ic.A, ic.B, ic.C, ic.D, inputs=meas,
                                outputs=list(ACTUATOR_INPUTS), states=list(ic.state_labels),
                                name=method)
    car = lti(v, actuators=True) if sys is None else sys
    poles = control.poles(closed_loop(v, controller, sys=car))
    if np.max(poles.real) >= 0:
        raise ModelError(f"the {method} controller does not stabilise the car's LTI model "
                         f"(max Re(pole) = {np.max(poles.real):.3g} 1/s)")
    return ActiveDesign(controller, method, cost, np.asarray(poles), plant, kx, ell)


# ---------------------------------------------------------------------------
# Closed-loop evaluation
# ---------------------------------------------------------------------------

def closed_loop(v: Vehicle, controller: control.StateSpace, sys: control.StateSpace | None = None,
                weighted: bool = True) -> control.StateSpace:
    """The car's LTI model with the controller in the loop.

    ::

        xi, xidot --> [vehicle] --y--> [K] --u_l, u_r--+
                        ^    +--> outputs               |
                        +-------------------------------+

    Parameters
    ----------
    v : Vehicle
    controller : control.StateSpace
        u = K(s) y.
    sys : control.StateSpace, optional
        The car with actuators (default ``hisride.lti(v, actuators=True)``).
    weighted : bool
        Add the ISO 2631-1 weighted accelerations ``bounce_acc_wk``,
        ``roll_acc_we`` (default True).

    Returns
    -------
    control.StateSpace
        Inputs :data:`hisride.statespace.ROAD_INPUTS`; outputs
        :data:`hisride.ride.RMS_KEYS` (or the unweighted ones), ``u_l, u_r``
        [N] and ``edot_l, edot_r`` [m/s].
    """
    check_vehicle(v)
    k = _check_controller(controller)
    plant = lti(v, actuators=True) if sys is None else _check_plant(sys)
    outs = [o for o in RMS_KEYS if weighted or o not in WEIGHTED]
    if weighted:     # two blocks, not four: interconnect's cost grows with the blocks
        plant = weighted_vehicle(v, plant, inputs=plant.input_labels,
                                 outputs=list(plant.output_labels) + list(WEIGHTED))
    outs = outs + list(ACTUATOR_INPUTS) + ["edot_l", "edot_r"]
    try:
        return control.interconnect([plant, k], inplist=list(ROAD_INPUTS), outlist=outs,
                                    inputs=list(ROAD_INPUTS), outputs=outs,
                                    name=safe_name(f"cl_{v.name}_{k.name}"),
                                    check_unused=False)
    except RuntimeError as err:
        if "algebraic loop" not in str(err):
            raise
        raise ModelError(f"controller {k.name!r} with feedthrough (D != 0) and the model "
                         f"{plant.name!r}, which has feedthrough from u_l, u_r to the signals "
                         "it measures, form an algebraic loop (a reduced model's residualised "
                         "modes leave some): use the full model, lti(car, actuators=True)") \
            from None


@dataclass(frozen=True)
class ClosedLoopRMS:
    """Ride table of a closed loop: ``values[speed][key]``.

    Attributes
    ----------
    method : str
        ``"quadrature"`` (exact model) or ``"h2"`` (LTI model).
    band_hz : tuple of float
    road : Road
    speeds : tuple of float
        [m/s]
    values : dict
        {speed: {key: value}} for :data:`hisride.ride.RMS_KEYS` (RMS, SI) and
        :data:`ACTUATOR_KEYS` (RMS force [N], mean power [W]).
    poles : ndarray
        Closed-loop poles of the LTI model [rad/s] (checked stable).
    """

    method: str
    band_hz: tuple
    road: Road
    speeds: tuple
    values: dict
    poles: np.ndarray = field(repr=False)

    def as_dict(self) -> dict:
        """JSON form: {"method", "band_hz", "road", "speeds": {f"{v:g}": {key: value}}}."""
        return {"method": self.method, "band_hz": list(self.band_hz),
                "road": self.road.as_dict(),
                "speeds": {f"{s:g}": dict(self.values[s]) for s in self.speeds}}


def _signal_rows(v: Vehicle, s: np.ndarray, names) -> tuple[np.ndarray, np.ndarray]:
    """Measured signals y = C_y(s) Y + E_y(s) xi of the exact model, (n, m, 4), (n, m, 2)."""
    n = s.size
    b = v.body.half_spacing
    lrows = strut_rows(b)
    cy = np.zeros((n, len(names), 4), dtype=complex)
    ey = np.zeros((n, len(names), 2), dtype=complex)
    dof = {"y_wl": 0, "y_wr": 1, "y": 2, "theta": 3}
    for i, name in enumerate(names):
        base = name.replace("dot", "") if name.endswith(("dot_wl", "dot_wr")) or name in (
            "ydot", "thetadot") else None
        if name in dof:
            cy[:, i, dof[name]] = 1
        elif base in dof:
            cy[:, i, dof[base]] = s
        elif name in ("e_l", "e_r", "deflection_left", "deflection_right"):
            cy[:, i] = lrows[0 if name in ("e_l", "deflection_left") else 1]
        elif name in ("edot_l", "edot_r"):
            cy[:, i] = s[:, None] * lrows[0 if name == "edot_l" else 1]
        elif name in ("bounce_acc", "roll_acc"):
            cy[:, i, 2 if name == "bounce_acc" else 3] = s ** 2
        elif name in ("ydot_bl", "ydot_br"):
            cy[:, i, 2] = s
            cy[:, i, 3] = s * (b if name == "ydot_bl" else -b)
        else:  # tyre forces: (k_t + c_t s) (xi - y_w)
            j = 0 if name == "tyre_force_left" else 1
            corner = v.left if j == 0 else v.right
            tyre = corner.tyre_stiffness + corner.tyre_damping * s
            cy[:, i, j] = -tyre
            ey[:, i, j] = tyre
    return cy, ey


def _exact_response(v: Vehicle, k: control.StateSpace, f: np.ndarray):
    """Closed-loop FRFs of the exact model per unit road height (left, right).

    At s = j 2 pi f, with u = K(s) (C_y Y + E_y xi)::

        [D(s) - L^T K(s) C_y(s)] Y = [F(s) + L^T K(s) E_y(s)] xi

    Returns (H of :data:`hisride.vehicle.OUTPUTS` (n, 6, 2), u (n, 2, 2),
    edot (n, 2, 2)).
    """
    s = 2j * np.pi * f
    lrows = strut_rows(v.body.half_spacing)
    cy, ey = _signal_rows(v, s, list(k.input_labels))
    kk = freqresp(k, 2 * np.pi * f) if k.nstates else np.broadcast_to(
        np.asarray(k.D, dtype=complex), (f.size, 2, len(k.input_labels)))
    lk = np.einsum("ji,njm->nim", lrows, kk)                        # L^T K (n, 4, m)
    lhs = dynamic_stiffness(v, s) - lk @ cy
    rhs = road_forcing(v, s) + lk @ ey
    y = np.linalg.solve(lhs, rhs)                                    # (n, 4, 2)
    u = kk @ (cy @ y + ey)                                           # (n, 2, 2)
    edot = s[:, None, None] * np.einsum("ji,nik->njk", lrows, y)
    return outputs_from_frf(v, s, y), u, edot


def _quadrature(v, k, road, speeds, band, poles) -> dict:
    """The ride table of every speed by one adaptive quadrature: the speeds
    share the nodes, so the exact closed loop is solved once per frequency
    (the panels are bisected until every speed's every column converges);
    the LTI closed loop's pole frequencies are panel edges (a controller
    holding a road filter has poles of a few mHz)."""
    lo, hi = band
    idx = {o: i for i, o in enumerate(OUTPUTS)}
    n_cols = len(RMS_KEYS) + 6

    def integrand(f):
        h, u, edot = _exact_response(v, k, f)
        wk2, we2 = weighting_abs("Wk", f) ** 2, weighting_abs("We", f) ** 2
        cols = []
        for speed in speeds:
            sx = spectral_matrix(road, f, speed, v.body.track_width)
            auto = lambda x: np.einsum("nij,njk,nik->ni", np.conj(x), sx, x).real  # noqa: E731
            sh, su, se = auto(h), auto(u), auto(edot)
            cross = np.einsum("nij,njk,nik->ni", np.conj(u), sx, edot).real     # Re S_u,edot
            bound = np.sqrt(np.maximum(su * se, 0.0))                          # |cross| <= bound
            cols += [sh[:, idx["bounce_acc"]] * wk2, sh[:, idx["roll_acc"]] * we2]
            cols += [sh[:, idx[key]] for key in RMS_KEYS[2:]]
            # cross + 2 bound lies in [bound, 3 bound]: never a cancellation near zero
            cols += [su[:, 0], su[:, 1], cross[:, 0] + 2 * bound[:, 0],
                     cross[:, 1] + 2 * bound[:, 1], bound[:, 0], bound[:, 1]]
        return np.column_stack(cols)

    bps = list(np.linspace(lo, hi, 9)[1:-1])
    with np.errstate(all="ignore"):   # a force ~ body velocity: PSD ~ f^-1/2 near 0 Hz
        ms, _ = adaptive_quad_psd(integrand, lo, hi, rtol=1e-5, breakpoints=bps,
                                  features=np.unique(np.abs(poles) / (2 * np.pi)))
    out = {}
    for j, speed in enumerate(speeds):
        m = ms[j * n_cols:(j + 1) * n_cols]
        rms = [math.sqrt(max(x, 0.0)) for x in m[:len(RMS_KEYS) + 2]]
        power = [m[-4] - 2 * m[-2], m[-3] - 2 * m[-1]]
        out[speed] = dict(zip(RMS_KEYS + ACTUATOR_KEYS, rms + power))
    return out


#: Relative move of the road poles that :func:`_h2_modal` averages over when
#: the loop shares them.
_POLE_NUDGE = 1e-5


def _h2_modal(cl, road: Road, v: Vehicle, speed: float, band):
    """:func:`_h2` by the modal expansion of the closed loop behind the road
    filters (:func:`hisride.car.h2.road_residues`): the same rational system
    and band, milliseconds per speed."""
    from .car.h2 import road_residues
    from .car.modal_h2 import band_covariance
    inputs = [("xi_l", "xidot_l", 1.0, 0.0), ("xi_r", "xidot_r", -1.0, 0.0)]
    lab = cl.outputs
    keys = list(RMS_KEYS) + list(ACTUATOR_INPUTS)
    a = [lab.index(k) for k in keys] + [lab.index(u) for u in ACTUATOR_INPUTS]
    b = [lab.index(k) for k in keys] + [lab.index(f"edot_{s[0]}") for s in ("left", "right")]

    def cov_at(scale):
        lam, res, delays = road_residues(cl, road, v.body.track_width, speed, inputs,
                                         road_fit(speed, band), pole_scale=scale)
        return band_covariance(lam, res, delays,
                               (2 * math.pi * band[0], 2 * math.pi * band[1]), (a, b))

    try:
        cov = cov_at(1.0)
    except ModelError:
        # A controller designed at this speed holds the road filter, so the loop
        # behind the road has double poles.  The covariance is smooth in the road
        # poles: the mean of two scalings 1 +- delta is the limit to O(delta^2)
        # (1e-10), and the residues' growth ~ 1/delta costs ~eps/delta (1e-11).
        cov = 0.5 * (cov_at(1.0 + _POLE_NUDGE) + cov_at(1.0 - _POLE_NUDGE))
    out = {key: math.sqrt(max(cov[i], 0.0)) for i, key in enumerate(RMS_KEYS)}
    n = len(RMS_KEYS)
    for j, side in enumerate(("left", "right")):
        out[f"force_{side}"] = math.sqrt(max(cov[n + j], 0.0))
        out[f"power_{side}"] = float(cov[len(keys) + j])
    return out


def _h2(cl: control.StateSpace, road: Road, v: Vehicle, speed: float, band):
    rb = road_block(road, v.body.track_width, speed, **road_fit(speed, band))
    sys = control.interconnect([rb, cl], inplist=["w_in", "w_anti"],
                               outlist=list(cl.output_labels), check_unused=False)
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    if np.any(d != 0):
        raise ModelError("the closed loop has feedthrough from the road noise: infinite variance")
    p = band_gramian(a, b, band)
    cov = c @ p @ c.T
    lab = list(cl.output_labels)
    out = {key: math.sqrt(max(cov[lab.index(key), lab.index(key)], 0.0)) for key in RMS_KEYS}
    for j, side in enumerate(("left", "right")):
        iu, ie = lab.index(ACTUATOR_INPUTS[j]), lab.index(f"edot_{side[0]}")
        out[f"force_{side}"] = math.sqrt(max(cov[iu, iu], 0.0))
        out[f"power_{side}"] = float(cov[iu, ie])
    return out


def closed_loop_rms(v: Vehicle, controller: control.StateSpace, road: Road, speeds,
                    band_hz=(0.0, 20.0), method: str = "quadrature",
                    sys: control.StateSpace | None = None) -> ClosedLoopRMS:
    """Ride table of a linear controller on the car, per speed.

    Parameters
    ----------
    v : Vehicle
    controller : control.StateSpace
        u = K(s) y: inputs among :data:`MEASURABLE`, outputs ``u_l, u_r`` [N].
    road : Road
    speeds : sequence of float
        [m/s]
    band_hz : (float, float)
        Band [Hz], finite.
    method : {"quadrature", "h2"}
        ``"quadrature"`` (default): the exact model, closed algebraically at
        each frequency s = j 2 pi f,

            [D(s) - L^T K(s) C_y(s)] Y = [F(s) + L^T K(s) E_y(s)] xi,
            u = K(s) [C_y(s) Y + E_y(s) xi],

        with D the exact dynamic stiffness
        (:func:`hisride.vehicle.dynamic_stiffness`), F the road forcing
        (:func:`hisride.vehicle.road_forcing`), L the strut rows, K(s) the
        controller's frequency response and C_y, E_y the measured signals'
        rows (e.g. ydot_bl = s (y + b theta)); the outputs H (eq. 6), the
        one-sided PSDs S = H^* S_xi H^T (:func:`hisride.road.spectral_matrix`,
        ISO weightings |W|^2 on the accelerations) and the cross-PSD of u and
        edot are integrated by :func:`hisride.ride.adaptive_quad_psd` (all
        speeds on shared nodes; from 0 Hz in f = f_s t^2, since a force or a
        travel that follows the road's velocity has a PSD ~ f^-1/2 there; the
        LTI loop's pole frequencies as panel edges; rtol 1e-5;
        the power as the integral of Re S_u,edot + 2 sqrt(S_uu S_ee), which
        lies between 1 and 3 times sqrt(S_uu S_ee), less twice that of
        sqrt(S_uu S_ee), so it is accurate relative to RMS(u) RMS(edot) and
        never a cancellation near zero).  ``"h2"``: the LTI closed loop of
        :func:`closed_loop` behind the road shaping filters, band-limited:
        mean squares diag(C P C^T) and mean power C_u P C_edot^T of the band
        Gramian P, computed by the modal expansion of the closed loop
        (:func:`hisride.car.modal_h2.band_covariance`; the closed loop in
        modal form once for every speed; a controller designed at that speed
        holds the road's filter, and the double poles are taken as the limit
        of the road poles moved by 1e-5 either side) or, when its
        eigenvectors are ill conditioned, by :func:`hisride.ride.band_gramian`.
    sys : control.StateSpace, optional
        The car's LTI model with actuators (default
        ``hisride.lti(v, actuators=True, band_hz=band_hz)``), used by
        ``"h2"`` and, by both methods, for the stability check.

    Returns
    -------
    ClosedLoopRMS
        ``values[speed]`` holds :data:`hisride.ride.RMS_KEYS` and
        :data:`ACTUATOR_KEYS`.  Road response only (noise-free sensors).

    Raises
    ------
    ModelError
        If the closed loop of the LTI model is unstable (the exact model's
        stability is not checked separately; the two agree within the LTI
        model's 1 % accuracy).
    """
    check_vehicle(v)
    k = _check_controller(controller)
    check_road(road)
    speeds = check_speeds(speeds)
    lo, hi = check_band(band_hz, finite="(the band of the quadrature)")
    if method not in ("quadrature", "h2"):
        raise ParameterError("method", method, "must be 'quadrature' or 'h2'")
    plant = lti(v, actuators=True, band_hz=(lo, hi)) if sys is None else _check_plant(sys)
    cl = closed_loop(v, k, sys=plant)
    a = np.asarray(cl.A)
    # the H2 route's modal form needs the eigenvectors too; quadrature only the poles
    eig = np.linalg.eig(a) if method == "h2" else None
    poles = eig[0] if eig is not None else np.linalg.eigvals(a)
    if poles.size and np.max(poles.real) >= 0:
        raise ModelError(f"the closed loop of {v.name!r} with controller {k.name!r} is "
                         f"unstable (max Re(pole) = {np.max(poles.real):.3g} 1/s)")
    values = {}
    modal = None
    if method == "h2":
        from .car.h2 import MODAL_COND_LIMIT, ModalPlant
        modal = ModalPlant(cl, eig)   # stable: checked above
        if modal.cond > MODAL_COND_LIMIT:
            modal = None         # nearly defective: the Gramian's matrix-log path
    quad = _quadrature(v, k, road, speeds, (lo, hi), poles) if method == "quadrature" else None
    for speed in speeds:
        if quad is not None:
            values[speed] = quad[speed]
        else:
            values[speed] = (_h2_modal(modal, road, v, speed, (lo, hi)) if modal is not None
                             else _h2(cl, road, v, speed, (lo, hi)))
        bad = [key for key, x in values[speed].items() if not math.isfinite(x)]
        if bad:
            raise ModelError(f"non-finite {', '.join(bad)} at {speed:g} m/s")
    return ClosedLoopRMS(method, (lo, hi), road, speeds, values, poles)


# ---------------------------------------------------------------------------
# Semi-active: clipped optimal, by simulation
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class SemiActiveSimulation:
    """A time-domain simulation of the clipped-optimal (or unclipped LQG) law.

    Attributes
    ----------
    t : ndarray
        Time [s] (one period of the periodic road, in steady state).
    outputs : dict
        {key: ndarray} for :data:`hisride.ride.RMS_KEYS`, ``u_l, u_r`` [N]
        (applied forces) and ``edot_l, edot_r`` [m/s].
    clipped : bool
    fs : float
        [Hz]
    """

    t: np.ndarray
    outputs: dict = field(repr=False)
    clipped: bool
    fs: float

    def rms(self) -> dict:
        """Sample RMS of :data:`hisride.ride.RMS_KEYS`, RMS force and mean power
        u edot per side (keys as :func:`closed_loop_rms`)."""
        o = self.outputs
        out = {k: float(np.sqrt(np.mean(o[k] ** 2))) for k in RMS_KEYS}
        for j, side in enumerate(("left", "right")):
            u, e = o[ACTUATOR_INPUTS[j]], o[f"edot_{side[0]}"]
            out[f"force_{side}"] = float(np.sqrt(np.mean(u ** 2)))
            out[f"power_{side}"] = float(np.mean(u * e))
        return out


def simulate_clipped(v: Vehicle, design: ActiveDesign, road: Road, speed: float,
                     duration: float, fs: float, rng: np.random.Generator, clip: bool = True,
                     sys: control.StateSpace | None = None) -> SemiActiveSimulation:
    """Simulate the clipped-optimal semi-active law on a random road.

    The LQG design's observer runs on the *applied* force and its state
    feedback gives the desired force; the damper applies it only when it
    dissipates::

        x_hat' = A x_hat + B2 u + L (y - C2 x_hat),   u*_j = -(K_x x_hat)_j,
        u_j = u*_j  if u*_j edot_j <= 0  else 0.

    The law is nonlinear, so its RMS comes from this simulation, not from
    :func:`closed_loop_rms`.  The car (``sys``), its ISO weightings and the
    observer are one linear system with inputs (xi, xidot, u), discretised
    with a zero-order hold at ``fs``; u is held over each sample and decided
    from the state at its start (the measured signals have no feedthrough
    from u).  The road (:func:`hisride.road.profiles`, periodic, up to
    20 Hz) is played twice and the second period kept.  With ``clip=False``
    the same loop is the linear LQG, whose RMS can be checked against
    :func:`closed_loop_rms`.

    Parameters
    ----------
    v : Vehicle
    design : ActiveDesign
        From ``h2_design(..., method="lqg")``.
    road : Road
    speed : float
        [m/s]
    duration : float
        Road record length [s].
    fs : float
        Sampling rate [Hz] (>= 20 x 20 Hz keeps the hold's error small).
    rng : numpy.random.Generator
        The road's only source of randomness.
    clip : bool
        Apply the dissipativity clip (default True).
    sys : control.StateSpace, optional
        The car with actuators (default ``hisride.lti(v, actuators=True)``).
    """
    check_vehicle(v)
    check_road(road)
    speed = check_speed(speed)
    if not isinstance(design, ActiveDesign) or design.state_gain is None:
        raise ParameterError("design", design, "must be an ActiveDesign from "
                             "h2_design(..., method='lqg') (its observer is needed)")
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng", rng, "must be a numpy.random.Generator (seeded)")
    for name, x in (("duration", duration), ("fs", fs)):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not x > 0 \
                or not math.isfinite(x):
            raise ParameterError(name, x, "must be a finite number > 0")
    plant = lti(v, actuators=True) if sys is None else _check_plant(sys)
    meas = list(design.plant.measurements)
    outs = list(RMS_KEYS) + ["edot_l", "edot_r"] + meas
    car = weighted_vehicle(v, plant, inputs=list(ROAD_INPUTS) + list(ACTUATOR_INPUTS),
                           outputs=outs)
    hp = _velocity_highpass(meas, design.plant.highpass_hz)
    if hp is not None:      # the observer reads what the design's sensors give
        sensed = [f"{m}_ac" if m in hp.input_labels else m for m in meas]
        outs = list(RMS_KEYS) + ["edot_l", "edot_r"] + sensed
        ins = list(ROAD_INPUTS) + list(ACTUATOR_INPUTS)
        ic = control.interconnect([car, hp], inplist=ins, outlist=outs, check_unused=False)
        car = control.ss(ic.A, ic.B, ic.C, ic.D, inputs=ins, outputs=outs)
        meas = sensed
    a, _, b2, _, c2, _, _, _, _ = design.plant.parts()
    kx, ell = design.state_gain, design.observer_gain
    ap, bp, cp, dp = (np.asarray(m) for m in (car.A, car.B, car.C, car.D))
    n_p, n_o = ap.shape[0], a.shape[0]
    iy = [outs.index(m) for m in meas]
    cy, dy = cp[iy], dp[iy]
    if np.any(dy[:, 4:] != 0):
        raise ModelError("a measured signal has feedthrough from u")
    # x = [x_car, x_hat]; inputs r = [xi, xidot], u
    a_big = np.block([[ap, np.zeros((n_p, n_o))], [ell @ cy, a - ell @ c2]])
    b_big = np.block([[bp[:, :4], bp[:, 4:]], [ell @ dy[:, :4], b2]])
    dt = 1.0 / fs
    m = np.zeros((a_big.shape[0] + 6, a_big.shape[0] + 6))
    m[:a_big.shape[0], :a_big.shape[0]] = a_big * dt
    m[:a_big.shape[0], a_big.shape[0]:] = b_big * dt
    e = linalg.expm(m)
    ad, bd = e[:a_big.shape[0], :a_big.shape[0]], e[:a_big.shape[0], a_big.shape[0]:]
    t, xi, xidot = profiles(road, v.body.track_width, speed, duration, fs, rng, 20.0)
    r = np.vstack([xi, xidot])
    r2 = np.hstack([r, r])
    n = r2.shape[1]
    ie = [outs.index("edot_l"), outs.index("edot_r")]
    ce = np.hstack([cp[ie], np.zeros((2, n_o))])
    de = dp[ie][:, :4]
    cu = np.hstack([np.zeros((2, n_p)), -kx])
    bdr, bdu = bd[:, :4], bd[:, 4:]
    x = np.zeros(a_big.shape[0])
    xs = np.empty((n, x.size))
    us = np.empty((n, 2))
    drive = (bdr @ r2).T
    ed_r = (de @ r2).T
    for i in range(n):
        xs[i] = x
        u = cu @ x
        if clip:
            ed = ce @ x + ed_r[i]
            u = np.where(u * ed <= 0.0, u, 0.0)
        us[i] = u
        x = ad @ x + drive[i] + bdu @ u
    keep = slice(t.size, n)
    y = xs[keep, :n_p] @ cp.T + r2[:, keep].T @ dp[:, :4].T + us[keep] @ dp[:, 4:].T
    outputs = {k: y[:, outs.index(k)] for k in RMS_KEYS + ("edot_l", "edot_r")}
    outputs["u_l"], outputs["u_r"] = us[keep, 0], us[keep, 1]
    return SemiActiveSimulation(t, outputs, clip, float(fs))
