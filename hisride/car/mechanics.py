"""The mechanics of any car, from its corner geometry.

Coordinates Y = [z_w (one per corner), z, theta?, phi?] (see
:attr:`hisride.car.Car.dofs`)::

        body (m_s, I_x, I_y): z_b,i = z + y_i theta - x_i phi  at corner i
         |         |
       [k_s c_s | cylinder]  strut extension e_i = z_b,i - z_w,i
         |         |
       ( z_w,i  m_u,i )
       [k_t c_t]
      --- xi_i ---            road under corner i

With G the (n_corners x n_body) geometry matrix (rows [1, y_i, -x_i] for the
body DOFs present), the strut extensions are e = L Y, L = [-I | G].  Springs,
dampers and anti-roll bars (energy 1/2 k (e_a - e_b)^2) give

    K = L^T diag(k_s) L + sum_bars k (L_a - L_b)^T (L_a - L_b) + diag(k_t, 0),

C likewise, and M = diag(m_u, m_s, I_x, I_y).  A strut force F_i (pushing
body and wheel apart) acts as the generalised force L^T F.
"""

from __future__ import annotations

import numpy as np

__all__ = ["geometry", "strut_rows", "mass_matrix", "damping_matrix", "stiffness_matrix",
           "road_stiffness", "road_damping", "bar_matrix"]


def geometry(car, points=None) -> np.ndarray:
    """G, shape (n_points, n_body): the rise of body points per unit of the body
    DOFs (z, theta, phi) the car has, z + y theta - x phi; ``points`` are
    objects with ``x`` and ``y`` (default the corners, e.g. body points)."""
    points = car.corners if points is None else points
    cols = [np.ones(len(points))]
    if car.has_roll:
        cols.append([p.y for p in points])
    if car.has_pitch:
        cols.append([-p.x for p in points])
    return np.column_stack(cols).astype(float)


def strut_rows(car) -> np.ndarray:
    """L with e = L Y, shape (n_corners, n_dofs) [m/m, m/rad]."""
    n = len(car.corners)
    return np.hstack([-np.eye(n), geometry(car)])


def mass_matrix(car) -> np.ndarray:
    """M = diag(m_u per corner, m_s, I_x, I_y) [kg, kg m^2]."""
    b = car.body
    diag = [c.unsprung_mass for c in car.corners] + [b.mass]
    if car.has_roll:
        diag.append(b.roll_inertia)
    if car.has_pitch:
        diag.append(b.pitch_inertia)
    return np.diag(diag)


def bar_matrix(car) -> np.ndarray:
    """Stiffness of the anti-roll bars, sum k (L_a - L_b)^T (L_a - L_b)."""
    rows = strut_rows(car)
    index = {c.name: i for i, c in enumerate(car.corners)}
    out = np.zeros((rows.shape[1],) * 2)
    for bar in car.anti_roll_bars:
        d = rows[index[bar.corners[0]]] - rows[index[bar.corners[1]]]
        out += bar.stiffness * np.outer(d, d)
    return out


def _struts_and_tyres(car, strut: str, tyre: str) -> np.ndarray:
    rows = strut_rows(car)
    out = rows.T @ np.diag([getattr(c, strut) for c in car.corners]) @ rows
    n = len(car.corners)
    out[:n, :n] += np.diag([getattr(c, tyre) for c in car.corners])
    return out


def damping_matrix(car) -> np.ndarray:
    """C: dampers L^T diag(c_s) L plus the tyre dampers [N s/m, ...]."""
    return _struts_and_tyres(car, "damper", "tyre_damping")


def stiffness_matrix(car) -> np.ndarray:
    """K: springs L^T diag(k_s) L, anti-roll bars and the tyre springs [N/m, ...]."""
    return _struts_and_tyres(car, "spring_stiffness", "tyre_stiffness") + bar_matrix(car)


def _road(car, field: str) -> np.ndarray:
    n = len(car.corners)
    out = np.zeros((n + len(car.body_dofs), n))
    out[:n] = np.diag([getattr(c, field) for c in car.corners])
    return out


def road_stiffness(car) -> np.ndarray:
    """(n_dofs, n_corners): road heights to forces, k_t on the wheel rows [N/m]."""
    return _road(car, "tyre_stiffness")


def road_damping(car) -> np.ndarray:
    """(n_dofs, n_corners): road velocities to forces, c_t on the wheel rows [N s/m]."""
    return _road(car, "tyre_damping")
