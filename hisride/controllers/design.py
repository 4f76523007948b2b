"""The H2 / LQG active suspension: the cost's weights, the generalised plant
and the synthesis by ``control.h2syn`` or ``control.lqr`` + ``control.lqe``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy import linalg

from ..errors import ModelError, ParameterError
from ..params import Vehicle, safe_name
from ..ride import band_gramian, check_road, weighted_blocks
from ..road import Road, check_speed, road_block
from ..statespace import ACTUATOR_INPUTS, lti
from ..vehicle import check_vehicle
from .evaluation import _check_plant, closed_loop, road_fit
from .laws import DEFAULT_MEASUREMENTS, _check_inputs, _gain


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
    with velocity sensors that see DC (``velocity_highpass_hz=0``; the
    numbers of this paragraph) the optimum then puts a negative static
    spring across the struts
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
    agree within 0.6 % on every key at 10-30 m/s.  The static extension
    gain is then a softening 6.7 kN/m per strut in bounce (the passive
    springs, 16.6 kN/m, still hold the car); with the high-pass alone
    (``travel_quasistatic=0``) the design no longer fights the long waves
    either (10.3 mm travel on the exact and the LTI model alike).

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
    """(block, sensed): s / (s + w_h), w_h = 2 pi hz, on each absolute velocity
    among ``meas`` (output ``<name>_ac``), None when there is none or hz = 0;
    and the signals the sensors give, ``meas`` with those renamed."""
    names = [n for n in meas if n in _ABSOLUTE_VELOCITIES] if hz > 0 else []
    sensed = [f"{n}_ac" if n in names else n for n in meas]
    if not names:
        return None, sensed
    wh, k = 2 * np.pi * hz, len(names)
    return control.ss(-wh * np.eye(k), np.eye(k), -wh * np.eye(k), np.eye(k), inputs=names,
                      outputs=[f"{n}_ac" for n in names], states=[f"{n}_ac_x" for n in names],
                      name="velocity_highpass"), sensed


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
    car = weighted_blocks(v, plant)                     # the plant and Wk, We
    # the passive car (u = 0) at this speed: the normalisers, full band
    passive_sys = control.interconnect([rb, *car], inplist=["w_in", "w_anti"],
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
    hp, sensed = _velocity_highpass(meas, weights.velocity_highpass_hz)
    if hp is not None:
        blocks.append(hp)
    sensors = control.ss(np.zeros((0, 0)), np.zeros((0, 2 * n_y)), np.zeros((n_y, 0)),
                         np.hstack([np.eye(n_y), np.diag(noise)]),
                         inputs=sensed + [f"n_{m}" for m in meas],
                         outputs=[f"m_{m}" for m in meas], name="sensors")
    w_names = ["w_in", "w_anti"] + [f"n_{m}" for m in meas]
    inputs = w_names + list(ACTUATOR_INPUTS)
    outputs = z_names + [f"m_{m}" for m in meas]
    g = control.interconnect([rb, *car, *blocks, regulated, sensors], inplist=inputs,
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
    hp, sensed = _velocity_highpass(meas, plant.highpass_hz)
    controller = control.ss(ak, bk, ck, dk, inputs=sensed, outputs=list(ACTUATOR_INPUTS),
                            states=[f"k{i}" for i in range(ak.shape[0])], name=method)
    if hp is not None:      # the sensors' high-pass is part of the law: it takes the signals
        controller = control.ss(control.interconnect(
            [hp, controller], inplist=meas, outlist=list(ACTUATOR_INPUTS), inputs=meas,
            outputs=list(ACTUATOR_INPUTS), name=method, check_unused=False))
    car = lti(v, actuators=True) if sys is None else sys
    poles = control.poles(closed_loop(v, controller, sys=car))
    if np.max(poles.real) >= 0:
        raise ModelError(f"the {method} controller does not stabilise the car's LTI model "
                         f"(max Re(pole) = {np.max(poles.real):.3g} 1/s)")
    return ActiveDesign(controller, method, cost, np.asarray(poles), plant, kx, ell)
