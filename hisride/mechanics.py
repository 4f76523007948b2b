"""The 4-DOF roll-plane half-car (seed paper, eq. 3), without the hydraulics.

Coordinates Y = [y_wl, y_wr, y, theta]::

          y_l = y + b theta        y_r = y - b theta
      ______|______________________|______   body: m_s, I      (theta > 0: left up)
           [k_s c_s | cyl]    [k_s c_s | cyl]   strut extension e = body point - wheel
          ( y_wl  m_u )        ( y_wr  m_u )
           [k_t c_t]            [k_t c_t]
       -----xi_l------------------xi_r------    road

Heights are up-positive [m], theta in rad.  The strut rows of
:func:`strut_rows` give the extensions e = L Y; a strut force F (positive
pushing body and wheel apart) acts as the generalised force L^T F.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .car import mechanics as corners
from .params import Vehicle

__all__ = ["DOFS", "strut_rows", "mass_matrix", "damping_matrix", "stiffness_matrix",
           "road_stiffness", "road_damping", "layout", "mechanical_block", "MECH_INPUTS", "MECH_OUTPUTS"]

DOFS = ("y_wl", "y_wr", "y", "theta")


def strut_rows(half_spacing: float) -> np.ndarray:
    """The 2x4 matrix L with e = L Y: e_l = y + b theta - y_wl, e_r = y - b theta - y_wr."""
    b = half_spacing
    return np.array([[-1.0, 0.0, 1.0, b],
                     [0.0, -1.0, 1.0, -b]])


@lru_cache(maxsize=512)
def _layout(body, left, right):
    from .car.params import Car, CarBody, CarCorner
    corners = tuple(CarCorner(side, 0.0, sign * body.half_spacing, c.unsprung_mass,
                              c.tyre_stiffness, c.tyre_damping, c.spring_stiffness, c.damper)
                    for side, sign, c in (("left", 1.0, left), ("right", -1.0, right)))
    return Car("layout", CarBody(body.mass, roll_inertia=body.roll_inertia), corners)


def layout(v: Vehicle):
    """The half-car's mechanics as the two-corner :class:`~hisride.car.Car`
    (corners ``left`` at y = +b, ``right`` at y = -b; no hydraulics); a Car
    is its own layout."""
    if not isinstance(v, Vehicle):
        return v
    return _layout(v.body, v.left, v.right)


# The half-car's matrices are the two-corner case of the general builder.
def mass_matrix(v: Vehicle) -> np.ndarray:
    """M = diag(m_ul, m_ur, m_s, I) [kg, kg m^2]."""
    return corners.mass_matrix(layout(v))


def damping_matrix(v: Vehicle) -> np.ndarray:
    """C of eq. (3): conventional dampers L^T diag(c_s) L plus the tyre dampers."""
    return corners.damping_matrix(layout(v))


def stiffness_matrix(v: Vehicle) -> np.ndarray:
    """K of eq. (3): conventional springs L^T diag(k_s) L plus the tyre springs."""
    return corners.stiffness_matrix(layout(v))


def road_stiffness(v: Vehicle) -> np.ndarray:
    """4x2 matrix mapping road heights [xi_l, xi_r] to forces: k_t on the wheel rows."""
    return corners.road_stiffness(layout(v))


def road_damping(v: Vehicle) -> np.ndarray:
    """4x2 matrix mapping road velocities to forces: c_t on the wheel rows."""
    return corners.road_damping(layout(v))


#: Outputs of :func:`mechanical_block`, in order.
MECH_OUTPUTS = (
    "y_wl", "y_wr", "y", "theta",                       # DOFs [m, rad]
    "ydot_wl", "ydot_wr", "ydot", "thetadot",           # their rates [m/s, rad/s]
    "e_l", "e_r", "edot_l", "edot_r",                   # strut extensions and rates
    "bounce_acc", "roll_acc",                           # body accelerations
    "tyre_force_left", "tyre_force_right",              # dynamic tyre forces [N]
    "deflection_left", "deflection_right",              # aliases of e_l, e_r [m]
    "ydot_bl", "ydot_br",                               # body above the struts [m/s]
)
#: Inputs of :func:`mechanical_block`: road heights [m] and velocities [m/s],
#: the HIS strut forces F [N] and actuator forces u [N] (both pushing body and
#: wheel apart; they add).
MECH_INPUTS = ("xi_l", "xi_r", "xidot_l", "xidot_r", "F_l", "F_r", "u_l", "u_r")


def mechanical_block(v: Vehicle, name: str = "mech"):
    """The half-car of eq. (3) as a ``control.ss`` with named signals.

    ::

        xi_l, xi_r       (road heights, m)       -->  +--------+ --> y_wl .. theta, rates,
        xidot_l, xidot_r (road velocities, m/s)  -->  |  mech  |     e_l, e_r, edot_l, edot_r,
        F_l, F_r         (HIS strut forces, N)   -->  |        |     accelerations, tyre forces,
        u_l, u_r         (actuator forces, N)    -->  +--------+     deflections, ydot_bl, ydot_br

    States: x1 = Y and x2 = Ydot - M^-1 C_t xi, the velocity less the tyre
    damper's instantaneous kick, so that the road velocity never enters the
    state equation: x1' = x2 + M^-1 C_t xi, x2' = M^-1 (-C Ydot - K Y + K_t xi
    + L^T F).  The road velocity reaches only the tyre-force outputs, through
    c_t (the exact tyre force contains c_t xi_dot; supply xidot from a road
    model, or s * xi in a frequency response).  The strut forces reach no
    signal that feeds the hydraulics: edot has no feedthrough from F_l, F_r,
    so the loop with the hydraulic block has no algebraic part.

    Strut forces F are positive when they push body and wheel apart; they are
    the HIS cylinder forces (the conventional springs and dampers are inside
    this block).
    """
    from .car.statespace import Names
    from .car.statespace import mechanical_block as corner_block
    names = Names(DOFS, ("ydot_wl", "ydot_wr", "ydot", "thetadot"), ("l", "r"),
                  ("left", "right"), ("ydot_bl", "ydot_br"), ("bounce_acc", "roll_acc"))
    return corner_block(layout(v), name, names)
