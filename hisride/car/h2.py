"""RMS of any car by band-limited H2 norms, the axle delay by a rational approximant.

The rear wheels run on the front wheels' paths, so the rear road is the front
road (x_f - x_r) / V later.  The delay e^(-s tau) is not rational; it is
applied to the two white noises that drive the rear copy of the two-track
road filter (F and the delay commute, and the delay is a scalar all-pass)::

    w_in, w_anti --> [road F] ----------------> xi_fl, xi_fr (+ rates)
         |                                                    --> [car] --> [ISO weightings] --> RMS keys
         +--> [delay D(s)] --> [road F copy] --> xi_rl, xi_rr (+ rates)

D(s) is a cascade of m [4/4] Pade sections whose delays tau_i sum to tau
and are spread by +-20 % (distinct poles keep the state matrix
diagonalisable for the band Gramian); each section is all-pass, so |D| = 1
exactly and only its phase errs.  The [4/4] phase error is about
(4!)^2 / (8! 9!) x^9 at x = omega tau_i, so m is the smallest count for which
the error at the band edge stays below ``tol`` (default 1e-4).  The RMS is
then :func:`hisride.rms_h2` of the whole system over the band
(Gawronski's frequency-limited Gramian), the same question quadrature
answers (:func:`hisride.car.ride.car_rms_quadrature`).
"""

from __future__ import annotations

import math

import control
import numpy as np

from ..errors import ParameterError
from ..iso2631 import weighting_block
from ..params import safe_name
from ..ride import check_road, rms_h2
from ..road import check_speed, fit_band_for, road_block
from ..vehicle import check_band
from .lti import car_lti
from .mechanics import geometry
from .model import check_car
from .params import Car
from .ride import car_rms_keys

__all__ = ["delay_sections", "delay_block", "car_ride_system", "car_rms_h2", "PADE_ORDER"]

#: Order of each Pade section of the delay.
PADE_ORDER = 4
_SPREAD = 0.2


def delay_sections(tau: float, f_max_hz: float, tol: float = 1e-4) -> np.ndarray:
    """The section delays tau_i [s] (summing to ``tau``) of :func:`delay_block`."""
    if not (math.isfinite(tau) and tau >= 0):
        raise ParameterError("tau", tau, "must be a finite delay >= 0 [s]")
    if tau == 0:
        return np.zeros(0)
    n = PADE_ORDER
    const = math.factorial(n) ** 2 / (math.factorial(2 * n) * math.factorial(2 * n + 1))
    x_max = (tol / const) ** (1 / (2 * n + 1))            # per-section omega tau bound
    x = 2 * math.pi * f_max_hz * tau
    m = max(1, math.ceil(x * (1 + _SPREAD) / x_max))
    spread = np.linspace(1 - _SPREAD, 1 + _SPREAD, m) if m > 1 else np.ones(1)
    return tau * spread / spread.sum()


def _pade_section(tau: float):
    num, den = control.pade(tau, PADE_ORDER)
    sec = control.ss(control.tf(num, den))
    return tuple(np.asarray(x, dtype=float) for x in (sec.A, sec.B, sec.C, sec.D))


def delay_block(tau: float, f_max_hz: float, inputs, outputs, tol: float = 1e-4,
                name: str = "delay") -> control.StateSpace:
    """A stable all-pass approximant of e^(-s tau) on each channel (module
    docstring), accurate in phase to ``tol`` rad up to ``f_max_hz``."""
    taus = delay_sections(tau, f_max_hz, tol)
    a, b, c, d = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for t in taus:
        sa, sb, sc, sd = _pade_section(t)
        n, k = a.shape[0], sa.shape[0]
        a = np.block([[a, np.zeros((n, k))], [sb @ c, sa]])
        b = np.vstack([b, sb @ d])
        c = np.hstack([sd @ c, sc])
        d = sd @ d
    channels = len(inputs)
    eye = np.eye(channels)
    return control.ss(np.kron(eye, a), np.kron(eye, b), np.kron(eye, c), np.kron(eye, d),
                      inputs=list(inputs), outputs=list(outputs), name=name)


