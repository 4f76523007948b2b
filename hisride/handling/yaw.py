"""A linear yaw-roll model: the single-track (bicycle) model at forward speed
V, driven by the road-wheel steer angle delta, coupled to the vertical model
through the sprung mass's roll.

::

    delta --> +-------+  F_y (lateral tyre force)  +-------------------+
              |  yaw  | -------------------------> | vertical model    | --> theta, a_y,
              | (p,r) | <------------------------- | (force form, with |     load transfers
              +-------+        thetadot            | HIS if any)       |
                  |                                +-------------------+
                  v  r, beta

Reference point O: the car's centre of mass in plan (x_G = sum m_u x_u / m
behind or ahead of the body's CG), so the axles are a = x_f - x_G ahead and
b = x_G - x_r behind, L = a + b.  With v the lateral velocity of O,

    m (vdot + V r) - m_s h_r thetaddot = F_f + F_r          (lateral)
    I_z rdot = a F_f - b F_r                                (yaw)
    F_f = C_f (delta - (v + a r) / V),  F_r = C_r (-(v - b r) / V),

and the roll equation of :mod:`hisride.car.loads` driven by F_y = F_f + F_r.
The yaw block's states are r and p = m v - m_s h_r thetadot (its derivative
is free of thetaddot, so the two blocks join without an algebraic loop).
Neglected: the roll-yaw product of inertia, roll steer, the x_G offset
between O and the body's CG in the roll coupling, tyre lag.

Tyre load sensitivity enters through the axles' effective cornering
stiffness at the manoeuvre's steady lateral acceleration a_y (a secant
linearisation, exact in the steady state):
C_axle = sum_i C_i(F_0,i + Delta F_i(a_y)), C_i(F) = C_0,i (F / F_0,i)
(1 - epsilon_i (F - F_0,i)), the static loads F_0 from the car's weight and
the transfers Delta F from the static handling solve.  The steady state is
then the textbook one,

    delta = L / R + K a_y,   K = m_f / C_f - m_r / C_r  [rad / (m/s^2)],

m_f = m b / L and m_r = m a / L the static axle masses; K > 0 understeer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..car.loads import GRAVITY, axles, body_loads, static_response
from ..car.model import static_deflection
from ..errors import ModelError, ParameterError
from .static import as_car

__all__ = ["YawGeometry", "yaw_geometry", "static_loads", "axle_cornering_stiffness",
           "understeer_gradient", "yaw_block", "yaw_roll_lti", "SteerResponse", "step_steer",
           "SplitStudy", "split_study"]


@dataclass(frozen=True)
class YawGeometry:
    """Plan geometry of the yaw model: total mass m [kg], yaw inertia I_z
    about O [kg m^2], a, b, L [m] (module docstring)."""

    mass: float
    yaw_inertia: float
    a: float
    b: float

    @property
    def wheelbase(self) -> float:
        return self.a + self.b


def yaw_geometry(v) -> YawGeometry:
    """The :class:`YawGeometry` of a two-axle car."""
    car = as_car(v)
    ax = axles(car)
    if len(ax) != 2:
        raise ParameterError("Car.corners", car.corner_names,
                             "must stand on two axles (front and rear) for the yaw model")
    mu = np.array([c.unsprung_mass for c in car.corners])
    x = np.array([c.x for c in car.corners])
    m = car.body.mass + mu.sum()
    xg = float(mu @ x / m)
    a, b = ax[0].x - xg, xg - ax[1].x
    # the yaw equation is written about O: the given inertia (about the body's
    # CG) moves there by the parallel-axis rule; the default is the estimate m a b
    iz = car.body.yaw_inertia - m * xg ** 2 if car.body.yaw_inertia is not None else m * a * b
    return YawGeometry(float(m), float(iz), float(a), float(b))


def static_loads(v) -> np.ndarray:
    """Static tyre loads F_0 [N] per corner under the car's weight."""
    car = as_car(v)
    nc = len(car.corners)
    f = np.zeros(len(car.dofs))
    f[:nc] = [-c.unsprung_mass * GRAVITY for c in car.corners]
    f[nc] = -car.body.mass * GRAVITY
    y = static_deflection(car, f)
    return -np.array([c.tyre_stiffness for c in car.corners]) * y[:nc]


