"""The clipped-optimal semi-active law, by simulation."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy import linalg

from ..errors import ModelError, ParameterError
from ..params import Vehicle
from ..ride import RMS_KEYS, check_road, weighted_vehicle
from ..road import Road, check_speed, profiles
from ..statespace import ACTUATOR_INPUTS, ROAD_INPUTS, lti
from ..vehicle import check_vehicle
from .design import ActiveDesign, _velocity_highpass
from .evaluation import _check_plant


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
    hp, sensed = _velocity_highpass(meas, design.plant.highpass_hz)
    if hp is not None:      # the observer reads what the design's sensors give
        outs = list(RMS_KEYS) + ["edot_l", "edot_r"] + sensed
        ins = list(ROAD_INPUTS) + list(ACTUATOR_INPUTS)
        car = control.ss(control.interconnect([car, hp], inplist=ins, outlist=outs, inputs=ins,
                                              outputs=outs, check_unused=False))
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