def _paths(car: Car):
    """(front-left, front-right, rear-left, rear-right) corner names, checking that the
    rear wheels run on the front wheels' paths."""
    if len(car.corners) != 4 or not (car.has_roll and car.has_pitch):
        raise ParameterError("car", car.name, "must have four corners on two axles and two "
                             "sides for the H2 route (use car_rms_quadrature)")
    cs = sorted(car.corners, key=lambda c: (-c.x, -c.y))
    fl, fr, rl, rr = cs
    if not (fl.x == fr.x and rl.x == rr.x and fl.y == rl.y and fr.y == rr.y and fl.y > fr.y):
        raise ParameterError("car.corners", [(c.name, c.x, c.y) for c in car.corners],
                             "must be a rectangle (rear wheels on the front wheels' paths) "
                             "for the H2 route; use car_rms_quadrature")
    return fl, fr, rl, rr


def _renamed(block, inputs, outputs, name):
    return control.ss(block.A, block.B, block.C, block.D, inputs=inputs, outputs=outputs,
                      name=name)


def car_ride_system(car: Car, road, speed: float, sys=None, band_hz=(0.0, 20.0),
                    tol: float = 1e-4) -> control.StateSpace:
    """Road filters, axle delay, the car's LTI model and the ISO 2631-1 weightings
    in one LTI system driven by unit white noise (``w_in``, ``w_anti``), outputs
    :func:`hisride.car.ride.car_rms_keys`."""
    check_car(car)
    check_road(road)
    speed = check_speed(speed)
    lo, hi = check_band(band_hz, finite="for the axle delay's approximant")
    fl, fr, rl, rr = _paths(car)
    track = fl.y - fr.y
    fit = fit_band_for(speed, (lo, hi))
    base = road_block(road, track, speed, **fit)
    front = _renamed(base, ["w_in", "w_anti"],
                     [f"xi_{fl.name}", f"xi_{fr.name}", f"xidot_{fl.name}", f"xidot_{fr.name}"],
                     "road_front")
    rear = _renamed(base, ["w_in_d", "w_anti_d"],
                    [f"xi_{rl.name}", f"xi_{rr.name}", f"xidot_{rl.name}", f"xidot_{rr.name}"],
                    "road_rear")
    delay = delay_block((fl.x - rl.x) / speed, hi, ["w_in", "w_anti"], ["w_in_d", "w_anti_d"],
                        tol)
    vehicle = car_lti(car, band_hz=(lo, hi)) if sys is None else sys
    blocks = [front, delay, rear, vehicle,
              weighting_block("Wk", "bounce_acc", "bounce_acc_wk"),
              weighting_block("We", "roll_acc", "roll_acc_we"),
              weighting_block("We", "pitch_acc", "pitch_acc_we")]
    for p, row in zip(car.body_points, geometry(car, car.body_points)):
        # z_b = z + y theta - x phi at the point, in acceleration
        blocks.append(control.ss([], [], [], [row],
                                 inputs=["bounce_acc", "roll_acc", "pitch_acc"],
                                 outputs=[f"point_acc_{p.name}"], name=f"point_{p.name}"))
        blocks.append(weighting_block("Wk", f"point_acc_{p.name}", f"point_acc_wk_{p.name}"))
    keys = list(car_rms_keys(car))
    return control.interconnect(blocks, inplist=["w_in", "w_anti"], outlist=keys,
                                inputs=["w_in", "w_anti"], outputs=keys,
                                name=safe_name(f"ride_{car.name}_{speed:g}"),
                                check_unused=False)


def car_rms_h2(car: Car, road, speed: float, band_hz=(0.0, 20.0), sys=None,
               tol: float = 1e-4) -> dict:
    """RMS {key: value} of :func:`hisride.car.ride.car_rms_keys` as band-limited
    H2 norms of :func:`car_ride_system` (module docstring).

    Measured against :func:`hisride.car.ride.car_rms_quadrature` on the three
    full-car presets at 5, 10, 20, 30 and 40 m/s: within 0.11 % on every
    output (tests/test_car_ride.py, the full campaign under HISRIDE_SLOW).
    Slow: the cascade of road filter, delay, car and weightings has
    ill-conditioned eigenvectors (cond ~ 1e11-1e19), so the band Gramian takes
    the matrix-logarithm path of :func:`hisride.ride.band_gramian`, seconds per
    speed; quadrature is the faster route on full cars today.
    """
    import warnings
    system = car_ride_system(car, road, speed, sys, band_hz, tol)
    with warnings.catch_warnings():
        # scipy's logm reports its own estimate of ~1e-11: far below what matters here
        warnings.filterwarnings("ignore", message="logm result may be inaccurate")
        return rms_h2(system, band_hz)
