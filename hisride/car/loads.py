"""Body loads: lateral and longitudinal acceleration as inputs of the vertical model.

The ride model (:mod:`hisride.car.mechanics`) is the seed paper's: the body
turns about its centre of mass.  The handling model adds what cornering and
braking need (ISO 8855 axes; a_y > 0 is a left turn, a_x > 0 accelerating)::

            CG  (m_s, height h)             roll axis at h_rc (the axles'
            |   h_r = h - h_rc              roll centres, interpolated to the
      ------x------  roll axis              CG), pitch axis on the ground
           /|\\
    ------+-----+------ ground

* the body rolls about the roll axis and pitches about the ground line: the
  kinetic energy gains 1/2 m_s (h_r thetadot)^2 + 1/2 m_s (h phidot)^2, so
  I_x -> I_x + m_s h_r^2 and I_y -> I_y + m_s h^2;
* the CG's sideways and fore-aft shift under gravity, -h_r theta and h phi,
  softens roll by m_s g h_r and pitch by m_s g h;
* a_y gives the roll moment m_s h_r a_y on the body (theta > 0: left side up,
  the body leaning out of a left turn) and, through the links and the
  wheels, the couple (m_s,a h_rc,a + sum m_u h_u) a_y / T_a on the two wheels
  of each axle a (down on the right wheel, the outer one);
* a_x gives the pitch moment -m_s h a_x (nose up under acceleration) and the
  unsprung masses' couple sum m_u h_u a_x / L between the axles.

Neglected: the sideways shift of the roll centres when the wheels roll on
their tyres (the CG's shift is taken as h_r theta; the wheel pairs' roll
theta_w adds about m_s g h_rc theta_w, 0.2 % of the presets' roll angle).

The generalised equations are then

    [D(s) + s^2 dM + dK] Y = Q u,       u = (a_y, a_x) [m/s^2],

with D(s) the ride model's dynamic stiffness.  In the *force* form used by
the yaw model the input is instead the lateral tyre force F_y [N] on the
whole car (mass m), a_y = (F_y + m_s h_r thetaddot) / m, which moves the
thetaddot part of Q a_y into the mass matrix.

The lateral load transfer of an axle is Delta F_a = (F_right - F_left) / 2
[N], half the difference of its dynamic tyre loads: positive onto the right
wheels, the outer ones in a left turn.  Moment balance about the ground,

    sum_a T_a Delta F_a = m_s (h a_y + g h_r theta) + sum_i m_u,i h_u,i a_y,

holds exactly in the static case (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError, ParameterError
from . import mechanics as mech
from .model import check_car, dynamic_stiffness
from .params import Car

__all__ = ["GRAVITY", "DEFAULT_UNSPRUNG_CG_HEIGHT", "Axle", "BodyLoads", "axles", "body_loads",
           "loaded_stiffness", "loaded_response", "static_response"]

#: Standard gravity [m/s^2] (ISO 80000-3).
GRAVITY = 9.80665
#: Height of an unsprung mass's centre when the file gives none [m].
DEFAULT_UNSPRUNG_CG_HEIGHT = 0.3


@dataclass(frozen=True)
class Axle:
    """The corners at one x: ``name`` ("axle", or "front" / "rear"), the
    corner indices (left first), x [m], track T [m] (0 with one corner),
    roll-centre height [m] and the share of the sprung mass it carries."""

    name: str
    corners: tuple
    x: float
    track: float
    roll_centre_height: float
    sprung_share: float


def axles(car: Car) -> tuple:
    """The car's axles, front first (one for a roll-plane half-car, two for a
    full car or a pitch-plane half-car).

    Raises
    ------
    ParameterError
        With more than two axles or more than two corners on one, or when the
        corners of one axle give different roll-centre heights.
    """
    xs = sorted({c.x for c in car.corners}, reverse=True)
    if len(xs) > 2:
        raise ParameterError("Car.corners", [c.x for c in car.corners],
                             "must stand on one or two axles (distinct x) for the handling "
                             "model: the sprung mass's split over more axles is indeterminate")
    out = []
    for j, x in enumerate(xs):
        idx = sorted((i for i, c in enumerate(car.corners) if c.x == x),
                     key=lambda i: -car.corners[i].y)
        if len(idx) > 2:
            raise ParameterError("Car.corners", [car.corners[i].name for i in idx],
                                 "must be at most two per axle for the handling model")
        heights = {car.corners[i].roll_centre_height for i in idx}
        if len(heights) > 1:
            raise ParameterError(f"corners.{car.corners[idx[1]].name}.roll_centre_height",
                                 car.corners[idx[1]].roll_centre_height,
                                 f"must equal that of {car.corners[idx[0]].name!r} (one roll "
                                 "centre per axle)")
        hrc = heights.pop()
        track = car.corners[idx[0]].y - car.corners[idx[-1]].y
        if len(xs) == 1:
            name, share = "axle", 1.0
        else:
            name = ("front", "rear")[j]
            other = xs[1 - j]
            share = other / (other - x)            # lever rule: b / L front, a / L rear
        out.append(Axle(name, tuple(idx), float(x), float(track),
                        0.0 if hrc is None else float(hrc), float(share)))
    return tuple(out)


def _cg_height(car: Car) -> float:
    h = car.body.cg_height
    if h is None:
        raise ParameterError("body.cg_height", None,
                             "must be given for the handling analyses: the height of the body's "
                             "centre of mass above the ground [m], e.g. 0.55")
    return h


@dataclass(frozen=True)
class BodyLoads:
    """The handling additions to the ride model (module docstring).

    Attributes
    ----------
    inputs : tuple of str
        ``("a_y", "a_x")`` (those the DOFs take: a_y needs roll, a_x pitch)
        [m/s^2], or ``("F_y",)`` [N] in the force form.
    mass, stiffness : ndarray (n_dofs, n_dofs)
        dM and dK added to M and K [kg, kg m^2; N/m, N m/rad]; dM is not
        symmetric in the force form.
    forcing : ndarray (n_dofs, n_inputs)
        Q, generalised force per unit input.
    axles : tuple of Axle
    transfer : ndarray (n_axles, n_corners)
        Rows giving each axle's lateral load transfer from the tyre forces.
    roll_arm : float
        h_r = h - h_rc, the CG's height over the roll axis [m].
    total_mass : float
        m = m_s + sum m_u [kg].
    ay_row : ndarray (n_dofs,) or None
        Force form only: a_y = F_y / m + ay_row . Yddot [m/s^2].
    """

    inputs: tuple
    mass: np.ndarray
    stiffness: np.ndarray
    forcing: np.ndarray
    axles: tuple
    transfer: np.ndarray
    roll_arm: float
    total_mass: float
    ay_row: np.ndarray | None = None

    @property
    def axle_names(self) -> tuple:
        return tuple(a.name for a in self.axles)


def body_loads(car: Car, form: str = "acceleration") -> BodyLoads:
    """The :class:`BodyLoads` of ``car`` (needs ``body.cg_height``).

    Parameters
    ----------
    car : Car
    form : {"acceleration", "force"}
        Inputs a_y, a_x [m/s^2], or the lateral tyre force F_y [N].
    """
    check_car(car)
    if form not in ("acceleration", "force"):
        raise ParameterError("form", form, "must be 'acceleration' or 'force'")
    if not car.has_roll and form == "force":
        raise ParameterError("car", car.name, "has no roll DOF: the yaw-roll model needs "
                                              "corners spread laterally")
    h = _cg_height(car)
    ax = axles(car)
    nc, nd = len(car.corners), len(car.dofs)
    ms = car.body.mass
    mu = np.array([c.unsprung_mass for c in car.corners])
    hu = np.array([DEFAULT_UNSPRUNG_CG_HEIGHT if c.unsprung_cg_height is None
                   else c.unsprung_cg_height for c in car.corners])
    m_total = ms + mu.sum()
    hrc = sum(a.sprung_share * a.roll_centre_height for a in ax)
    hr = h - hrc
    dm, dk = np.zeros((nd, nd)), np.zeros((nd, nd))
    cols = []
    it = nc + 1 if car.has_roll else None
    ip = nc + 1 + car.has_roll if car.has_pitch else None
    transfer = np.zeros((len(ax), nc))
    if car.has_roll:
        dm[it, it] = ms * hr ** 2
        dk[it, it] = -ms * GRAVITY * hr
        q = np.zeros(nd)
        q[it] = ms * hr
        for k, a in enumerate(ax):
            if len(a.corners) == 2:
                left, right = a.corners
                couple = (a.sprung_share * ms * a.roll_centre_height
                          + mu[list(a.corners)] @ hu[list(a.corners)]) / a.track
                q[left], q[right] = couple, -couple
                transfer[k, right], transfer[k, left] = 0.5, -0.5
        cols.append(q)
    if car.has_pitch:
        dm[ip, ip] = ms * h ** 2
        dk[ip, ip] = -ms * GRAVITY * h
    if car.has_pitch and form == "acceleration":
        q = np.zeros(nd)
        q[ip] = -ms * h
        front, rear = ax
        couple = (mu @ hu) / (front.x - rear.x)
        for i in front.corners:
            q[i] = couple / len(front.corners)
        for i in rear.corners:
            q[i] = -couple / len(rear.corners)
        cols.append(q)
    forcing = np.column_stack(cols) if cols else np.zeros((nd, 0))
    if form == "acceleration":
        inputs = (("a_y",) if car.has_roll else ()) + (("a_x",) if car.has_pitch else ())
        out = BodyLoads(inputs, dm, dk, forcing, ax, transfer, float(hr), float(m_total))
    else:
        q = forcing[:, 0]
        # Q a_y with a_y = (F_y + m_s h_r thetaddot) / m: the thetaddot part is inertia
        dm = dm - np.outer(q, np.eye(nd)[it]) * ms * hr / m_total
        out = BodyLoads(("F_y",), dm, dk, (q / m_total)[:, None], ax, transfer, float(hr),
                        float(m_total), np.eye(nd)[it] * ms * hr / m_total)
    return out


def loaded_stiffness(car: Car, loads: BodyLoads, s) -> np.ndarray:
    """D(s) + s^2 dM + dK, shape (n, n_dofs, n_dofs)."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    return dynamic_stiffness(car, s) + s[:, None, None] ** 2 * loads.mass + loads.stiffness


