"""Controller laws as ``control.StateSpace`` u = K y: skyhook, groundhook,
damper, zero; the checks of a controller's signals."""

from __future__ import annotations

import math

import control
import numpy as np

from ..errors import ParameterError
from ..statespace import ACTUATOR_INPUTS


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
