"""The laminar friction factor as a table, for pipes whose radius or fluid varies.

sqrt(F) and 1 / sqrt(F) of :func:`hisride.hydraulics.elements.laminar_factor`
by cubic Hermite interpolation over ln of the Womersley number (within ~1e-9),
the small-argument series below the table.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from ...hydraulics import elements as _el
from .workspace import _Work, _ws


_T_STEP = 1.0 / 64          # lattice step in t = ln(alpha), alpha = r0 sqrt(omega / nu)
_T_SMALL = math.log(0.02)   # below: the small-argument series of I0 / I2
_E45 = np.exp(0.25j * np.pi)
_TABLE: dict = {"k0": 0, "q": None}


def _friction_values(t):
    """sqrt(F) and d sqrt(F) / dt, 1/sqrt(F) and its derivative, at t = ln alpha."""
    x = np.exp(t) * _E45                     # x = r0 sqrt(s / nu), s = j omega
    f = _el.laminar_factor(x)
    ratio = special.ive(1, x) / special.ive(2, x)
    df = x * ratio * (1 - f) + 2 * f         # dF/dt = x dF/dx
    q = np.sqrt(f)
    dq = df / (2 * q)
    return q, dq, 1 / q, -dq / q ** 2


def _table_for(t_max: float):
    """The lattice table (k0, values) covering [_T_SMALL, t_max] (extended as needed)."""
    k_lo = int(math.floor(_T_SMALL / _T_STEP)) - 1
    k_hi = int(math.ceil(t_max / _T_STEP)) + 2
    if _TABLE["q"] is None or _TABLE["k0"] + _TABLE["q"].shape[1] - 1 < k_hi:
        k = np.arange(k_lo, max(k_hi, k_lo + 64) + 1)
        _TABLE["k0"] = k_lo
        _TABLE["q"] = np.array(_friction_values(k * _T_STEP))   # (4, nk)
    return _TABLE["k0"], _TABLE["q"]


def _sqrt_friction(t, table):
    """(sqrt F, 1 / sqrt F) of laminar flow at t = ln(r0 sqrt(omega / nu)): cubic
    Hermite on the lattice table, the small-argument series below ``_T_SMALL``.
    In workspace buffers when ``t`` is a full (nodes, rows) array."""
    k0, tab = table
    ws = _ws()
    if ws is None or t.shape != ws.shape:
        ws = _Work(t.shape)                 # a one-off (small or unusual) shape
    shape = t.shape
    pos = ws.new(False)
    np.maximum(t, _T_SMALL, out=pos)
    pos *= 1.0 / _T_STEP
    pos -= k0
    u = ws.new(False)
    np.floor(pos, out=u)
    idx = ws.scratch("idx", shape, np.intp)
    np.copyto(idx, u, casting="unsafe")
    idx1 = ws.scratch("idx1", shape, np.intp)
    np.add(idx, 1, out=idx1)
    np.subtract(pos, u, out=u)              # u in [0, 1)
    om = ws.new(False)
    np.subtract(1.0, u, out=om)
    om *= om                                # (1 - u)^2
    u2 = ws.new(False)
    np.multiply(u, u, out=u2)
    h00 = ws.new(False)
    np.multiply(u, 2.0, out=h00)
    h00 += 1.0
    h00 *= om                               # (1 + 2u)(1 - u)^2
    h10 = ws.new(False)
    np.multiply(u, om, out=h10)
    h10 *= _T_STEP                          # u (1 - u)^2 H
    h01 = ws.new(False)
    np.multiply(u, -2.0, out=h01)
    h01 += 3.0
    h01 *= u2                               # u^2 (3 - 2u)
    h11 = u
    h11 -= 1.0
    h11 *= u2
    h11 *= _T_STEP                          # u^2 (u - 1) H
    out = []
    tmp = ws.new(True)
    for v, dv in ((tab[0], tab[1]), (tab[2], tab[3])):
        q = ws.new(True)
        np.take(v, idx, out=q, mode="clip")
        q *= h00
        for table_, index, basis in ((dv, idx, h10), (v, idx1, h01), (dv, idx1, h11)):
            np.take(table_, index, out=tmp, mode="clip")
            tmp *= basis
            q += tmp
        out.append(q)
    small = t < _T_SMALL
    if np.any(small):
        y = 0.25j * np.exp(2 * t[small])     # y = x^2 / 4
        f = 2 / y + 4 / 3 - y / 36
        q = np.sqrt(f)
        out[0][small] = q
        out[1][small] = 1 / q
    return out[0], out[1]
