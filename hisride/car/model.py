"""The exact frequency-domain model of any car (corners, bars, hydraulic networks).

    D(s) = s^2 M + s C + K + K_his(s),    K_his(s) = sum_circuits W^T [s Z(s)] W,

M, C, K from the corner geometry (:mod:`hisride.car.mechanics`), s Z(s) the
multi-port volume stiffness of each network (:mod:`hisride.hydraulics.graph`),
W its ports' signed areas times their corners' strut rows.  The road heights
xi (one per corner) force the wheels through F(s) = K_t + s C_t, and the
displacement FRFs are T(s) = D(s)^-1 F(s), one batched solve for all
frequencies.

Outputs (:func:`outputs`): ``bounce_acc`` [m/s^2], ``roll_acc`` and
``pitch_acc`` [rad/s^2] where the car has those DOFs, then per corner
``tyre_force_<c>`` [N, positive = more compression] and ``deflection_<c>``
[m, strut extension].
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError, ParameterError
from ..hydraulics import coupling
from . import mechanics as mech
from .params import Car

__all__ = ["check_car", "dynamic_stiffness", "road_forcing", "frf", "outputs", "output_frf",
           "static_deflection"]


def check_car(car, name: str = "car") -> Car:
    """``car`` if it is a :class:`~hisride.car.Car`, else ParameterError."""
    if not isinstance(car, Car):
        raise ParameterError(name, car, "must be a hisride Car (hisride.preset('full_car_roll_his'), "
                                        "hisride.car.from_vehicle(v), ...)")
    return car


def dynamic_stiffness(car: Car, s) -> np.ndarray:
    """D(s), shape (n, n_dofs, n_dofs), in the coordinates :attr:`Car.dofs`.

    Parameters
    ----------
    car : Car
    s : array_like of complex, shape (n,)
        Laplace variable [rad/s].
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    return _stiffness_t(car, s).transpose(2, 0, 1)


def _stiffness_t(car: Car, s: np.ndarray) -> np.ndarray:
    """D(s) with frequency last, (n_dofs, n_dofs, n): every entry a contiguous vector."""
    nd = len(car.dofs)
    basis = [s ** 2, s, np.ones_like(s)]
    mats = [mech.mass_matrix(car).reshape(-1, 1), mech.damping_matrix(car).reshape(-1, 1),
            mech.stiffness_matrix(car).reshape(-1, 1)]
    if car.hydraulics is not None:
        kv_t, kron = coupling.his_factors_t(car, s)
        basis, mats = basis + list(kv_t), mats + [kron.T]
    # [M; C; K; W (x) W]^T (nd^2, k) @ [s^2, s, 1, sZ entries] (k, n): one BLAS call
    return (np.hstack(mats).astype(complex) @ np.vstack(basis)).reshape(nd, nd, -1)


