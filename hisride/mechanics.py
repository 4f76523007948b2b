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

import numpy as np

from .params import Vehicle

__all__ = ["DOFS", "strut_rows", "mass_matrix", "damping_matrix", "stiffness_matrix",
           "road_stiffness", "road_damping"]

DOFS = ("y_wl", "y_wr", "y", "theta")


def strut_rows(half_spacing: float) -> np.ndarray:
    """The 2x4 matrix L with e = L Y: e_l = y + b theta - y_wl, e_r = y - b theta - y_wr."""
    b = half_spacing
    return np.array([[-1.0, 0.0, 1.0, b],
                     [0.0, -1.0, 1.0, -b]])


def mass_matrix(v: Vehicle) -> np.ndarray:
    """M = diag(m_ul, m_ur, m_s, I) [kg, kg m^2]."""
    return np.diag([v.left.unsprung_mass, v.right.unsprung_mass, v.body.mass,
                    v.body.roll_inertia])


def _struts_and_tyres(v: Vehicle, strut: str, tyre: str) -> np.ndarray:
    l_rows = strut_rows(v.body.half_spacing)
    per_side = np.diag([getattr(v.left, strut), getattr(v.right, strut)])
    out = l_rows.T @ per_side @ l_rows
    out[0, 0] += getattr(v.left, tyre)
    out[1, 1] += getattr(v.right, tyre)
    return out


def damping_matrix(v: Vehicle) -> np.ndarray:
    """C of eq. (3): conventional dampers L^T diag(c_s) L plus the tyre dampers."""
    return _struts_and_tyres(v, "damper", "tyre_damping")


def stiffness_matrix(v: Vehicle) -> np.ndarray:
    """K of eq. (3): conventional springs L^T diag(k_s) L plus the tyre springs."""
    return _struts_and_tyres(v, "spring_stiffness", "tyre_stiffness")


def road_stiffness(v: Vehicle) -> np.ndarray:
    """4x2 matrix mapping road heights [xi_l, xi_r] to forces: k_t on the wheel rows."""
    out = np.zeros((4, 2))
    out[0, 0], out[1, 1] = v.left.tyre_stiffness, v.right.tyre_stiffness
    return out


def road_damping(v: Vehicle) -> np.ndarray:
    """4x2 matrix mapping road velocities to forces: c_t on the wheel rows."""
    out = np.zeros((4, 2))
    out[0, 0], out[1, 1] = v.left.tyre_damping, v.right.tyre_damping
    return out
