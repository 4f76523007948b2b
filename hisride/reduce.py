"""A small, well-conditioned ride-band model of the LTI car, for design.

:func:`hisride.lti` is accurate but stiff: on the canonical car 34 states,
real poles down to -1.07e5 rad/s (the chamber compressibility behind the
valves), cond(A) ~ 1.4e7, and fluid-column modes at 220-250 Hz.  A model
for controller synthesis and sampled-data work needs neither the stiff
poles nor most of the states.  :func:`reduce` builds one in three steps,
each of which keeps the static gain G(0) = D - C A^-1 B exactly.

1. **Fast modes residualised.**  The ordered real Schur form
   A = U [[A_s, A_sf], [0, A_f]] U^T puts the poles with
   |lambda| <= omega_max first, where::

       omega_max = fast_factor * 2 pi f_hi      [rad/s]

   (f_hi the upper band edge; ``fast_factor`` 20 by default, 2513 rad/s =
   400 Hz on 0-20 Hz).  The Sylvester equation A_s X - X A_f = -A_sf
   decouples the two invariant subspaces exactly; the slow part keeps its
   dynamics and the fast part x_f' = A_f x_f + B_f u is replaced by its
   steady state (singular perturbation on the modal fast subspace)::

       G_1(s) = C_s (sI - A_s)^-1 B_s + D - C_f A_f^-1 B_f

   so G_1(0) = G(0), and the error is O(|s| / |lambda_f|): below 0.01 % of
   the response over the band on the canonical car, whose fast poles are
   200x and more above 20 Hz.  The limit is not lower because the rational
   model's fluid-column modes (220-250 Hz, 11-12.5x the 20 Hz edge) carry a
   quasi-static share of about (omega / omega_fluid)^2 ~ 1 % of the
   response at 20 Hz: residualising them costs 1.3 % / 2.5 deg there.  They
   are left to step 2.

2. **Balanced truncation with DC matching.**  Inputs and outputs are
   scaled (each input so that its largest response over the band is 1,
   then each output likewise), the controllability and observability
   Gramians of the slow part, A P + P A^T + B B^T = 0 and
   A^T Q + Q A + C^T C = 0, are factored (P = R R^T, Q = L L^T), and the
   square-root method, L^T R = U Sigma V^T, T = R V Sigma^-1/2,
   W = L U Sigma^-1/2, gives the balanced realisation (W^T A T, W^T B, C T)
   with Hankel singular values sigma_i.  An order-r model is its singular
   perturbation approximation (``control.balred(..., method="matchdc")``
   without slycot's per-order cost)::

       A_r = A_11 - A_12 A_22^-1 A_21,   B_r = B_1 - A_12 A_22^-1 B_2,
       C_r = C_1 - C_2 A_22^-1 A_21,     D_r = D_1 - C_2 A_22^-1 B_2,

   stable, exact at s = 0, and within 2 sum_{i>r} sigma_i of the scaled
   slow model in H-infinity norm.  Any pole the approximation leaves above
   omega_max is residualised as in step 1 (so no pole of the result is
   faster than omega_max).

3. **Smallest order within the bound.**  r = 1, 2, ... is tried until the
   model is within :data:`hisride.accuracy.MAG_BOUND` (1 %) and
   :data:`hisride.accuracy.PHASE_BOUND_DEG` (1 deg) over the band, with the
   normalisation of :mod:`hisride.accuracy`, and rolls off above the band
   (:data:`ROLLOFF_FACTOR`, below).  With a vehicle the reference is the
   *exact* model (T and H, as :func:`hisride.accuracy.accuracy`); without
   one it is the full system itself (every output, every input).

Roll-off criterion: over f_hi .. :data:`ROLLOFF_SPAN` f_hi (20-100 Hz on
0-20 Hz) every entry of T and H satisfies::

    max |G_red| <= ROLLOFF_FACTOR * max |G_ref| + MAG_BOUND * N

(maxima over that span, N the entry's normaliser over the band): no
resonance or plateau above the band that the reference has not.

Measured on the canonical car (``benchmarks/bench_reduce.py``): 34 states
-> 28 after step 1 -> 17, 0.58 % / 0.69 deg against the exact model (the
full model: 0.72 % / 0.64 deg), cond(A) 1.4e7 -> 246; orders 14-16 miss
the phase bound by 5-20 %.  A conventional car (no hydraulics: 8 states, no fast pole, exact)
is returned unchanged.

The search is most of the time (the construction is ~2 ms): the orders are
screened six at a time on one batched eigen-decomposition (padded, the rate
inputs folded into the height form, fast modes as their static gains;
tested equal to each candidate judged alone), and only an order that passes
the screen is split, judged on every fourth point, then on the whole grid.
18 ms for the canonical car's whole search (goal 20 ms; 43 ms order by order).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg as sla

from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, entry_errors, exact_reference
from .errors import ModelError, ParameterError
from .mechanics import DOFS
from .params import Vehicle
from .statespace import ROAD_INPUTS
from .vehicle import OUTPUTS, check_band, frf as exact_frf, outputs_from_frf

__all__ = ["FAST_FACTOR", "ROLLOFF_FACTOR", "ROLLOFF_SPAN", "Reduction", "reduce", "reduction",
           "reduce_for", "fast_split"]

#: Default fast-pole limit, in multiples of the upper band edge [rad/s per rad/s].
FAST_FACTOR = 20.0
#: Above-band magnitude allowance over the reference's largest value [-].
ROLLOFF_FACTOR = 1.1
#: The roll-off check spans f_hi .. ROLLOFF_SPAN * f_hi [-].
ROLLOFF_SPAN = 5.0
_ROLLOFF_POINTS = 401
#: Hankel singular values below this fraction of the largest are the
#: non-minimal part (dropped outright: it does not reach the outputs).
_HSV_RTOL = 1e-10
#: Grid points for the input/output scaling of step 2.
_SCALE_POINTS = 201
#: Candidates are screened on every 20th point of the band grid (without
#: the roll-off check), then on every _MEDIUM_STEP-th, with the whole grid's
#: normalisers: a subset's errors never exceed the grid's, so a candidate
#: above the bound there is above it on the grid and its full judge is
#: skipped.  One up to _SCREEN_SLACK outside on the coarse points is kept
#: (not judged) for the "best of all" when no order passes.
_SCREEN_STEP = 20
_SCREEN_SLACK = 1.5
_MEDIUM_STEP = 4
# Orders screened together (one batched eigen-decomposition).
_SCREEN_BATCH = 6


@dataclass(frozen=True)
class Reduction:
    """A reduced ride-band model and what it achieves.

    Attributes
    ----------
    sys : control.StateSpace
        The reduced system: the full system's inputs and outputs (labels
        kept), states ``red_0`` ... ``red_<n-1>``.
    n_full : int
        States of the full system.
    n_slow : int
        States left after the fast modes are residualised (step 1).
    n_states : int
        States of the reduced system.
    fast_limit_rad_s : float
        omega_max [rad/s]: no pole of :attr:`sys` is faster.
    hsv : ndarray
        Hankel singular values of the scaled slow model (step 2) [-].
    max_mag, max_phase_deg : float
        Errors against the reference over the band [-], [deg].
    worst : str
        The worst entry, ``"<output>/<input>"``.
    rolloff : float
        Worst above-band ratio of the roll-off criterion (<= 1 passes) [-].
    reference : str
        ``"exact"`` (against the exact model of a vehicle) or ``"full"``.
    cond_full, cond_reduced : float
        2-norm condition numbers of A before and after [-].
    band_hz : tuple of float
    """

    sys: control.StateSpace
    n_full: int
    n_slow: int
    n_states: int
    fast_limit_rad_s: float
    hsv: np.ndarray
    max_mag: float
    max_phase_deg: float
    worst: str
    rolloff: float
    reference: str
    cond_full: float
    cond_reduced: float
    band_hz: tuple

    def within(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> bool:
        """True when both bounds hold and the model rolls off (always, for a
        reduction :func:`reduction` returns)."""
        return self.max_mag <= mag and self.max_phase_deg <= phase_deg and self.rolloff <= 1.0


# --------------------------------------------------------------- arguments

def _check_sys(sys) -> tuple:
    if not isinstance(sys, control.StateSpace):
        raise ParameterError("sys", sys, "must be a control.StateSpace (e.g. hisride.lti(car))")
    if not control.isctime(sys, strict=True):
        raise ParameterError("sys.dt", sys.dt, "must be 0 (a continuous-time system; "
                             "discretise the reduced model afterwards)")
    mats = tuple(np.array(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise ParameterError("sys", sys.name, "must have finite A, B, C, D")
    return mats


def _check_factor(value, name: str, low: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value) or value <= low:
        raise ParameterError(name, value, f"must be a finite number > {low:g}")
    return float(value)


def _band(band_hz) -> tuple[float, float]:
    return check_band(band_hz, finite="(the band the reduced model is accurate over)")


# ----------------------------------------------------------- step 1: modes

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


def _inv_or_inf(v: np.ndarray) -> np.ndarray:
    """V^-1, or inf everywhere for a singular V (no eigenbasis: the caller then
    reads an infinite condition number)."""
    try:
        return np.linalg.inv(v)
    except np.linalg.LinAlgError:
        return np.full_like(v, np.inf)


def _frf(a, b, c, d, omega) -> np.ndarray:
    """C (j omega I - A)^-1 B + D, shape (n_omega, p, m): eigen-decomposition,
    one linear solve per frequency when the eigenvectors are ill conditioned."""
    n = a.shape[0]
    if n == 0:
        return np.broadcast_to(d.astype(complex), (omega.size,) + d.shape).copy()
    lam, vec = np.linalg.eig(a)
    inv = _inv_or_inf(vec)
    # 1-norm condition number (an SVD per call costs more than the rest here)
    if np.abs(vec).sum(axis=0).max() * np.abs(inv).sum(axis=0).max() < 1e8:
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


# ---------------------------------------------------- step 3: the reference

class _Reference:
    """The FRFs a candidate is judged against, and the judge."""

    def __init__(self, v: Vehicle | None, sys_labels, full, band, n_freq: int):
        self.v = v
        inputs, outputs = sys_labels
        lo, hi = band
        self.above = 2 * np.pi * np.linspace(hi, ROLLOFF_SPAN * hi, _ROLLOFF_POINTS)
        if v is not None:
            try:
                self.rows = [outputs.index(n) for n in list(DOFS) + list(OUTPUTS)]
                self.cols = [inputs.index(n) for n in ROAD_INPUTS]
            except ValueError:
                raise ParameterError("sys", f"inputs {inputs}, outputs {outputs}",
                                     "must carry the signals of hisride.lti (inputs "
                                     f"{', '.join(ROAD_INPUTS)}; outputs {', '.join(DOFS)}, "
                                     f"{', '.join(OUTPUTS)}) to be checked against the "
                                     "exact model") from None
            f, t, h, floor_t, floor_h = _exact_reference(v, band, n_freq)
            self.names = ([(o, i) for o in DOFS for i in ROAD_INPUTS[:2]]
                          + [(o, i) for o in OUTPUTS for i in ROAD_INPUTS[:2]])
            self.grid = 2 * np.pi * f
            self.exact = np.concatenate([t, h], axis=1)
            self.floor = None if floor_t is None else np.concatenate([floor_t, floor_h])
            exact_above = np.abs(np.concatenate(_exact_above(v, hi), axis=1))
            self.above_ref = np.maximum(exact_above,
                                        np.abs(self._responses(*full, self.above)))
        else:
            self.rows, self.cols = list(range(len(outputs))), list(range(len(inputs)))
            self.names = [(o, i) for o in outputs for i in inputs]
            f = np.linspace(lo, hi, n_freq)
            self.grid = 2 * np.pi * f
            self.exact = _frf(*full, self.grid)
            self.floor = None
            self.above_ref = _frf(*full, self.above)
        peak = np.max(np.abs(self.exact), axis=0)
        self.scale = peak if self.floor is None else np.maximum(peak, self.floor)
        self.above_cap = ROLLOFF_FACTOR * np.max(np.abs(self.above_ref), axis=0) \
            + MAG_BOUND * self.scale
        sub = np.unique(np.r_[np.arange(0, self.grid.size, _SCREEN_STEP), self.grid.size - 1])
        self.coarse = (self.grid[sub], self.exact[sub])
        sub = np.unique(np.r_[np.arange(0, self.grid.size, _MEDIUM_STEP), self.grid.size - 1])
        self.medium = (self.grid[sub], self.exact[sub])

    def _select(self, a, b, c, d):
        """The judged block (B, C, D, D_1): with a vehicle the height
        response T(s) = G_xi(s) + s G_xidot(s) as one system,
        C (sI - A)^-1 (B_0 + A B_1) + (D_0 + C B_1) + s D_1 (from
        s (sI - A)^-1 = I + A (sI - A)^-1, exact for any realisation), so the
        rate inputs cost no second response; D_1 None without one."""
        b, c, d = b[:, self.cols], c[self.rows], d[np.ix_(self.rows, self.cols)]
        if self.v is None:
            return b, c, d, None
        b1 = b[:, 2:]
        return b[:, :2] + a @ b1, c, d[:, :2] + c @ b1, d[:, 2:]

    def _responses(self, a, b, c, d, omega):
        b, c, d, d1 = self._select(a, b, c, d)
        g = _frf(a, b, c, d, omega)
        if d1 is not None and np.any(d1):
            g += 1j * omega[:, None, None] * d1
        return g

    def screen(self, cands, limit: float, bound_mag: float, bound_phase: float) -> np.ndarray:
        """The coarse judge's excess of several candidates at once, each with
        its poles beyond ``limit`` residualised (``inf``: unstable).

        The candidates (A, B, C, D) are padded to one size with decoupled
        modes at -1 rad/s (no B, no C: they add nothing to the response) and
        expanded on one batched eigen-decomposition: one call per batch of
        orders rather than a dozen per order.  A residualised mode
        contributes its static gain, -r_i / lambda_i for every frequency,
        which is what :func:`fast_split` leaves of it.  A candidate whose
        eigenvectors are ill conditioned (1-norm condition >= 1e8) is split
        and judged alone (:meth:`judge`).
        """
        grid, exact = self.coarse
        k, n = len(cands), max(c[0].shape[0] for c in cands)
        p, m = exact.shape[1:]
        aa = np.tile(-np.eye(n), (k, 1, 1))
        bb = np.zeros((k, n, m))
        b1 = np.zeros((k, n, m))
        cc = np.zeros((k, p, n))
        dd = np.empty((k, p, m))
        d1 = np.zeros((k, p, m))
        for i, (a, b, c, d) in enumerate(cands):
            r = a.shape[0]
            aa[i, :r, :r] = a
            bb[i, :r], cc[i, :, :r], dd[i], d1_i = self._select(a, b, c, d)
            if d1_i is not None:
                d1[i], b1[i, :r] = d1_i, b[:, self.cols[2:]]
        lam, vec = np.linalg.eig(aa)
        try:
            inv = np.linalg.inv(vec)
        except np.linalg.LinAlgError:   # one is defective: it is judged alone
            inv = np.stack([_inv_or_inf(x) for x in vec])
        alone = (np.abs(vec).sum(axis=1).max(axis=1)
                 * np.abs(inv).sum(axis=1).max(axis=1)) >= 1e8
        fast = np.abs(lam) > limit
        lam_f = np.where(fast, lam, 1.0)
        cv = cc @ vec
        weights = (cv[:, :, :, None] * (inv @ bb)[:, None, :, :]).transpose(0, 2, 1, 3)
        res = _resolvent(grid, lam)                                        # (k, w, n)
        res = np.where(fast[:, None, :], -1.0 / lam_f[:, None, :], res)
        g = (res @ weights.reshape(k, n, -1)).reshape(k, grid.size, p, m)
        g += dd[:, None]
        # s D_1, plus a residualised mode's s-term on the rate inputs,
        # -s c_f b1_f / lambda_f (its height-form weight lacks it)
        d1 = d1 - (cv * np.where(fast, 1.0 / lam_f, 0.0)[:, None, :]) @ (inv @ b1)
        if np.any(d1):
            g += 1j * grid[None, :, None, None] * d1[:, None]
        mag, phase = entry_errors(g.swapaxes(0, 1), exact[:, None], self.scale)
        out = np.maximum(mag.max(axis=(1, 2)) / bound_mag, phase.max(axis=(1, 2)) / bound_phase)
        out[np.where(fast, -1.0, lam.real).max(axis=1) >= 0] = np.inf
        for i in np.flatnonzero(alone):
            cand = fast_split(*cands[i], limit)[:4]
            lam_i = np.linalg.eigvals(cand[0]) if cand[0].size else np.zeros(0)
            out[i] = np.inf if np.any(lam_i.real >= 0) else \
                _excess(*self.judge(*cand, coarse=True), bound_mag, bound_phase)
        return out

    def judge(self, a, b, c, d, coarse: bool = False, medium: bool = False):
        """(mag, phase, rolloff) arrays per entry of the candidate; ``coarse``:
        on every :data:`_SCREEN_STEP`-th point of the band grid (to rank only);
        ``medium``: every :data:`_MEDIUM_STEP`-th (no roll-off).  A subset of the
        grid with the whole grid's normaliser: its errors never exceed the full
        judge's, so a candidate it fails, the full judge fails."""
        if coarse or medium:
            grid, exact = self.coarse if coarse else self.medium
            g = self._responses(a, b, c, d, grid)
            mag, phase = entry_errors(g, exact, self.scale)   # the whole grid's normaliser
            return mag, phase, np.zeros_like(mag)
        # the band and the roll-off span in one evaluation (one decomposition)
        g = self._responses(a, b, c, d, np.concatenate([self.grid, self.above]))
        mag, phase = entry_errors(g[:self.grid.size], self.exact, self.scale)
        above = np.max(np.abs(g[self.grid.size:]), axis=0)
        cap = np.where(self.above_cap > 0, self.above_cap, 1.0)
        roll = np.where(self.above_cap > 0, above / cap, np.where(above > 0, np.inf, 0.0))
        return mag, phase, roll


