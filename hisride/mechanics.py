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
           "road_stiffness", "road_damping", "mechanical_block", "MECH_INPUTS", "MECH_OUTPUTS"]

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
    import control

    m, c, k = mass_matrix(v), damping_matrix(v), stiffness_matrix(v)
    kt, ct = road_stiffness(v), road_damping(v)
    minv = np.linalg.inv(m)
    l_rows = strut_rows(v.body.half_spacing)
    z42, i4 = np.zeros((4, 2)), np.eye(4)
    kick = minv @ ct                                  # Ydot = x2 + kick xi
    a = np.block([[np.zeros((4, 4)), i4], [-minv @ k, -minv @ c]])
    # x' = A x + B [xi, xidot, F, u]: the actuators act where the struts do
    b = np.block([[kick, z42, z42, z42],
                  [minv @ (kt - c @ kick), z42, minv @ l_rows.T, minv @ l_rows.T]])
    # Outputs as rows of [x1, x2 | xi, xidot, F]
    rows_x, rows_u = [], []

    def out(cx, cu):
        rows_x.append(cx)
        rows_u.append(cu)

    n_u = len(MECH_INPUTS)
    zero_u = np.zeros(n_u)
    for i in range(4):
        out(np.eye(8)[i], zero_u)
    for i in range(4):
        out(np.eye(8)[4 + i], np.concatenate([kick[i], np.zeros(n_u - 2)]))
    for j in range(2):
        out(np.concatenate([l_rows[j], np.zeros(4)]), zero_u)
    for j in range(2):
        out(np.concatenate([np.zeros(4), l_rows[j]]),
            np.concatenate([l_rows[j] @ kick, np.zeros(n_u - 2)]))
    for i in (2, 3):  # body accelerations: rows of the x2 equation (no kick on body rows)
        out(a[4 + i], b[4 + i])
    for j in range(2):  # k_t (xi - y_w) + c_t (xidot - ydot_w)
        cx = np.zeros(8)
        cx[j], cx[4 + j] = -kt[j, j], -ct[j, j]
        cu = np.zeros(n_u)
        cu[j] = kt[j, j] - ct[j, j] * kick[j, j]
        cu[2 + j] = ct[j, j]
        out(cx, cu)
    for j in range(2):
        out(np.concatenate([l_rows[j], np.zeros(4)]), zero_u)
    for sign in (1.0, -1.0):  # ydot +- b thetadot (the body rows carry no kick)
        out(np.concatenate([np.zeros(4), [0.0, 0.0, 1.0, sign * v.body.half_spacing]]), zero_u)
    states = list(DOFS) + [f"{d}_rate" for d in DOFS]
    return control.ss(a, b, np.array(rows_x), np.array(rows_u), inputs=list(MECH_INPUTS),
                      outputs=list(MECH_OUTPUTS), states=states, name=name)
