"""Exact frequency responses of the HIS and conventional half-cars (eqs. 5-8).

The exact (irrational) dynamic stiffness is

    D(s) = s^2 M + s C + K + K_his(s)

(K_his from :func:`hisride.hydraulics.network.his_stiffness`, zero for a
conventional car) and the displacement FRFs are T(s) = D(s)^-1 F(s), with
F(s) = diag(c_t s + k_t) on the wheel rows (eq. 5).  Everything is
vectorised over frequency: one batched solve for all frequencies.
"""

from __future__ import annotations

import numpy as np

from .errors import ModelError, ParameterError
from .hydraulics.network import his_factors
from .mechanics import (DOFS, damping_matrix, mass_matrix, road_damping, road_stiffness,
                        stiffness_matrix, strut_rows)
from .car import model as car_model
from .car.params import Car
from .hydraulics import coupling
from .hydraulics.network import his_stiffness as _chain_his_stiffness
from .params import Vehicle

__all__ = ["DOFS", "INPUTS", "OUTPUTS", "PAPER_OUTPUTS", "MAX_FREQS", "check_vehicle",
           "check_freqs_hz", "check_band",
           "dynamic_stiffness", "his_matrix", "road_forcing", "frf", "output_frf", "outputs_from_frf",
           "named_frf"]

INPUTS = ("left", "right")
#: Rows of :func:`output_frf`: body bounce [m/s^2] and roll [rad/s^2]
#: accelerations, dynamic tyre forces [N] (positive = more compression) and
#: suspension deflections [m] (strut extension, positive = extended).
OUTPUTS = ("bounce_acc", "roll_acc", "tyre_force_left", "tyre_force_right",
           "deflection_left", "deflection_right")
#: The four responses Y^R of eq. (8), as indices into OUTPUTS.
PAPER_OUTPUTS = (0, 1, 2, 4)


#: Most frequencies per call of the exact model (a batched 4x4 solve holds
#: about 6 kB per frequency: 2.5e5 points is 1.5 GB; split longer grids).
MAX_FREQS = 250_000


def check_vehicle(v, name: str = "v") -> Vehicle:
    """``v`` if it is a :class:`~hisride.params.Vehicle`, else ParameterError."""
    if not isinstance(v, Vehicle):
        raise ParameterError(name, v, "must be a hisride Vehicle (hisride.typical(), "
                                      "hisride.load_vehicle(path), ...)")
    return v


def check_freqs_hz(freqs_hz, name: str = "freqs_hz") -> np.ndarray:
    """Validate frequencies in Hz: a finite, non-negative, real 1-D array of at
    most :data:`MAX_FREQS` points."""
    if isinstance(freqs_hz, (str, bytes)) or np.iscomplexobj(freqs_hz):
        raise ParameterError(name, freqs_hz, "must be an array of real numbers [Hz]")
    try:
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, freqs_hz, "must be an array of numbers [Hz]") from None
    if f.ndim != 1 or f.size == 0:
        raise ParameterError(name, freqs_hz, "must be a non-empty 1-D array [Hz]")
    if f.size > MAX_FREQS:
        raise ParameterError(name, f"<{f.size} frequencies>",
                             f"must hold at most {MAX_FREQS} frequencies per call "
                             "(split the grid)")
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError(name, freqs_hz, "must be finite and >= 0 [Hz]")
    return f


def check_band(band_hz, name: str = "band_hz", finite: str | None = None) -> tuple[float, float]:
    """Validate a frequency band (low, high) in Hz: 0 <= low < high (high may be
    inf unless ``finite`` gives the reason it must not be, e.g. "for quadrature")."""
    try:
        lo, hi = (float(x) for x in band_hz)
    except (TypeError, ValueError):
        raise ParameterError(name, band_hz, "must be two numbers (low, high) [Hz]") from None
    if not (0 <= lo < hi) or np.isnan(hi):
        raise ParameterError(name, band_hz, "must satisfy 0 <= low < high [Hz], e.g. 0,20")
    if finite is not None and not np.isfinite(hi):
        raise ParameterError(name, band_hz, f"must be finite {finite}")
    return lo, hi


