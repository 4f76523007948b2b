"""Step 3 of :mod:`hisride.reduce`: the reference FRFs a candidate is judged
against (the exact model or the full system), the batched screen and the
judge."""

from __future__ import annotations

import functools

import numpy as np

from ..accuracy import MAG_BOUND, entry_errors, exact_reference
from ..eigen import eigenbasis_inverse
from ..errors import ParameterError
from ..mechanics import DOFS
from ..params import Vehicle
from ..statespace import ROAD_INPUTS
from ..vehicle import OUTPUTS, frf as exact_frf, outputs_from_frf
from .construct import _frf, _resolvent, _spa, fast_split

#: Above-band magnitude allowance over the reference's largest value [-].
ROLLOFF_FACTOR = 1.1
#: The roll-off check spans f_hi .. ROLLOFF_SPAN * f_hi [-].
ROLLOFF_SPAN = 5.0
_ROLLOFF_POINTS = 401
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
        """The judged block (B, C, D, D_1, B_1): with a vehicle the height
        response T(s) = G_xi(s) + s G_xidot(s) as one system,
        C (sI - A)^-1 (B_0 + A B_1) + (D_0 + C B_1) + s D_1 (from
        s (sI - A)^-1 = I + A (sI - A)^-1, exact for any realisation), so the
        rate inputs cost no second response; D_1 and B_1 (the rate columns)
        None without one."""
        b, c, d = b[:, self.cols], c[self.rows], d[np.ix_(self.rows, self.cols)]
        if self.v is None:
            return b, c, d, None, None
        b1 = b[:, 2:]
        return b[:, :2] + a @ b1, c, d[:, :2] + c @ b1, d[:, 2:], b1

    def _responses(self, a, b, c, d, omega):
        b, c, d, d1, _ = self._select(a, b, c, d)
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
            bb[i, :r], cc[i, :, :r], dd[i], d1_i, b1_i = self._select(a, b, c, d)
            if d1_i is not None:
                d1[i], b1[i, :r] = d1_i, b1_i
        lam, vec = np.linalg.eig(aa)
        inv, cond = eigenbasis_inverse(vec)
        alone = cond >= 1e8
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


def _excess(mag, phase, roll, bound_mag, bound_phase) -> float:
    return float(max(np.max(mag) / bound_mag, np.max(phase) / bound_phase, np.max(roll)))
