"""Dynamic roll: the roll response to lateral acceleration, in frequency
(exact model) and in time (the LTI model of :func:`hisride.car.lti.car_lti`
with the body-load inputs)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..car.loads import GRAVITY, body_loads, loaded_response, static_response
from ..errors import ParameterError
from .static import as_car

__all__ = ["RollResponse", "roll_frf", "roll_response", "roll_lti"]


def roll_frf(v, freqs_hz) -> np.ndarray:
    """theta / a_y [deg/g] (complex) of the exact loaded model at ``freqs_hz``.

    The roll angle per unit steady lateral acceleration, a_y > 0 a left
    turn, theta > 0 left side up (the body leaning out of the turn).
    """
    from ..vehicle import check_freqs_hz
    car = as_car(v)
    f = check_freqs_hz(freqs_hz)
    loads = body_loads(car)
    r = loaded_response(car, loads, 2j * np.pi * f)
    return r["dofs"][:, len(car.corners) + 1, 0] * (180.0 / np.pi * GRAVITY)


def roll_lti(v, sys=None):
    """The SISO-pair system a_y -> (theta, thetadot) of the loaded LTI model."""
    from ..car.lti import car_lti
    car = as_car(v)
    if sys is None:
        sys = car_lti(car, loads=body_loads(car))
    return sys[["theta", "thetadot"], ["a_y"]]


@dataclass(frozen=True)
class RollResponse:
    """The roll response to an a_y manoeuvre.

    Attributes
    ----------
    kind : str                 "step" or "ramp"
    time_s : ndarray           [s]
    ay_g : ndarray             the input [g]
    theta_deg, rate_deg_s : ndarray   roll angle [deg] and rate [deg/s]
    steady_deg : float         the static roll angle at the final a_y [deg]
    peak_deg : float           largest |theta| [deg]
    overshoot : float          peak / steady - 1 [-]
    peak_rate_deg_s : float    largest |thetadot| [deg/s]
    """

    kind: str
    time_s: np.ndarray
    ay_g: np.ndarray
    theta_deg: np.ndarray
    rate_deg_s: np.ndarray
    steady_deg: float
    peak_deg: float
    overshoot: float
    peak_rate_deg_s: float

    def as_dict(self) -> dict:
        return {"steady_roll_deg": self.steady_deg, "peak_roll_deg": self.peak_deg,
                "roll_overshoot": self.overshoot, "peak_roll_rate_deg_s": self.peak_rate_deg_s}


def roll_response(v, kind: str = "step", ay_g: float = 0.5, ramp_s: float = 1.0,
                  duration_s: float = 5.0, dt_s: float = 0.002, sys=None) -> RollResponse:
    """Roll under a step, or a ramp over ``ramp_s``, of lateral acceleration
    to ``ay_g`` [g], simulated on the loaded LTI model (exact in time for its
    input, linearly interpolated between samples).

    Parameters
    ----------
    v : Vehicle or Car (with ``body.cg_height``)
    kind : {"step", "ramp"}
    ay_g : float        final lateral acceleration [g], 0 < |ay_g| <= 2
    ramp_s : float      ramp time [s] (``kind="ramp"``), 0 < ramp_s < duration_s
    duration_s, dt_s : float   record length and sample time [s]
    sys : control.StateSpace, optional   the model from :func:`roll_lti`'s source
    """
    import control
    car = as_car(v)
    if kind not in ("step", "ramp"):
        raise ParameterError("kind", kind, "must be 'step' or 'ramp'")
    for name, value, lo, hi in (("ay_g", abs(ay_g) if isinstance(ay_g, (int, float)) else ay_g,
                                 1e-6, 2.0), ("duration_s", duration_s, 0.1, 600.0),
                                ("dt_s", dt_s, 1e-5, 0.1)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not lo <= value <= hi:
            raise ParameterError(name, value, f"must be a number with |value| in [{lo:g}, {hi:g}]")
    if kind == "ramp" and not (isinstance(ramp_s, (int, float)) and 0 < ramp_s < duration_s):
        raise ParameterError("ramp_s", ramp_s, "must be a number in (0, duration_s) [s]")
    t = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
    u = np.full_like(t, ay_g)
    if kind == "ramp":
        u = ay_g * np.clip(t / ramp_s, 0.0, 1.0)
    sub = roll_lti(car, sys)
    res = control.forced_response(sub, t, u * GRAVITY)
    theta, rate = np.degrees(res.outputs[0]), np.degrees(res.outputs[1])
    loads = body_loads(car)
    steady = float(np.degrees(static_response(car, loads)["dofs"][len(car.corners) + 1, 0])
                   * GRAVITY * ay_g)
    peak = float(theta[np.argmax(np.abs(theta))])
    return RollResponse(kind, t, u, theta, rate, steady, abs(peak),
                        float(peak / steady - 1.0), float(np.max(np.abs(rate))))