def loaded_response(car: Car, loads: BodyLoads, s) -> dict:
    """Responses to the body-load inputs at ``s`` [rad/s], per unit input.

    Returns
    -------
    dict
        ``"dofs"`` (n, n_dofs, n_inputs) [m, rad per unit input],
        ``"tyre_force"`` (n, n_corners, n_inputs) [N] (dynamic tyre loads,
        positive = more compression), ``"load_transfer"`` (n, n_axles,
        n_inputs) [N], ``"deflection"`` (n, n_corners, n_inputs) [m].
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.linalg.solve(loaded_stiffness(car, loads, s),
                            np.broadcast_to(loads.forcing.astype(complex),
                                            (s.size,) + loads.forcing.shape))
    if not np.all(np.isfinite(y)):
        raise ModelError(f"the loaded model of {car.name!r} is singular (is the body stable "
                         "against gravity, roll stiffness > m_s g h_r?)")
    nc = len(car.corners)
    kt = np.array([c.tyre_stiffness for c in car.corners])
    ct = np.array([c.tyre_damping for c in car.corners])
    tyre = -(kt + s[:, None] * ct)[:, :, None] * y[:, :nc]
    return {"dofs": y, "tyre_force": tyre,
            "load_transfer": np.einsum("ai,nik->nak", loads.transfer, tyre),
            "deflection": np.einsum("ij,njk->nik", mech.strut_rows(car), y)}


def static_response(car: Car, loads: BodyLoads) -> dict:
    """:func:`loaded_response` at s = 0, real, without the frequency axis;
    a ModelError when the car is statically unstable (a negative effective
    stiffness under gravity)."""
    out = {k: v[0].real for k, v in loaded_response(car, loads, [0.0]).items()}
    k0 = loaded_stiffness(car, loads, [0.0])[0].real
    if np.min(np.linalg.eigvalsh(0.5 * (k0 + k0.T))) <= 0:
        raise ModelError(f"{car.name!r} is statically unstable under gravity: its roll or pitch "
                         "stiffness does not exceed m_s g h (lower body.cg_height or raise the "
                         "roll centres)")
    return out