def road_forcing(car: Car, s) -> np.ndarray:
    """F(s) = K_t + s C_t, shape (n, n_dofs, n_corners) [N/m]."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    return _forcing_t(car, s).transpose(2, 0, 1)


def _forcing_t(car: Car, s: np.ndarray) -> np.ndarray:
    """F(s) with frequency last, (n_dofs, n_corners, n)."""
    return mech.road_stiffness(car)[:, :, None] + mech.road_damping(car)[:, :, None] * s


#: A pivot of the unpivoted LDL^T smaller than this times its diagonal entry
#: before elimination sends that frequency to the pivoted solve.
_PIVOT_FLOOR = 1e-8


def _ldl_solve_t(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """X with A X = B for complex symmetric A, frequency last: a (N, N, n), b (N, m, n).

    LDL^T without pivoting, every step a contiguous vector operation over the
    frequencies (numpy's batched solve spends most of its time per matrix at
    this size).  D(s) of a car is complex symmetric and its leading blocks
    stay far from singular, but a frequency where a pivot falls below
    :data:`_PIVOT_FLOOR` of its own diagonal entry (the elimination cancelled
    it) is solved again with partial pivoting.
    """
    n_dof = a.shape[0]
    a0, a = a, a.copy()
    x = b.astype(complex, copy=True)
    small = np.zeros(a.shape[-1], dtype=bool)
    for k in range(n_dof):
        d = a[k, k]
        # the Schur updates cancelled the pivot down from its own diagonal entry
        small |= np.abs(d) <= _PIVOT_FLOOR * np.abs(a0[k, k])
        inv = 1.0 / np.where(d == 0, 1.0, d)
        lk = a[k, k + 1:] * inv                        # l_ik = a_ki / d_k, i > k
        for i in range(k + 1, n_dof):
            a[i, i:] -= lk[i - k - 1] * a[k, i:]       # upper triangle only
            x[i] -= lk[i - k - 1] * x[k]
        a[k, k + 1:] = lk
        x[k] *= inv
    for k in range(n_dof - 2, -1, -1):
        for j in range(k + 1, n_dof):
            x[k] -= a[k, j] * x[j]
    if np.any(small):
        try:
            x[:, :, small] = np.linalg.solve(a0[:, :, small].transpose(2, 0, 1),
                                             b[:, :, small].transpose(2, 0, 1)).transpose(1, 2, 0)
        except np.linalg.LinAlgError:
            x[:, :, small] = np.nan                     # singular: the caller reports it
    return x


def _solve(car: Car, s) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = _ldl_solve_t(_stiffness_t(car, s), _forcing_t(car, s)).transpose(2, 0, 1)
    bad = ~np.all(np.isfinite(t), axis=(1, 2))
    if np.any(bad):
        raise ModelError(f"the dynamic stiffness is singular at f = {abs(s[bad][0]) / 2 / np.pi:g} "
                         "Hz (an undamped resonance exactly on the grid): move the grid or add "
                         "damping")
    return t


def frf(car: Car, freqs_hz) -> np.ndarray:
    """Displacement FRFs T(j omega), shape (n_freq, n_dofs, n_corners).

    Rows :attr:`Car.dofs` [m/m, rad/m], columns the road height under each
    corner (:attr:`Car.corner_names`).
    """
    from ..vehicle import check_freqs_hz
    check_car(car)
    s = 2j * np.pi * check_freqs_hz(freqs_hz)
    return _solve(car, s)


def output_names(car: Car) -> tuple:
    """Names of the rows of :func:`output_frf`."""
    acc = ("bounce_acc",) + (("roll_acc",) if car.has_roll else ()) + \
        (("pitch_acc",) if car.has_pitch else ())
    return acc + tuple(f"tyre_force_{c}" for c in car.corner_names) + \
        tuple(f"deflection_{c}" for c in car.corner_names)


def outputs(car: Car, s, t: np.ndarray) -> np.ndarray:
    """Output FRFs (accelerations, tyre forces, deflections) from ``t`` at ``s``."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    n = len(car.corners)
    nb = len(car.body_dofs)
    acc = s[:, None, None] ** 2 * t[:, n:n + nb]
    tyre = road_forcing(car, s)[:, :n]                              # diag(k_t + s c_t)
    force = tyre - np.einsum("nij,njk->nik", tyre, t[:, :n])        # F (xi - z_w)
    defl = np.einsum("ij,njk->nik", mech.strut_rows(car), t)
    return np.concatenate([acc, force, defl], axis=1)


def output_frf(car: Car, freqs_hz) -> np.ndarray:
    """Output FRFs, shape (n_freq, n_outputs, n_corners), rows :func:`output_names`."""
    from ..vehicle import check_freqs_hz
    check_car(car)
    s = 2j * np.pi * check_freqs_hz(freqs_hz)
    return outputs(car, s, _solve(car, s))


def static_deflection(car: Car, force) -> np.ndarray:
    """Static displacement D(0)^-1 f of the car under generalised forces ``f``."""
    return np.linalg.solve(dynamic_stiffness(car, [0.0])[0].real, np.asarray(force, dtype=float))
