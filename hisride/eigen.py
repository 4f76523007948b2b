"""The eigenbasis of a state matrix, as the modal expansions use it.

H(s) = C V diag(1 / (s - lambda)) V^-1 B + D needs V^-1 and a measure of how
far the expansion can be trusted: the 1-norm condition number
||V||_1 ||V^-1||_1 (within a factor n of the 2-norm's, and no SVD).
"""

from __future__ import annotations

import numpy as np

__all__ = ["eigenbasis_inverse"]


def eigenbasis_inverse(vec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """V^-1 and the 1-norm condition number of eigenvector matrices.

    Parameters
    ----------
    vec : ndarray, shape (..., n, n)
        One eigenvector matrix or a stack of them.

    Returns
    -------
    inv : ndarray, shape (..., n, n)
        V^-1; inf everywhere for a singular V (a defective matrix has no
        eigenbasis).
    cond : float or ndarray, shape (...)
        ||V||_1 ||V^-1||_1 (inf for a singular V).
    """
    try:
        inv = np.linalg.inv(vec)
    except np.linalg.LinAlgError:
        if vec.ndim == 2:
            inv = np.full_like(vec, np.inf)
        else:           # only the singular ones of the stack
            inv = np.stack([eigenbasis_inverse(v)[0] for v in vec])
    with np.errstate(invalid="ignore"):       # 0 * inf: a singular V, read as inf
        cond = np.abs(vec).sum(axis=-2).max(axis=-1) * np.abs(inv).sum(axis=-2).max(axis=-1)
    return inv, np.where(np.isnan(cond), np.inf, cond)