def _cornering(car) -> tuple:
    c0, eps = [], []
    for c in car.corners:
        if c.cornering_stiffness is None:
            raise ParameterError(f"corners.{c.name}.cornering_stiffness", None,
                                 "must be given for the yaw model: the tyre's cornering "
                                 "stiffness at its static load [N/rad], e.g. 60000")
        c0.append(c.cornering_stiffness)
        eps.append(0.0 if c.load_sensitivity is None else c.load_sensitivity)
    return np.array(c0), np.array(eps)


def axle_cornering_stiffness(v, ay: float = 0.0) -> np.ndarray:
    """Effective (secant) cornering stiffness of the front and rear axles at
    a steady lateral acceleration ``ay`` [m/s^2] [N/rad] (module docstring).

    Raises
    ------
    ModelError
        When a wheel lifts (its load reaches zero) or a tyre's cornering
        stiffness reaches zero at that a_y.
    """
    car = as_car(v)
    yaw_geometry(car)
    c0, eps = _cornering(car)
    f0 = static_loads(car)
    df = static_response(car, body_loads(car))["tyre_force"][:, 0] * ay
    f = f0 + df
    c = c0 * (f / f0) * (1.0 - eps * df)
    if np.any(f <= 0) or np.any(c <= 0):
        raise ModelError(f"{car.name!r} lifts a wheel or loses a tyre's grip at a_y = "
                         f"{ay / GRAVITY:.3g} g: the linear yaw model does not hold there")
    return np.array([c[list(a.corners)].sum() for a in axles(car)])


def understeer_gradient(v, ay_g: float = 0.4) -> float:
    """K [deg/g] at a steady ``ay_g`` [g] (module docstring); > 0 understeer."""
    car = as_car(v)
    geo = yaw_geometry(car)
    cf, cr = axle_cornering_stiffness(car, ay_g * GRAVITY)
    mf, mr = geo.mass * geo.b / geo.wheelbase, geo.mass * geo.a / geo.wheelbase
    return float(np.degrees(mf / cf - mr / cr) * GRAVITY)


def yaw_block(v, speed: float, ay: float = 0.0, name: str = "yaw"):
    """The yaw-plane block (module docstring) as a named ``control.ss``:
    inputs ``delta`` [rad], ``thetadot`` [rad/s]; outputs ``F_y`` [N],
    ``r`` [rad/s], ``beta`` [rad] (sideslip of O, v / V), ``v`` [m/s];
    states ``p`` [kg m/s] and ``r`` [rad/s]."""
    import control
    car = as_car(v)
    if isinstance(speed, bool) or not isinstance(speed, (int, float)) or \
            not 0.5 <= speed <= 150.0:
        raise ParameterError("speed", speed, "must be a number in [0.5, 150] m/s")
    geo = yaw_geometry(car)
    cf, cr = axle_cornering_stiffness(car, ay)
    loads = body_loads(car, "force")
    m, iz, a, b, vx = geo.mass, geo.yaw_inertia, geo.a, geo.b, float(speed)
    k = car.body.mass * loads.roll_arm           # v = (p + k thetadot) / m
    # x = (p, r), u = (delta, thetadot); alpha_f = delta - (v + a r)/V, alpha_r = -(v - b r)/V
    v_x, v_u = np.array([1 / m, 0.0]), np.array([0.0, k / m])
    af_x, af_u = -(v_x + np.array([0.0, a])) / vx, np.array([1.0, 0.0]) - v_u / vx
    ar_x, ar_u = -(v_x - np.array([0.0, b])) / vx, -v_u / vx
    ff_x, ff_u, fr_x, fr_u = cf * af_x, cf * af_u, cr * ar_x, cr * ar_u
    amat = np.vstack([ff_x + fr_x - np.array([0.0, m * vx]), (a * ff_x - b * fr_x) / iz])
    bmat = np.vstack([ff_u + fr_u, (a * ff_u - b * fr_u) / iz])
    cmat = np.vstack([ff_x + fr_x, [0.0, 1.0], v_x / vx, v_x])
    dmat = np.vstack([ff_u + fr_u, [0.0, 0.0], v_u / vx, v_u])
    return control.ss(amat, bmat, cmat, dmat, inputs=["delta", "thetadot"],
                      outputs=["F_y", "r", "beta", "v"], states=["p", "r"], name=name)


