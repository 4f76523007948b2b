"""The quadrature of a batch: Gauss-Kronrod 7/15 panels, the nested rule's
error estimate, and the refinement of each row on its own.

One linear panel on [0, ``_F_LOG``] Hz, then panels of ``_DU`` in ln f; a row
whose estimate exceeds ``rtol`` has its worst panels bisected, every such
(design, panel) pair of the batch evaluated together, until it meets ``rtol``
or gives up (``_MAX_ROUNDS``, ``_MAX_PANELS``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ...ride import _NODES, _W7, _W15
from .friction import _table_for
from .weights import _OUT, _Weights, _reduce_dense, _reduce_factors
from .workspace import _CURRENT, _workspace


# Base grid: a linear GK15 panel on [0, _F_LOG] Hz, then panels of _DU in ln f
# (0-20 Hz: 5 panels, 75 nodes); rows that need more are refined.
_F_LOG = 1.0
_DU = 0.9
# Refinement limits (per row).
_MAX_ROUNDS = 40
_MAX_PANELS = 400
# (frequency, design) points per chunk of the dense pass: 576 kB a complex
# buffer; the workspace keeps a few dozen of them, reused chunk after chunk.
_CHUNK_NODES = 36_000

#: Timings and counts of the last call (for the benchmarks).
_STATS: dict = {}


class _Panels:
    """All panels of a batch: the base grid and the bisections rows asked for."""

    def __init__(self, band):
        lo, hi = band
        self.lo, self.hi, self.log = [], [], []
        self.children = {}
        if lo <= 0:
            f1 = min(_F_LOG, hi)
            self._new(0.0, f1, False)
            start = f1
        else:
            start = lo
        if hi > start:
            n = max(1, int(math.ceil(math.log(hi / start) / _DU - 1e-9)))
            edges = np.linspace(math.log(start), math.log(hi), n + 1)
            for a, b in zip(edges[:-1], edges[1:]):
                self._new(float(a), float(b), True)
        self.n_base = len(self.lo)

    def _new(self, a, b, log):
        self.lo.append(a)
        self.hi.append(b)
        self.log.append(log)
        return len(self.lo) - 1

    def split(self, ids) -> np.ndarray:
        """The two children of each panel in ``ids``, (len, 2)."""
        uniq, inv = np.unique(ids, return_inverse=True)
        out = np.empty((uniq.size, 2), dtype=np.intp)
        for k, i in enumerate(uniq.tolist()):
            ch = self.children.get(i)
            if ch is None:
                mid = 0.5 * (self.lo[i] + self.hi[i])
                ch = (self._new(self.lo[i], mid, self.log[i]),
                      self._new(mid, self.hi[i], self.log[i]))
                self.children[i] = ch
            out[k] = ch
        return out[inv]

    def nodes(self, ids):
        """Nodes f (len, 15) [Hz] and the K15 and K15 - G7 weights (len, 15) [df]."""
        lo, hi = np.asarray(self.lo)[ids], np.asarray(self.hi)[ids]
        log = np.asarray(self.log)[ids]
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        x = mid[:, None] + half[:, None] * _NODES[None, :]
        f = np.where(log[:, None], np.exp(x), x)
        jac = half[:, None] * np.where(log[:, None], f, 1.0)
        return f, jac * _W15, jac * (_W15 - _W7)


def _panel_terms(terms, u):
    """Column ``u`` (as a (15, 1) view) of every (15, n) array of ``terms``."""
    def col(x):
        if type(x) is tuple:
            return tuple(col(y) for y in x)
        if type(x) is np.ndarray and x.ndim == 2:
            return x[:, u:u + 1]
        return x
    return {key: col(x) for key, x in terms.items()}


def _integrate(model, rows, outputs, speeds, band, road, rtol, chunk):
    """Mean squares (k, n_o, n_v), error estimates (k,) and failure reasons of ``rows``."""
    n_o, n_v = len(outputs), len(speeds)
    k_all = rows.size
    _STATS.clear()
    signals_of: dict = {}
    for oi, o in enumerate(outputs):
        signals_of.setdefault(_OUT[o][0], []).append(oi)
    signals = set(signals_of)
    track_varies = "body.track_width" in model.varied
    b_const = model.values["body.track_width"]
    weights = _Weights(outputs, speeds, road, signals_of)
    panels = _Panels(band)
    sym = model.symmetric_rows()[rows]
    if model.table_pipes:
        model._table = _table_for(_t_max(model, rows, band))
    tol = 2.0 * rtol                       # on the mean square

    ms = np.zeros((k_all, n_o, n_v))
    err = np.zeros((k_all, n_o, n_v))
    npan = np.full(k_all, panels.n_base)
    why = [None] * k_all

    base_ids = np.arange(panels.n_base)
    f, wk, wd = panels.nodes(base_ids)
    nodes = f.size
    dense_terms = model.terms(f.reshape(-1, 1))
    dense_w = None if track_varies else weights.tables(f, wk, wd, b_const)
    if chunk is None:
        chunk = max(8, _CHUNK_NODES // nodes)
    _STATS["chunk"] = chunk

    t_start = time.process_time()
    # item storage for rows that need refinement
    item_row, item_panel, item_k, item_d = [], [], [], []
    work = _workspace((nodes, chunk))
    for start in range(0, k_all, chunk):
        loc = np.arange(start, min(start + chunk, k_all))
        for symmetric in (True, False):
            sel = loc[sym[loc] == symmetric]
            if sel.size == 0:
                continue
            r = model.rows(rows[sel])
            ws = work.resize(sel.size)
            _CURRENT.work = ws
            try:
                with np.errstate(all="ignore"):
                    resp = model.responses(r, dense_terms, symmetric, signals)
                    if dense_w is not None:
                        acc = _reduce_dense(resp, dense_w, signals_of, sel.size, panels.n_base,
                                            n_o, n_v, ws)
                    else:
                        fac = weights.factors(f[:, :, None], r["body.track_width"][:, None, :])
                        acc = _reduce_factors(resp, fac, np.stack([wk, wd], -1)[:, :, None],
                                              outputs, signals_of, sel.size, panels.n_base,
                                              n_o, n_v)
                    del resp
                    # sums over panels in acc's own layout (no copy of strided views)
                    ms[sel] = acc[:, :, :, 0].sum(axis=0).transpose(2, 0, 1)
                    absd = ws.scratch("absd", acc[:, :, :, 1].shape)
                    np.abs(acc[:, :, :, 1], out=absd)
                    err[sel] = absd.sum(axis=0).transpose(2, 0, 1)
                    todo = ~_converged(ms[sel], err[sel], tol)
                    if np.any(todo):
                        rr = sel[todo]
                        item_row.append(np.repeat(rr, panels.n_base))
                        item_panel.append(np.tile(base_ids, rr.size))
                        item_k.append(acc[:, :, :, 0, todo].transpose(3, 0, 1, 2)
                                      .reshape(-1, n_o, n_v))
                        item_d.append(acc[:, :, :, 1, todo].transpose(3, 0, 1, 2)
                                      .reshape(-1, n_o, n_v))
            finally:
                _CURRENT.work = None
                ws.release(0)
    _STATS["dense_s"] = time.process_time() - t_start
    _STATS["refined_rows"] = int(sum(np.unique(x).size for x in item_row))
    _STATS["nodes"] = nodes
    t_start = time.process_time()
    if item_row:
        _refine(model, rows, sym, panels, weights, signals, signals_of, track_varies,
                _workspace((15, max(16, _CHUNK_NODES // 15))),
                np.concatenate(item_row), np.concatenate(item_panel),
                np.concatenate(item_k), np.concatenate(item_d), ms, err, npan, why, tol, n_o, n_v)
    _STATS["refine_s"] = time.process_time() - t_start
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = 0.5 * np.max(err / np.maximum(np.abs(ms), np.finfo(float).tiny), axis=(1, 2))
    bad = ~(np.all(np.isfinite(ms), axis=(1, 2)) & np.isfinite(rel))
    for k in np.flatnonzero(bad):
        if why[k] is None:
            why[k] = ("singular: the response is not finite in the band (an undamped resonance, "
                      "or an input the model cannot evaluate)")
    rel = np.where(np.isfinite(rel), rel, np.nan)
    return ms, rel, npan, why


def _t_max(model, rows, band) -> float:
    """Largest ln(r0 sqrt(omega / nu)) a table pipe reaches in the band (rows ``rows``)."""
    out = -np.inf
    for op in model.table_pipes:
        d = np.max(np.broadcast_to(model.values[op.paths["d"]], (model.n,))[rows])
        nu = np.min(np.broadcast_to(model.values[op.paths["nu"]], (model.n,))[rows])
        out = max(out, math.log(d / 2) + 0.5 * math.log(2 * math.pi * band[1]) - 0.5 * math.log(nu))
    return float(out)


def _converged(ms, err, tol) -> np.ndarray:
    scale = np.maximum(np.abs(ms), np.finfo(float).tiny)
    with np.errstate(invalid="ignore"):
        ok = np.all(err <= tol * scale, axis=(1, 2))
    return ok | ~np.all(np.isfinite(ms), axis=(1, 2)) | ~np.all(np.isfinite(err), axis=(1, 2))


def _refine(model, rows, sym, panels, weights, signals, signals_of, track_varies, work,
            it_row, it_panel, it_k, it_d, ms, err, npan, why, tol, n_o, n_v):
    """Bisect each unconverged row's worst panels until it meets ``tol`` (row by row,
    batched over every (row, panel) pair of the batch)."""
    b_const = model.values["body.track_width"]
    tiny = np.finfo(float).tiny
    order = np.argsort(it_row, kind="stable")              # items stay sorted by row
    it_row, it_panel, it_k, it_d = it_row[order], it_panel[order], it_k[order], it_d[order]
    for rnd in range(_MAX_ROUNDS + 1):
        start = np.flatnonzero(np.concatenate([[True], it_row[1:] != it_row[:-1]]))
        count = np.diff(np.append(start, it_row.size))
        urow = it_row[start]
        tot_k = np.add.reduceat(it_k, start, axis=0)
        abs_d = np.abs(it_d)
        tot_e = np.add.reduceat(abs_d, start, axis=0)
        ms[urow] = tot_k
        err[urow] = tot_e
        npan[urow] = count
        done = _converged(tot_k, tot_e, tol)
        too_many = count >= _MAX_PANELS
        if rnd == _MAX_ROUNDS:
            too_many[:] = True
        for j in np.flatnonzero(~done & too_many):
            rel = 0.5 * np.max(tot_e[j] / np.maximum(np.abs(tot_k[j]), tiny))
            why[urow[j]] = (f"no convergence: the quadrature's estimated relative error is "
                            f"{rel:.2g} after {count[j]} panels (an almost undamped resonance?)")
        active_row = ~done & ~too_many
        if not np.any(active_row):
            return
        row_of_item = np.repeat(np.arange(urow.size), count)
        act = active_row[row_of_item]
        budget = tol * np.maximum(np.abs(tot_k), tiny)
        bad = act & _worst_panels(abs_d, budget, row_of_item, start, count)
        # the next round's items, still sorted by row: a kept item once, a bisected
        # one as its two children, the items of finished rows dropped
        reps = np.where(bad, 2, act.astype(np.intp))
        kids = panels.split(it_panel[bad])                     # (m, 2)
        new_row = np.repeat(it_row, reps)
        new_panel = np.repeat(it_panel, reps)
        first = np.cumsum(reps) - reps                         # position of each item's first copy
        at = first[bad]
        child = np.concatenate([at, at + 1])
        new_panel[child] = np.concatenate([kids[:, 0], kids[:, 1]])
        _STATS["items"] = _STATS.get("items", 0) + child.size
        _STATS["rounds"] = rnd + 1
        ck, cd = _evaluate_items(model, rows, sym, panels, weights, signals, signals_of,
                                 track_varies, b_const, new_row[child], new_panel[child],
                                 n_o, n_v, work)
        it_k = np.repeat(it_k, reps, axis=0)
        it_d = np.repeat(it_d, reps, axis=0)
        it_k[child] = ck
        it_d[child] = cd
        it_row, it_panel = new_row, new_panel


def _worst_panels(abs_d, budget, row_of_item, start, count) -> np.ndarray:
    """The fewest panels of each row, largest errors first, whose bisection leaves
    the row's other panels within half its error budget.

    Items are sorted by row (``start``, ``count`` per row); ``abs_d`` (m, ...) the
    panels' error estimates, ``budget`` (rows, ...) the allowed error per component.
    A panel's key is its largest share of a component's budget; the sum of the
    keys left over bounds every component's left-over share.
    """
    m = abs_d.shape[0]
    key = (abs_d * (1.0 / budget)[row_of_item]).reshape(m, -1).max(axis=1)
    # by row, worst first: one float key (row + a decreasing function of key in [0, 1))
    frac = np.nan_to_num(key / (1.0 + key), nan=0.0, posinf=1.0)
    order = np.argsort(row_of_item + 0.999 * (1.0 - frac), kind="stable")
    srt = key[order]
    done = np.cumsum(srt)
    done -= np.repeat(done[start] - srt[start], count)           # within-row running sums
    total = np.repeat(done[start + count - 1], count)
    ok = total - done <= 0.5               # bisecting items 0..j leaves the rest <= 1/2
    prior = np.cumsum(ok) - ok             # bisect j iff no earlier j of its row is ok
    prior = prior - np.repeat(prior[start], count)
    out = np.zeros(m, dtype=bool)
    out[order[prior == 0]] = True
    return out


def _evaluate_items(model, rows, sym, panels, weights, signals, signals_of, track_varies,
                    b_const, item_row, item_panel, n_o, n_v, work):
    """K15 and K15 - G7 sums (m, n_o, n_v) of (row, panel) items: one dense block
    (15 nodes x the rows that need it) per distinct panel."""
    m = item_row.size
    out_k = np.empty((m, n_o, n_v))
    out_d = np.empty((m, n_o, n_v))
    uniq, inv = np.unique(item_panel, return_inverse=True)
    f_u, wk_u, wd_u = panels.nodes(uniq)
    terms_all = model.terms(f_u.T)                                 # (15, distinct panels)
    tables = None if track_varies else weights.tables(f_u, wk_u, wd_u, b_const)
    step = work.cap[1]
    outputs = weights.outputs
    order = np.lexsort((~sym[item_row], inv))                      # by panel, then symmetry
    bounds = np.flatnonzero(np.diff(inv[order]) != 0) + 1
    for grp in np.split(order, bounds):
        u = inv[grp[0]]
        terms = _panel_terms(terms_all, u)                         # (15, 1): as the dense pass
        wt = None if tables is None else {key: v[u:u + 1] for key, v in tables.items()}
        for symmetric in (True, False):
            sel_all = grp[sym[item_row[grp]] == symmetric]
            for start in range(0, sel_all.size, step):
                sel = sel_all[start:start + step]
                r = model.rows(rows[item_row[sel]])
                ws = work.resize(sel.size)
                _CURRENT.work = ws
                try:
                    with np.errstate(all="ignore"):
                        resp = model.responses(r, terms, symmetric, signals)
                        if wt is not None:
                            acc = _reduce_dense(resp, wt, signals_of, sel.size, 1, n_o, n_v, ws)
                        else:
                            fac = weights.factors(f_u[u][:, None], r["body.track_width"])
                            wkd = np.stack([wk_u[u], wd_u[u]], -1)[:, None]
                            acc = _reduce_factors(resp, {key: x[None] for key, x in fac.items()},
                                                  wkd[None], outputs, signals_of, sel.size, 1,
                                                  n_o, n_v)
                        del resp
                        out_k[sel] = acc[0, :, :, 0].transpose(2, 0, 1)
                        out_d[sel] = acc[0, :, :, 1].transpose(2, 0, 1)
                finally:
                    _CURRENT.work = None
                    ws.release(0)
    return out_k, out_d