def his_matrix(v, s) -> np.ndarray:
    """K_his(s) of a Vehicle or a Car, shape (n, n_dofs, n_dofs) (zeros without HIS)."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if isinstance(v, Car):
        return coupling.his_stiffness(v, s)
    if v.hydraulics is None:
        return np.zeros((s.size, 4, 4), dtype=complex)
    return _chain_his_stiffness(v.hydraulics, v.body.half_spacing, s)


def _stiffness_terms(v: Vehicle, s):
    """D(s) as ``basis @ mats``: [s^2, s, 1, kv] (n, k) times [M; C; K; W (x) W] (k, 16)."""
    basis = [s ** 2, s, np.ones_like(s)]
    mats = [mass_matrix(v).reshape(1, 16), damping_matrix(v).reshape(1, 16),
            stiffness_matrix(v).reshape(1, 16)]
    if v.hydraulics is not None:
        kv, kron = his_factors(v.hydraulics, v.body.half_spacing, s)
        return np.column_stack(basis + [kv]), np.concatenate(mats + [kron])
    return np.column_stack(basis), np.concatenate(mats).astype(complex)


def dynamic_stiffness(v: Vehicle, s) -> np.ndarray:
    """Exact dynamic stiffness D(s) = s^2 M + s C + K + K_his(s) (eq. 5).

    Parameters
    ----------
    v : Vehicle or hisride.car.Car
    s : array_like of complex, shape (n,)
        Laplace variable [rad/s].

    Returns
    -------
    ndarray of complex, shape (n, 4, 4)
        In Y = [y_wl, y_wr, y, theta]: N/m, N/rad, N m/rad (a Car: in
        :attr:`~hisride.car.Car.dofs`).
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if isinstance(v, Car):
        return car_model.dynamic_stiffness(v, s)
    basis, mats = _stiffness_terms(v, s)
    return (basis @ mats).reshape(-1, 4, 4)   # one BLAS call for all frequencies