@functools.lru_cache(maxsize=64)
def _exact_reference(v: Vehicle, band: tuple, n_freq: int):
    return exact_reference(v, band, n_freq)


@functools.lru_cache(maxsize=64)
def _exact_above(v: Vehicle, hi: float):
    f = np.linspace(hi, ROLLOFF_SPAN * hi, _ROLLOFF_POINTS)
    t = exact_frf(v, f)
    return t, outputs_from_frf(v, 2j * np.pi * f, t)


def _screened(ref: _Reference, ab, bb, cb, d, top: int, limit: float, mag: float,
              phase: float):
    """(r, candidate, coarse excess) for r = 0..top in order, screened
    :data:`_SCREEN_BATCH` orders at a time (a search that stops early builds
    and screens at most one batch more than it needs)."""
    for start in range(0, top + 1, _SCREEN_BATCH):
        orders = range(start, min(start + _SCREEN_BATCH, top + 1))
        cands = [_spa(ab, bb, cb, d, r) for r in orders]
        yield from zip(orders, cands, ref.screen(cands, limit, mag, phase))


def _cond(a) -> float:
    return float(np.linalg.cond(a)) if a.size else 1.0


def _excess(mag, phase, roll, bound_mag, bound_phase) -> float:
    return float(max(np.max(mag) / bound_mag, np.max(phase) / bound_phase, np.max(roll)))