def yaw_roll_lti(v, speed: float = 25.0, ay: float = 0.0, vertical=None):
    """The yaw-roll model at ``speed`` [m/s], tyres linearised at steady
    ``ay`` [m/s^2], joined with ``control.interconnect``.

    Returns
    -------
    control.StateSpace
        Input ``delta`` [rad, road-wheel steer, > 0 to the left]; outputs
        ``a_y`` [m/s^2], ``r`` [rad/s], ``beta`` [rad], ``theta`` [rad],
        ``thetadot`` [rad/s] and ``load_transfer_<axle>`` [N].
    """
    import control
    from ..car.lti import car_lti
    car = as_car(v)
    if vertical is None:
        vertical = car_lti(car, loads=body_loads(car, "force"), name="vertical")
    yaw = yaw_block(car, speed, ay)
    outs = ["a_y", "r", "beta", "theta", "thetadot"] + \
        [x for x in vertical.output_labels if x.startswith("load_transfer_")]
    return control.interconnect([vertical, yaw], inplist=["delta"], inputs=["delta"],
                                outlist=outs, outputs=outs, name=f"{vertical.name}_yaw",
                                check_unused=False)


@dataclass(frozen=True)
class SteerResponse:
    """A step steer to a steady ``ay_g`` at ``speed``.

    Attributes
    ----------
    speed : float [m/s];  ay_g : float [g];  steer_deg : float, the step [deg]
    time_s, yaw_rate_deg_s, ay_out_g, roll_out_deg : ndarray   [s, deg/s, g, deg]
    understeer_deg_per_g : float   K of the steady state
    yaw_rise_s : float             10-90 % rise time of the yaw rate [s]
    yaw_overshoot : float          peak / steady - 1 of the yaw rate [-]
    roll_deg : float               steady roll angle [deg]
    sideslip_deg : float           steady sideslip of O [deg]
    yaw_gain_1hz : float           |r / delta| at 1 Hz [1/s]
    yaw_gain_ratio_1hz : float     |r / delta| at 1 Hz over its steady value [-]
    yaw_phase_lag_1hz_deg : float  phase lag of r behind delta at 1 Hz [deg]
    """

    speed: float
    ay_g: float
    steer_deg: float
    time_s: np.ndarray
    yaw_rate_deg_s: np.ndarray
    ay_out_g: np.ndarray
    roll_out_deg: np.ndarray
    understeer_deg_per_g: float
    yaw_rise_s: float
    yaw_overshoot: float
    roll_deg: float
    sideslip_deg: float
    yaw_gain_1hz: float
    yaw_gain_ratio_1hz: float
    yaw_phase_lag_1hz_deg: float

    def as_dict(self) -> dict:
        keys = ("speed", "ay_g", "steer_deg", "understeer_deg_per_g", "yaw_rise_s",
                "yaw_overshoot", "roll_deg", "sideslip_deg", "yaw_gain_1hz",
                "yaw_gain_ratio_1hz", "yaw_phase_lag_1hz_deg")
        return {k: float(getattr(self, k)) for k in keys}


def step_steer(v, speed: float = 25.0, ay_g: float = 0.4, duration_s: float = 4.0,
               dt_s: float = 0.002, vertical=None) -> SteerResponse:
    """A step of steer at ``speed`` [m/s] sized for a steady ``ay_g`` [g]
    (the tyres linearised there), simulated on :func:`yaw_roll_lti`."""
    import control
    car = as_car(v)
    if isinstance(ay_g, bool) or not isinstance(ay_g, (int, float)) or not 1e-3 <= ay_g <= 1.5:
        raise ParameterError("ay_g", ay_g, "must be a number in [0.001, 1.5] g")
    sys = yaw_roll_lti(car, speed, ay_g * GRAVITY, vertical)
    if np.max(np.linalg.eigvals(np.asarray(sys.A)).real) >= 0:
        raise ModelError(f"{car.name!r} is unstable in yaw at {speed:g} m/s (oversteer above "
                         "its critical speed)")
    dc = np.asarray(control.dcgain(sys), dtype=float).ravel()      # per rad of steer
    iy, ir, ib, it = (sys.output_labels.index(x) for x in ("a_y", "r", "beta", "theta"))
    delta = ay_g * GRAVITY / dc[iy]
    t = np.arange(0.0, duration_s + 0.5 * dt_s, dt_s)
    res = control.forced_response(sys, t, np.full_like(t, delta))
    r = res.outputs[ir]
    r_ss = dc[ir] * delta
    rise = t[np.argmax(r >= 0.9 * r_ss)] - t[np.argmax(r >= 0.1 * r_ss)]
    geo = yaw_geometry(car)
    k = (delta - geo.wheelbase * ay_g * GRAVITY / speed ** 2) / ay_g
    g1 = complex(sys(2j * np.pi * 1.0)[ir, 0])
    return SteerResponse(float(speed), float(ay_g), float(np.degrees(delta)), t,
                         np.degrees(r), res.outputs[iy] / GRAVITY, np.degrees(res.outputs[it]),
                         float(np.degrees(k)), float(rise), float(r.max() / r_ss - 1.0),
                         float(np.degrees(dc[it] * delta)), float(np.degrees(dc[ib] * delta)),
                         abs(g1), abs(g1) / abs(dc[ir]),
                         float(-np.degrees(np.angle(g1 / dc[ir]))))


