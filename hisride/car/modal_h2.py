"""Band-limited variance of a rational system driven through pure delays, exactly.

A car on the four-wheel road is a sum over its axles g of rational
transfers seen through the axle's delay tau_g (the rear wheels run on the
front wheels' paths, tau_g = (x_front - x_g) / V)::

    Y(j w) = sum_g e^(-j w tau_g) G_g(j w) W(j w),   G_g(s) = sum_i R_gi / (s - lambda_i)

with W unit-intensity white noise and every G_g strictly proper with the
same simple poles lambda_i (Re lambda_i < 0).  Over the one-sided band
[w1, w2] [rad/s] the variance of each output is

    E[y^2] = (1/pi) Re int_{w1}^{w2} sum_{g,h} G_g G_h^H e^(j w (tau_h - tau_g)) dw,

and the partial fractions

    1 / ((j w - lambda_i)(-j w - conj lambda_k))
        = [1 / (j w - lambda_i) + 1 / (-j w - conj lambda_k)] / (-lambda_i - conj lambda_k)

leave one integral, J(a, tau) = int_{w1}^{w2} e^(j w tau) / (j w - a) dw, with
a = lambda_i (stable) or a = -conj lambda_k (anti-stable).  With
z = j w - a it is -j e^(a tau) [F(z)] for an antiderivative F of
e^(z tau) / z continuous along the segment Re z = -Re a:

* Re a < 0 (Re z > 0): F = Ei(z tau) = -E1(-z tau) + j pi sgn(Im z);
* Re a > 0 (Re z < 0): F = -E1(-z tau)  (its branch cut, z > 0, is never met);

and e^(a tau) E1(-z tau) = e^(j w tau) g(w'), g(w') = e^(w') E1(w'),
w' = (a - j w) tau, is bounded however fast the pole (the overflowing
factors cancel analytically).  For tau = 0 the antiderivative is the
logarithm, Log z (Re a < 0) or Log(-z) (Re a > 0), each continuous on its
segment.  The expansion needs simple poles: the callers check the
eigenvector conditioning.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

__all__ = ["scaled_e1", "delayed_pole_integrals", "band_variance", "band_covariance"]

#: Below this |w| e^w E1(w) is evaluated directly; above, by its asymptotic series.
_ASYMPTOTIC_FROM = 40.0
_ASYMPTOTIC_TERMS = 45


def scaled_e1(w) -> np.ndarray:
    """g(w) = e^w E1(w) on the principal branch, for any complex w != 0.

    Direct for |w| < 40 (scipy's E1, ~1e-13 relative against mpmath over
    the plane); above, the asymptotic series sum_k (-1)^k k! / w^(k+1)
    (45 terms: the omitted term is below 1e-17 relative; the Stokes term
    near the negative real axis is ~ pi e^(Re w) < 1e-17).  Never overflows.
    """
    w = np.asarray(w, dtype=complex)
    out = np.empty_like(w)
    near = np.abs(w) < _ASYMPTOTIC_FROM
    out[near] = np.exp(w[near]) * special.exp1(w[near])
    far = w[~near]
    if far.size:
        term = 1.0 / far
        total = term.copy()
        for k in range(1, _ASYMPTOTIC_TERMS):
            term = term * (-k / far)
            total += term
        out[~near] = total
    return out


def delayed_pole_integrals(a, tau: float, omega_lo: float, omega_hi: float) -> np.ndarray:
    """J(a) = int_{omega_lo}^{omega_hi} e^(j w tau) / (j w - a) dw for each a (module docstring).

    Parameters
    ----------
    a : array_like of complex
        Poles with Re a != 0 (stable or anti-stable).
    tau : float
        Delay [s], >= 0.
    omega_lo, omega_hi : float
        Finite band edges [rad/s], 0 <= omega_lo <= omega_hi.
    """
    a = np.asarray(a, dtype=complex)
    stable = a.real < 0
    if tau == 0:
        def log_at(w):
            z = 1j * w - a
            return np.where(stable, np.log(np.where(stable, z, 1.0)),
                            np.log(np.where(stable, 1.0, -z)))
        return -1j * (log_at(omega_hi) - log_at(omega_lo))

    def primitive(w):
        arg = (a - 1j * w) * tau
        phase = np.exp(1j * w * tau)
        side = np.sign(w - a.imag)
        g = scaled_e1(arg)
        # on the real axis of w' (Im z = 0, only reachable with Re a < 0) Ei is
        # real: the mean of its two one-sided limits, i.e. the real part of g
        g = np.where(stable & (side == 0), g.real, g)
        value = -phase * g
        value[stable] += 1j * math.pi * side[stable] * np.exp(a[stable] * tau)
        return value

    return -1j * (primitive(omega_hi) - primitive(omega_lo))


def band_variance(poles, residues, delays, omega_band) -> np.ndarray:
    """E[y^2] of every output over a one-sided band (module docstring).

    Parameters
    ----------
    poles : (n,) complex
        Simple, stable poles lambda_i [rad/s].
    residues : (n_groups, n, n_out, n_w) complex
        R_gi: the residue of group g's transfer at lambda_i, from the white
        noises (unit intensity, two-sided spectral density 1) to the outputs.
    delays : (n_groups,) float
        tau_g [s] >= 0.
    omega_band : (float, float)
        Finite band [rad/s].

    Returns
    -------
    ndarray (n_out,)
        Variances in the outputs' units squared.
    """
    n_out = np.shape(residues)[2]
    return band_covariance(poles, residues, delays, omega_band,
                           (np.arange(n_out), np.arange(n_out)))


def band_covariance(poles, residues, delays, omega_band, pairs) -> np.ndarray:
    """E[y_a y_b] over a one-sided band for the output pairs ``pairs = (a, b)``
    (index arrays of equal length), as :func:`band_variance`.

    For real signals E[y_a y_b] = (1/pi) Re int sum_{g,h} G_ga G_hb^H
    e^(j w (tau_h - tau_g)) dw; the pairs (g, h) and (h, g) of groups are
    conjugate with a and b swapped, so only tau_h >= tau_g is integrated.
    """
    lam = np.asarray(poles, dtype=complex)
    res = np.asarray(residues, dtype=complex)
    tau = np.asarray(delays, dtype=float)
    ia, ib = (np.asarray(x, dtype=int) for x in pairs)
    w1, w2 = (float(x) for x in omega_band)
    kern = 1.0 / (-lam[:, None] - lam.conj()[None, :])
    order = np.argsort(tau, kind="stable")
    cache = {}
    total = np.zeros(ia.size)

    def term(g, h, a, b, t):
        # sum_ik R_g[i, a_m, :] . conj R_h[k, b_m, :] T_ik for every pair m
        ra = res[g][:, a]
        left = (t.T @ ra.reshape(ra.shape[0], -1)).reshape(ra.shape)
        return np.sum(left * res[h][:, b].conj(), axis=(0, 2)).real

    for n, g in enumerate(order):
        for h in order[n:]:
            dt = float(tau[h] - tau[g])
            if dt not in cache:
                p = delayed_pole_integrals(lam, dt, w1, w2)
                q = -delayed_pole_integrals(-lam.conj(), dt, w1, w2)
                cache[dt] = kern * (p[:, None] + q[None, :])
            total += term(g, h, ia, ib, cache[dt])
            if g != h:
                total += term(g, h, ib, ia, cache[dt])
    return total / math.pi