# Y = P q with q = [w_s, y, w_a, theta], w_s = (y_wl + y_wr)/2, w_a = (y_wl - y_wr)/2:
# for a mirror-symmetric car P^T D P is block diagonal (bounce block, roll block).
_P = np.array([[1.0, 0, 1, 0], [1, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
# columns of vec(P^T X P) for the two diagonal blocks, as a (16, 8) map
_BLOCKS = np.einsum("ia,jb->ijab", _P, _P).reshape(16, 16)[:, [0, 1, 4, 5, 10, 11, 14, 15]]


def _symmetric_solve(v: Vehicle, s) -> np.ndarray:
    """T = D^-1 F for a mirror-symmetric car: two 2x2 solves (Cramer) per frequency."""
    basis, mats = _stiffness_terms(v, s)
    blk = basis @ (mats @ _BLOCKS)                        # (n, 8): the two 2x2 blocks
    tyre = v.left.tyre_stiffness + s * v.left.tyre_damping  # = right side (symmetric)
    # P^T F: the forcing enters q0 = w_s-row as (t, t) and q2 = w_a-row as (t, -t)
    t_q = np.empty((s.size, 4, 2), dtype=complex)
    for k, sign in ((0, 1.0), (1, -1.0)):
        a, b, c, d = blk[:, 4 * k:4 * k + 4].T
        det = a * d - b * c
        for col, r0 in ((0, tyre), (1, sign * tyre)):     # rhs = (r0, 0) per input
            t_q[:, 2 * k, col] = d * r0 / det
            t_q[:, 2 * k + 1, col] = -c * r0 / det
    t = np.empty_like(t_q)                                # Y = P q
    t[:, 0] = t_q[:, 0] + t_q[:, 2]
    t[:, 1] = t_q[:, 0] - t_q[:, 2]
    t[:, 2] = t_q[:, 1]
    t[:, 3] = t_q[:, 3]
    return t


def road_forcing(v: Vehicle, s) -> np.ndarray:
    """F(s) of eq. (5), shape (n, 4, 2): c_t s + k_t on the wheel rows (a Car:
    (n, n_dofs, n_corners))."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if isinstance(v, Car):
        return car_model.road_forcing(v, s)
    return road_stiffness(v) + s[:, None, None] * road_damping(v)


def _exact_frf(v: Vehicle, freqs_hz) -> tuple[np.ndarray, np.ndarray]:
    check_vehicle(v)
    f = check_freqs_hz(freqs_hz)
    s = 2j * np.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        try:
            if v.is_symmetric:  # bounce/roll decoupling: the fast path
                t = _symmetric_solve(v, s)
            else:
                t = np.linalg.solve(dynamic_stiffness(v, s), road_forcing(v, s))
        except np.linalg.LinAlgError:
            t = np.full((s.size, 4, 2), np.nan)
    bad = ~np.all(np.isfinite(t), axis=(1, 2))
    if np.any(bad):
        raise ModelError(f"the dynamic stiffness is singular at f = {f[bad][0]:g} Hz "
                         "(an undamped resonance exactly on the grid): move the grid or add damping")
    return s, t


def frf(v: Vehicle, freqs_hz, method: str = "exact") -> np.ndarray:
    """Displacement FRFs T(j omega) of eq. (5).

    Parameters
    ----------
    v : Vehicle
    freqs_hz : array_like
        Frequencies [Hz], >= 0.
    method : {"exact", "ss"}
        ``"exact"``: the impedance / transfer-matrix model; ``"ss"``: the
        rational LTI model of :func:`hisride.lti`.

    Returns
    -------
    ndarray of complex, shape (n_freq, 4, 2)
        [DOF x road input]; DOFs (y_wl, y_wr, y, theta) per road height
        (xi_l, xi_r): m/m for the heights, rad/m for theta.

    Examples
    --------
    >>> import hisride
    >>> t = hisride.frf(hisride.typical(), [0.0])
    >>> bool(abs(t[0, 2, 0] + t[0, 2, 1] - 1) < 1e-9)  # static: body follows the road
    True
    """
    check_vehicle(v)
    if method == "exact":
        return _exact_frf(v, freqs_hz)[1]
    if method == "ss":
        from .statespace import lti_frf
        return lti_frf(v, freqs_hz)[0]
    raise ParameterError("method", method, "must be 'exact' or 'ss'")


def outputs_from_frf(v: Vehicle, s, t: np.ndarray) -> np.ndarray:
    """The output FRFs of eq. (6) from displacement FRFs ``t`` (n, 4, 2) at ``s``."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    ss = s[:, None]
    out = np.empty((s.size, len(OUTPUTS), 2), dtype=complex)
    out[:, 0] = ss ** 2 * t[:, 2]
    out[:, 1] = ss ** 2 * t[:, 3]
    for k, corner in enumerate((v.left, v.right)):
        unit = np.zeros(2)
        unit[k] = 1.0
        tyre = corner.tyre_stiffness + corner.tyre_damping * ss
        out[:, 2 + k] = tyre * (unit - t[:, k])
    out[:, 4:6] = np.einsum("ij,njk->nik", strut_rows(v.body.half_spacing), t)
    return out


def output_frf(v: Vehicle, freqs_hz, method: str = "exact", paper: bool = False) -> np.ndarray:
    """Output FRFs H (eqs. 6-8): accelerations, tyre forces, deflections.

    Parameters
    ----------
    v : Vehicle
    freqs_hz : array_like
        Frequencies [Hz].
    method : {"exact", "ss"}
    paper : bool
        If True, only the four rows of eq. (8), [bounce acc, roll acc, left
        tyre force, left deflection]; otherwise all rows of :data:`OUTPUTS`.

    Returns
    -------
    ndarray of complex, shape (n_freq, 6 or 4, 2)
        Per unit road height at the left and right tyre: m/s^2/m, rad/s^2/m,
        N/m and m/m.
    """
    check_vehicle(v)
    if method == "exact":
        s, t = _exact_frf(v, freqs_hz)
        h = outputs_from_frf(v, s, t)
    elif method == "ss":
        from .statespace import lti_frf
        h = lti_frf(v, freqs_hz)[1]
    else:
        raise ParameterError("method", method, "must be 'exact' or 'ss'")
    return h[:, list(PAPER_OUTPUTS)] if paper else h


def named_frf(v: Vehicle, freqs_hz, method: str = "exact") -> dict:
    """All FRFs by signal name: {name: ndarray (n_freq, 2)} per unit road input.

    Names are the DOFs (y_wl, y_wr, y, theta) and :data:`OUTPUTS`; the
    last axis is the road input (left, right).
    """
    check_vehicle(v)
    if method == "exact":
        s, t = _exact_frf(v, freqs_hz)
        h = outputs_from_frf(v, s, t)
    elif method == "ss":
        from .statespace import lti_frf
        t, h = lti_frf(v, freqs_hz)
    else:
        raise ParameterError("method", method, "must be 'exact' or 'ss'")
    out = {d: t[:, i] for i, d in enumerate(DOFS)}
    out.update({o: h[:, i] for i, o in enumerate(OUTPUTS)})
    return out