@dataclass(frozen=True)
class SplitStudy:
    """The understeer gradient against the front share of the roll stiffness:
    one anti-roll bar per axle, their total rate fixed, shared front/rear.

    Attributes
    ----------
    car : str                    the car's name
    total_bar_rate : float       [N/m] front + rear bar rate
    bar_shares : ndarray         front bar rate / total [-]
    load_transfer_shares : ndarray   the front share of the lateral load transfer [-]
    understeer_deg_per_g : ndarray   K at ``ay_g`` [deg/g]
    ay_g : float
    """

    car: str
    total_bar_rate: float
    bar_shares: np.ndarray
    load_transfer_shares: np.ndarray
    understeer_deg_per_g: np.ndarray
    ay_g: float

    def as_dict(self) -> dict:
        return {"car": self.car, "total_bar_rate": self.total_bar_rate, "ay_g": self.ay_g,
                "bar_shares": self.bar_shares.tolist(),
                "front_load_transfer_share": self.load_transfer_shares.tolist(),
                "understeer_deg_per_g": self.understeer_deg_per_g.tolist()}


def split_study(v, total_bar_rate: float | None = None, bar_shares=np.linspace(0.0, 1.0, 9),
                ay_g: float = 0.4, keep_bars: bool = False) -> SplitStudy:
    """:class:`SplitStudy` of ``v``: its anti-roll bars replaced (or, with
    ``keep_bars``, joined; an HIS car's circuits are always kept) by one bar
    per axle, front rate s R and rear (1 - s) R for each share s.

    ``total_bar_rate`` R [N/m] defaults to the total of the car's axle bars
    (a car without bars must give it).
    """
    from dataclasses import replace

    from ..car.params import AntiRollBar
    from .static import handling_table
    car = as_car(v)
    front, rear = axles(car)
    if len(front.corners) != 2 or len(rear.corners) != 2:
        raise ParameterError("Car.corners", car.corner_names,
                             "must be two per axle for a roll-stiffness split")
    if total_bar_rate is None:
        total_bar_rate = sum(b.stiffness for b in car.anti_roll_bars)
    if isinstance(total_bar_rate, bool) or not isinstance(total_bar_rate, (int, float)) or \
            not 0 < total_bar_rate <= 1e9:
        raise ParameterError("total_bar_rate", total_bar_rate,
                             "must be a number in (0, 1e9] N/m (the car has no bars to share)")
    shares = np.asarray(bar_shares, dtype=float)
    if shares.ndim != 1 or not shares.size or np.any((shares < 0) | (shares > 1)):
        raise ParameterError("bar_shares", bar_shares, "must be shares in [0, 1]")
    names = car.corner_names
    pair = [tuple(names[i] for i in a.corners) for a in (front, rear)]
    base = car.anti_roll_bars if keep_bars else ()
    lltd, k = [], []
    for s in shares:
        bars = base + tuple(AntiRollBar(p, float(r)) for p, r in
                            zip(pair, (s * total_bar_rate, (1 - s) * total_bar_rate)) if r > 0)
        c = replace(car, anti_roll_bars=bars)
        lltd.append(handling_table(c).front_load_transfer_share)
        k.append(understeer_gradient(c, ay_g))
    return SplitStudy(car.name, float(total_bar_rate), shares, np.array(lltd), np.array(k),
                      float(ay_g))
