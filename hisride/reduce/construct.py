"""Steps 1 and 2 of :mod:`hisride.reduce`: the fast modes residualised on
the Schur subspace, the scaled balanced realisation and its singular
perturbation approximations (and the modal FRF the search judges with)."""

from __future__ import annotations


import numpy as np
import scipy.linalg as sla

from ..eigen import eigenbasis_inverse
from ..errors import ModelError

#: Hankel singular values below this fraction of the largest are the
#: non-minimal part (dropped outright: it does not reach the outputs).
_HSV_RTOL = 1e-10
#: Grid points for the input/output scaling of step 2.
_SCALE_POINTS = 201


def fast_split(a, b, c, d, limit: float):
    """Residualise the modes with |lambda| > ``limit`` (step 1 of the module docstring).

    Parameters
    ----------
    a, b, c, d : ndarray
        A continuous-time realisation.
    limit : float
        omega_max [rad/s].

    Returns
    -------
    a_s, b_s, c_s, d_s : ndarray
        The slow part, its feedthrough including the fast part's static gain
        -C_f A_f^-1 B_f: the same G(0).
    n_fast : int
        Modes residualised.

    Raises
    ------
    ModelError
        If a fast mode is singular (a pole at 0 cannot be fast) or the two
        subspaces cannot be separated (a pole on the limit, to round-off).
    """
    n = a.shape[0]
    lam = np.linalg.eigvals(a) if n else np.zeros(0)
    if not np.any(np.abs(lam) > limit):
        return a, b, c, d, 0
    t, u, k = sla.schur(a, output="real", sort=lambda re, im: np.hypot(re, im) <= limit)
    t11, t12, t22 = t[:k, :k], t[:k, k:], t[k:, k:]
    if k:   # T11 X - X T22 = -T12 on the quasi-triangular blocks as they are (LAPACK trsyl)
        x, scale, info = sla.lapack.dtrsyl(t11, t22, -t12, isgn=-1)
        x = x / scale if info == 0 and scale > 0 else np.full_like(t12, np.nan)
    else:
        x = np.zeros((0, n - k))
    if not np.all(np.isfinite(x)):
        raise ModelError(f"the modes within {limit:.4g} rad/s cannot be separated from "
                         "the faster ones (a pole on the limit)")
    bt, ct = u.T @ b, c @ u
    b1, b2 = bt[:k] - x @ bt[k:], bt[k:]
    c1, c2 = ct[:, :k], ct[:, :k] @ x + ct[:, k:]
    d1 = d - c2 @ np.linalg.solve(t22, b2)
    return t11, b1, c1, d1, n - k


# ------------------------------------------------------ step 2: balancing

def _resolvent(omega: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """1 / (j omega - lambda) for every frequency (axis -2) and pole (axis -1),
    in real arithmetic: numpy's complex division is several times slower."""
    x = -lam.real[..., None, :]
    y = omega[:, None] - lam.imag[..., None, :]
    den = x * x + y * y
    out = np.empty(den.shape, dtype=complex)
    out.real, out.imag = x / den, -y / den
    return out


def _frf(a, b, c, d, omega) -> np.ndarray:
    """C (j omega I - A)^-1 B + D, shape (n_omega, p, m): eigen-decomposition,
    one linear solve per frequency when the eigenvectors are ill conditioned."""
    n = a.shape[0]
    if n == 0:
        return np.broadcast_to(d.astype(complex), (omega.size,) + d.shape).copy()
    lam, vec = np.linalg.eig(a)
    inv, cond = eigenbasis_inverse(vec)      # no SVD: it costs more than the rest here
    if cond < 1e8:
        cv, wb = c @ vec, inv @ b
        res = _resolvent(omega, lam)
        p, m = c.shape[0], b.shape[1]
        weights = (cv[:, :, None] * wb[None, :, :]).transpose(1, 0, 2).reshape(n, p * m)
        g = (res @ weights).reshape(omega.size, p, m)
    else:
        eye = np.eye(n)
        g = c @ np.linalg.solve(1j * omega[:, None, None] * eye - a,
                                np.broadcast_to(b, (omega.size,) + b.shape))
    g += d     # in place: a second large temporary costs more than the product here
    return g


def _psd_factor(p: np.ndarray) -> np.ndarray:
    """F with F F^T = P for a symmetric positive semidefinite Gramian P."""
    e, v = np.linalg.eigh((p + p.T) / 2)
    return v * np.sqrt(np.clip(e, 0.0, None))


def _scales(a, b, c, d, band: tuple):
    """Input and output scalings: each input's largest response over the band
    is 1, then each output's (the D part excluded: step 2 keeps it)."""
    omega = 2 * np.pi * np.linspace(band[0], band[1], _SCALE_POINTS)
    peak = np.max(np.abs(_frf(a, b, c, np.zeros_like(d), omega)), axis=0)   # (p, m)
    col = peak.max(axis=0)
    u = np.where(col > 0, 1.0 / np.where(col > 0, col, 1.0), 1.0)
    row = (peak * u).max(axis=1)
    y = np.where(row > 0, 1.0 / np.where(row > 0, row, 1.0), 1.0)
    return u, y


def _balance(a, b, c, u_scale, y_scale):
    """Balanced realisation (square-root method) of the scaled (A, B, C).

    Returns the balanced (A, B, C) in the *unscaled* input/output units and
    the Hankel singular values of the scaled system; the non-minimal part
    (sigma < :data:`_HSV_RTOL` sigma_1) is dropped.
    """
    bs, cs = b * u_scale, c * y_scale[:, None]
    p = sla.solve_continuous_lyapunov(a, -bs @ bs.T)
    q = sla.solve_continuous_lyapunov(a.T, -cs.T @ cs)
    r, l = _psd_factor(p), _psd_factor(q)
    uu, sv, vt = np.linalg.svd(l.T @ r)
    if sv.size == 0 or sv[0] <= 0:
        return a[:0, :0], b[:0], c[:, :0], sv[:0]
    m = int(np.sum(sv > _HSV_RTOL * sv[0]))
    s = sv[:m] ** -0.5
    t = (r @ vt[:m].T) * s
    w = (l @ uu[:, :m]) * s
    return w.T @ a @ t, w.T @ b, c @ t, sv


def _spa(ab, bb, cb, d, r: int):
    """Singular perturbation approximation of order r of a balanced realisation."""
    if r >= ab.shape[0]:
        return ab, bb, cb, d
    a11, a12, a21, a22 = ab[:r, :r], ab[:r, r:], ab[r:, :r], ab[r:, r:]
    m = np.linalg.solve(a22, np.hstack([a21, bb[r:]]))
    return (a11 - a12 @ m[:, :r], bb[:r] - a12 @ m[:, r:], cb[:, :r] - cb[:, r:] @ m[:, :r],
            d - cb[:, r:] @ m[:, r:])