# ----------------------------------------------------------------- public

def reduction(sys: control.StateSpace, v: Vehicle | None = None, band_hz=(0.0, 20.0),
              fast_factor: float = FAST_FACTOR, n_freq: int = 2001,
              mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG,
              name: str | None = None) -> Reduction:
    """Reduce ``sys`` to the smallest ride-band model within the bound (module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time, stable, e.g. ``hisride.lti(car)``.
    v : Vehicle, optional
        The car ``sys`` models.  Given: the bound is checked against the
        exact model of ``v`` (T and H as :func:`hisride.accuracy.accuracy`;
        ``sys`` must carry :data:`hisride.statespace.ROAD_INPUTS` and the DOF
        and :data:`hisride.vehicle.OUTPUTS` outputs), and a car without
        hydraulics is returned unchanged.  None: checked against ``sys``
        itself, every output and input.
    band_hz : (float, float)
        Band [Hz], 0 <= low < high, finite.
    fast_factor : float
        omega_max = fast_factor * 2 pi band_hz[1] [rad/s], > 1: poles beyond
        are residualised and none of the result is faster.
    n_freq : int
        Points of the uniform comparison grid over the band, >= 2.
    mag, phase_deg : float
        The bound [-], [deg] (default 1 %, 1 deg).
    name : str, optional
        System name of the result (default ``sys.name``).

    Returns
    -------
    Reduction

    Raises
    ------
    ParameterError
        Bad arguments (not a continuous StateSpace, non-finite matrices, a
        band or factor out of range, signals missing for the exact check).
    ModelError
        If ``sys`` is not stable, or no order meets the bound (the message
        names the best order and its error).

    Examples
    --------
    >>> import hisride
    >>> car = hisride.typical()
    >>> red = reduction(hisride.lti(car), car)
    >>> red.n_full, red.n_states, red.within()
    (34, 17, True)
    """
    a, b, c, d = _check_sys(sys)
    lo, hi = _band(band_hz)
    if hi <= 0:
        raise ParameterError("band_hz", band_hz, "must have a high edge > 0 [Hz]")
    fast_factor = _check_factor(fast_factor, "fast_factor", 1.0)
    mag = _check_factor(mag, "mag", 0.0)
    phase_deg = _check_factor(phase_deg, "phase_deg", 0.0)
    if isinstance(n_freq, bool) or not isinstance(n_freq, (int, np.integer)) or n_freq < 2:
        raise ParameterError("n_freq", n_freq, "must be an integer >= 2")
    if v is not None and not isinstance(v, Vehicle):
        raise ParameterError("v", v, "must be a hisride Vehicle or None")
    if name is not None and (not isinstance(name, str) or not name):
        raise ParameterError("name", name, "must be a non-empty str (the system name)")
    name = sys.name if name is None else name
    limit = fast_factor * 2 * np.pi * hi
    lam = np.linalg.eigvals(a) if a.size else np.zeros(0)
    if np.any(lam.real >= 0):
        raise ModelError(f"system {sys.name!r} is not stable (largest real part of a pole "
                         f"{lam.real.max():.4g} rad/s): only a stable system can be reduced")
    ref = _Reference(v, (sys.input_labels, sys.output_labels), (a, b, c, d), (lo, hi),
                     int(n_freq))
    cond_full = _cond(a)
    if v is not None and v.hydraulics is None:
        m_, p_, r_ = ref.judge(a, b, c, d)
        return _result(sys.copy(name=name) if name != sys.name else sys, a, b, c, d,
                       ref, m_, p_, r_, a.shape[0], a.shape[0], limit, np.zeros(0),
                       cond_full, (lo, hi), keep=True)
    a1, b1, c1, d1, _ = fast_split(a, b, c, d, limit)
    u_scale, y_scale = _scales(a1, b1, c1, d1, (lo, hi))
    weightings = [y_scale]
    if v is not None:   # a second try: the checked outputs (T, H) weigh 10x the others
        others = np.ones(y_scale.size, dtype=bool)
        others[ref.rows] = False
        weightings.append(np.where(others, 0.1 * y_scale, y_scale))
    best = None
    skipped = []          # candidates the strict screen failed: judged only if none passes

    def consider(best, score, r, cand, errs, hsv):
        if best is None or (score <= 1.0 and (best[0] > 1.0 or r < best[1])) \
                or (best[0] > 1.0 and score < best[0]):
            return (score, r, cand, errs, hsv)
        return best

    for weights in weightings:
        ab, bb, cb, hsv = _balance(a1, b1, c1, u_scale, weights)
        top = ab.shape[0] if best is None or best[0] > 1.0 else best[1] - 1
        for r, cand, coarse in _screened(ref, ab, bb, cb, d1, top, limit, mag, phase_deg):
            if coarse == np.inf or (coarse > _SCREEN_SLACK and r < ab.shape[0]):
                continue                                        # unstable, or far outside
            if coarse > 1.0:     # outside on a subset: outside on the grid
                skipped.append((r, cand, hsv))
                continue
            cand = fast_split(*cand, limit)[:4]
            if _excess(*ref.judge(*cand, medium=True), mag, phase_deg) > 1.0:
                skipped.append((r, cand, hsv))
                continue
            errs = ref.judge(*cand)
            score = _excess(*errs, mag, phase_deg)
            best = consider(best, score, r, cand, errs, hsv)
            if score <= 1.0:
                break
    if best is None or best[0] > 1.0:
        for r, cand, hsv_r in skipped:        # none passed: the best of all, as judged fully
            cand = fast_split(*cand, limit)[:4]
            errs = ref.judge(*cand)
            best = consider(best, _excess(*errs, mag, phase_deg), r, cand, errs, hsv_r)
    if best is None:
        raise ModelError(f"no stable reduced model of {sys.name!r} was found")
    score, r, cand, errs, hsv = best
    if score > 1.0:
        out, inp, m_, p_ = _worst(ref, *errs, mag, phase_deg)
        raise ModelError(
            f"no reduced model of {sys.name!r} (from {a.shape[0]} states, poles beyond "
            f"{limit:.4g} rad/s residualised) meets {mag:.2%}, {phase_deg:g} deg over "
            f"{lo:g}-{hi:g} Hz against the {'exact' if v is not None else 'full'} model with "
            f"roll-off above it: the best ({cand[0].shape[0]} states) is "
            f"{np.max(errs[0]):.2%}, {np.max(errs[1]):.2f} deg, roll-off ratio "
            f"{np.max(errs[2]):.3g}, worst at {out}/{inp} ({m_:.2%}, {p_:.2f} deg); use the "
            "full model, or a higher fast_factor")
    ar, br, cr, dr = cand
    n = ar.shape[0]
    red = control.ss(ar, br, cr, dr, inputs=list(sys.input_labels),
                     outputs=list(sys.output_labels), states=[f"red_{i}" for i in range(n)],
                     name=name)
    return _result(red, *cand, ref, *errs, a.shape[0], a1.shape[0], limit, hsv, cond_full,
                   (lo, hi))


