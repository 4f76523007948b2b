"""Quadrature x road x weighting tables and the per-panel sums of a batch.

The tracks are split into uncorrelated in-phase and anti-phase inputs
(:func:`hisride.road.track_psds`); every speed and weighting is a weight vector
on the same responses, one table per panel; a panel's sums are one small
matrix product (:func:`_reduce_dense`), or per-node factors where the road
coherence varies by design (:func:`_reduce_factors`).
"""

from __future__ import annotations

import numpy as np

from ...iso2631 import polynomials
from ...road import track_psds


_OUT = {  # output -> (signal, ISO 2631 weighting or None)
    "bounce_acc_wk": ("bounce", "Wk"), "roll_acc_we": ("roll", "We"),
    "tyre_force_left": ("tyre_l", None), "tyre_force_right": ("tyre_r", None),
    "deflection_left": ("defl_l", None), "deflection_right": ("defl_r", None),
    "bounce_acc": ("bounce", None), "roll_acc": ("roll", None),
}


class _Weights:
    """Quadrature x road x weighting weights per (signal, combo), for a set of panels."""

    def __init__(self, outputs, speeds, road, signals_of):
        self.outputs, self.speeds, self.road = outputs, speeds, road
        self.signals_of = signals_of        # {signal: [output indices]}

    def factors(self, f, b) -> dict:
        """Per-node factors: ("G", combo, speed index) the road PSD of the in-phase
        (0) / anti-phase (1) input, ("W", name) |W|^2 of the weightings used."""
        out = {}
        for vi, v in enumerate(self.speeds):
            gs, ga = track_psds(self.road, f / v, b)
            out[("G", 0, vi)], out[("G", 1, vi)] = gs / v, ga / v
        for o in self.outputs:
            name = _OUT[o][1]
            if name is not None and ("W", name) not in out:
                out[("W", name)] = _weighting_sq(name, f)
        return out

    def tables(self, f, wk, wd, b):
        """{(signal, combo): (P, ncol, 15)} for nodes f (P, 15); columns (output, speed, K/D)."""
        fac = self.factors(f, b)
        out = {}
        for sig, idx in self.signals_of.items():
            for combo in (0, 1):
                cols = []
                for o in idx:
                    name = _OUT[self.outputs[o]][1]
                    w = 1.0 if name is None else fac[("W", name)]
                    for vi in range(len(self.speeds)):
                        g = fac[("G", combo, vi)] * w
                        cols += [g * wk, g * wd]
                out[(sig, combo)] = np.ascontiguousarray(np.stack(cols, axis=1))
        return out


def _weighting_sq(name, f) -> np.ndarray:
    """|W(j 2 pi f)|^2 (as :func:`hisride.iso2631.weighting_abs`, any shape)."""
    num, den = polynomials(name)
    s = 2j * np.pi * np.asarray(f, dtype=float)
    return np.abs(np.polyval(num, s) / np.polyval(den, s)) ** 2


def _squares(h, shape, out):
    """|h|^2 as interleaved (re^2, im^2) into ``out`` (nodes, 2 rows)."""
    if not (isinstance(h, np.ndarray) and h.shape == shape and h.flags.c_contiguous):
        h = np.ascontiguousarray(np.broadcast_to(h, shape), dtype=complex)
    return np.square(h.view(np.float64), out=out)


def _pairs(x):
    """Sum of the re^2 and im^2 columns of a (..., 2 k) array: (..., k)."""
    return x[..., 0::2] + x[..., 1::2]


def _reduce_dense(resp, wt, signals_of, k, n_panels, n_o, n_v, ws):
    """Per (panel, row): K15 and K15 - G7 sums, (P, n_o, n_v, 2, k) (a workspace
    scratch array: use it before the next chunk); shared weights
    ``wt[(signal, combo)]`` (P, ncol, 15)."""
    nodes = n_panels * 15
    acc = ws.scratch("acc", (n_panels, n_o, n_v, 2, k))
    acc.fill(0.0)
    sq = ws.scratch("sq", (nodes, 2 * k))
    for sig, pairs in resp.items():
        idx = signals_of[sig]
        for combo, h, c in pairs:
            x = _squares(h, (nodes, k), sq).reshape(n_panels, 15, 2 * k)
            w = wt[(sig, combo)]
            res = np.matmul(w, x, out=ws.scratch(("mm", w.shape[1]), (n_panels, w.shape[1], 2 * k)))
            pr = ws.scratch(("pairs", w.shape[1]), (n_panels, w.shape[1], k))
            res = np.add(res[..., 0::2], res[..., 1::2], out=pr)
            res = res.reshape(n_panels, len(idx), n_v, 2, k)
            if c != 1.0:
                res *= c
            if len(idx) == 1:
                acc[:, idx[0]] += res[:, 0]
            else:
                acc[:, idx] += res
    return acc


def _reduce_factors(resp, fac, wkd, outputs, signals_of, k, n_panels, n_o, n_v):
    """As :func:`_reduce_dense`, (P, n_o, n_v, 2, k), from per-node factors: ``fac``
    as :meth:`_Weights.factors` broadcastable to (P, 15, k),
    ``wkd`` the (K15, K15 - G7) weights broadcastable to (P, 15, k, 2)."""
    acc = np.zeros((n_panels, n_o, n_v, 2, k))
    w = np.broadcast_to(wkd, (n_panels, 15, k, 2))
    for sig, pairs in resp.items():
        for combo, h, c in pairs:
            h = np.broadcast_to(h, (n_panels * 15, k)).reshape(n_panels, 15, k)
            x = c * (h.real * h.real + h.imag * h.imag)
            for o in signals_of[sig]:
                name = _OUT[outputs[o]][1]
                xo = x if name is None else x * fac[("W", name)]
                for vi in range(n_v):
                    g = np.broadcast_to(xo * fac[("G", combo, vi)], (n_panels, 15, k))
                    acc[:, o, vi] += np.einsum("pjk,pjkw->pwk", g, w)
    return acc