def _worst(ref, mag, phase, roll, bound_mag, bound_phase):
    score = np.maximum(np.maximum(mag / bound_mag, phase / bound_phase), roll).ravel()
    k = int(np.argmax(score))
    out, inp = ref.names[k]
    return out, inp, float(mag.ravel()[k]), float(phase.ravel()[k])


def _result(red, a, b, c, d, ref, mag, phase, roll, n_full, n_slow, limit, hsv, cond_full,
            band, keep=False) -> Reduction:
    out, inp, _, _ = _worst(ref, mag, phase, roll, MAG_BOUND, PHASE_BOUND_DEG)
    return Reduction(sys=red, n_full=n_full, n_slow=n_slow, n_states=a.shape[0],
                     fast_limit_rad_s=float(limit), hsv=np.asarray(hsv),
                     max_mag=float(np.max(mag)), max_phase_deg=float(np.max(phase)),
                     worst=f"{out}/{inp}", rolloff=float(np.max(roll)),
                     reference="exact" if ref.v is not None else "full",
                     cond_full=cond_full, cond_reduced=cond_full if keep else _cond(a),
                     band_hz=tuple(float(x) for x in band))


def reduce(sys: control.StateSpace, v: Vehicle | None = None, band_hz=(0.0, 20.0),
           fast_factor: float = FAST_FACTOR, n_freq: int = 2001,
           mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG,
           name: str | None = None) -> control.StateSpace:
    """The reduced system of :func:`reduction` (same arguments and errors).

    Returns
    -------
    control.StateSpace
        Inputs and outputs of ``sys`` (labels kept), states ``red_<i>``; no
        pole faster than ``fast_factor`` x 2 pi ``band_hz[1]`` rad/s; the
        static gain of ``sys``.

    Examples
    --------
    >>> import hisride, control
    >>> car = hisride.typical()
    >>> red = reduce(hisride.lti(car), car)
    >>> red.nstates, red.input_labels == hisride.lti(car).input_labels
    (17, True)
    """
    return reduction(sys, v, band_hz, fast_factor, n_freq, mag, phase_deg, name).sys


def reduce_for(v: Vehicle, sys: control.StateSpace | None = None, band_hz=(0.0, 20.0),
               name: str | None = None, **kwargs) -> control.StateSpace:
    """The ride-band model of a car: :func:`reduce` checked against its exact model.

    The hook of ``hisride.lti(car, reduce=True)``.

    Parameters
    ----------
    v : Vehicle
    sys : control.StateSpace, optional
        The full model (default ``hisride.lti(v, band_hz=band_hz)``).
    band_hz : (float, float)
        Band [Hz].
    name : str, optional
        System name (default ``sys.name``).
    **kwargs
        ``fast_factor``, ``n_freq``, ``mag``, ``phase_deg`` of :func:`reduction`.
    """
    if not isinstance(v, Vehicle):
        raise ParameterError("v", v, "must be a hisride Vehicle (e.g. hisride.typical())")
    if sys is None:
        from .statespace import lti
        sys = lti(v, band_hz=band_hz)
    return reduction(sys, v, band_hz, name=name, **kwargs).sys
