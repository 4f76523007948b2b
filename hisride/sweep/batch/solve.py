"""The mechanics of a batch: the half-car's responses to the road, the static
stiffness, and the batched solves.

In q = [w_s, y, w_a, theta] the struts' forces depend only on the extensions
(e_s, e_a) (:meth:`~.network._Network.strut`).  A mirror-symmetric design has
two 2x2 solves in closed form (:meth:`_Model.responses`); any other design
takes the 4x4 complex symmetric solve by 2x2 block elimination
(:func:`_general`).
"""

from __future__ import annotations

import numpy as np

from ...params import Vehicle
from .fields import _MECH_PATHS
from .network import _FLUID, _Circuit, _Network, _capacitance
from .workspace import _NUM, _add, _div, _is0, _madd, _mul, _sub


class _Model(_Network):
    """Parameters of the batch (scalars where fixed, (n,) arrays where varied)
    and the structure of the base car."""

    def __init__(self, base: Vehicle, values: dict, n: int):
        self.base, self.n = base, n
        self.values = values                       # path -> float or (n,) array
        self.varied = {p for p, v in values.items() if not np.isscalar(v)}
        hyd = base.hydraulics
        self.circuits = [] if hyd is None else [_Circuit(i, c, hyd, values)
                                                for i, c in enumerate(hyd.circuits)]
        self._plan()

    def read_paths(self) -> set:
        """Every parameter the model reads."""
        out = set(_MECH_PATHS)
        for c in self.circuits:
            for op in c.ops:
                out.update(op.all_paths())
        if self.circuits:
            for side in ("left", "right"):
                out.update(f"hydraulics.cylinders.{side}.{f}" for f in ("bore", "rod"))
        return out


    # -- rows ----------------------------------------------------------------
    def rows(self, idx) -> dict:
        """The parameters of rows ``idx`` as (1, k) arrays (scalars where fixed): the
        hot path works on (nodes, rows) arrays, rows the long contiguous axis."""
        return {p: (v[idx][None, :] if p in self.varied else v) for p, v in self.values.items()}


    def symmetric_rows(self) -> np.ndarray:
        """Rows whose design is mirror symmetric (K_e diagonal, equal corners)."""
        r, n = self.values, self.n
        ok = np.ones(n, dtype=bool)
        for f in ("unsprung_mass", "tyre_stiffness", "tyre_damping", "spring_stiffness", "damper"):
            ok &= np.broadcast_to(r[f"left.{f}"] == r[f"right.{f}"], (n,))
        if self.circuits:
            for coef in self.port_coefficients(r):
                for x in coef["sa"]:
                    ok &= np.broadcast_to(np.asarray(x) == 0, (n,))
        return ok


    # -- the responses -----------------------------------------------------------
    def responses(self, r, t, symmetric: bool, signals):
        """{signal: [(combo, h, c)]}: FRFs per unit in-phase (combo 0: xi_l = xi_r = 1)
        and anti-phase (combo 1: xi_l = -xi_r = 1) road input, |FRF|^2 = c |h|^2."""
        s, s2 = t["s"], t["s2"]
        kss, kaa, ksa = self.strut(r, t)
        ml, mr = r["left.unsprung_mass"], r["right.unsprung_mass"]
        tl = _add(r["left.tyre_stiffness"], _mul(s, r["left.tyre_damping"]))
        ms, inertia = r["body.mass"], r["body.roll_inertia"]
        b = r["body.half_spacing"]
        if not symmetric:
            tr = _add(r["right.tyre_stiffness"], _mul(s, r["right.tyre_damping"]))
            return _general(ml, mr, tl, tr, ms, inertia, b, kss, kaa, ksa, s2, signals)
        out = {}
        mu2 = ml + mr
        t2 = _mul(tl, 2.0)
        wheel = _add(_mul(s2, mu2), t2)            # (m_l + m_r) s^2 + t_l + t_r
        ts = ds = ta = da = None
        need_b = bool(signals & {"bounce", "tyre_l", "tyre_r", "defl_l", "defl_r"})
        need_r = bool(signals & {"roll", "tyre_l", "tyre_r", "defl_l", "defl_r"})
        if need_b:
            a00 = _add(wheel, kss)
            a11 = _add(_mul(s2, ms), kss)
            det_a = _sub(_mul(a00, a11), _mul(kss, kss))
        if need_r:
            bk = _mul(kaa, b)
            c00 = _add(wheel, kaa)
            c11 = _add(_mul(s2, inertia), _mul(bk, b))
            det_c = _sub(_mul(c00, c11), _mul(bk, bk))
        # One division for both blocks; g = t_l s^2 / det.  An FRF may be returned
        # up to a constant factor c (third item: |h|^2 scale, folded into the sums).
        tls2 = _mul(tl, s2)
        if need_b and need_r:
            q = _div(1.0, _mul(det_a, det_c))
            gb, gr = _mul(_mul(det_c, tls2), q), _mul(_mul(det_a, tls2), q)
        elif need_b:
            gb = _mul(_div(1.0, det_a), tls2)
        elif need_r:
            gr = _mul(_div(1.0, det_c), tls2)
        if need_b:
            if "bounce" in signals:                      # s^2 t2 kss / det_a
                out["bounce"] = [(0, _mul(kss, gb), 4.0)]
            if signals & {"tyre_l", "tyre_r"}:   # t_l (1 - w_s) without cancellation
                ts = _mul(_madd(a11, mu2, kss, ms), gb)
            if signals & {"defl_l", "defl_r"}:           # -s^2 t2 m_s / det_a
                ds = _mul(gb, ms)
        if need_r:
            if "roll" in signals:
                out["roll"] = [(1, _mul(bk, gr), 4.0)]
            if signals & {"tyre_l", "tyre_r"}:
                ta = _mul(_madd(c11, mu2, kaa, inertia), gr)
            if signals & {"defl_l", "defl_r"}:
                da = _mul(gr, inertia)
        # the right side is the mirror image: the same in-phase and the opposite
        # anti-phase response (the sign is lost in |h|^2)
        for sig, hs, ha, c in (("tyre_l", ts, ta, 1.0), ("tyre_r", ts, ta, 1.0),
                               ("defl_l", ds, da, 4.0), ("defl_r", ds, da, 4.0)):
            if sig in signals:
                out[sig] = [(0, hs, c), (1, ha, c)]
        return out

    # -- static stiffness ----------------------------------------------------------
    def static_stiffness(self, r):
        """(bounce [N/m], roll [N m/rad]) = 1 / [D(0)^-1]_qq, rows of ``r``."""
        kl, kr = r["left.spring_stiffness"], r["right.spring_stiffness"]
        kss, ksa = kl + kr, kl - kr
        kaa = kss
        if self.circuits:
            beta = r[f"{_FLUID}.bulk_modulus"]

            def capacitance(ops):
                total = 0.0
                for op in ops:
                    if op.kind == "pipe":
                        d = r[op.paths["d"]]
                        total = total + np.pi * d * d / 4 * r[op.paths["L"]] / beta
                    elif op.kind == "branch":
                        total = total + _capacitance(op, r) + capacitance(op.sub)
                    elif op.kind == "shunt":
                        total = total + r[op.paths["V"]] / beta
                return total

            for (ci, members, pal), coef in zip(self.unique, self.port_coefficients(r)):
                z = 1.0 / capacitance(self.circuits[ci].ops)
                kss = kss + z * (coef["ss"][0] + coef["ss"][1] + coef["ss"][2])
                kaa = kaa + z * (coef["aa"][0] + coef["aa"][1] + coef["aa"][2])
                ksa = ksa + z * (coef["sa"][0] + coef["sa"][1] + coef["sa"][2])
        tl, tr = r["left.tyre_stiffness"], r["right.tyre_stiffness"]
        b = r["body.half_spacing"]
        # D(0) in q: A (bounce), C (roll), B (coupling; zero for a symmetric design)
        a00, a01, a11 = tl + tr + kss, -kss, kss
        c00, c01, c11 = tl + tr + kaa, -b * kaa, b * b * kaa
        b00, b01, b10, b11 = tl - tr + ksa, -b * ksa, -ksa, b * ksa
        det_a = a00 * a11 - a01 * a01
        det_c = c00 * c11 - c01 * c01
        # decoupled: bounce = det A / a00, roll = det C / c00 (0 where a block is singular)
        bounce_sym, roll_sym = det_a / a00, det_c / c00
        i00, i01, i11 = a11 / det_a, -a01 / det_a, a00 / det_a
        p00, p01 = i00 * b00 + i01 * b10, i00 * b01 + i01 * b11     # A^-1 B
        p10, p11 = i01 * b00 + i11 * b10, i01 * b01 + i11 * b11
        s00 = c00 - (b00 * p00 + b10 * p10)
        s01 = c01 - (b00 * p01 + b10 * p11)
        s11 = c11 - (b01 * p01 + b11 * p11)
        det_s = s00 * s11 - s01 * s01
        j00, j01, j11 = s11 / det_s, -s01 / det_s, s00 / det_s     # S^-1
        # [D^-1]_yy = [A^-1 + P S^-1 P^T]_11 ; [D^-1]_thth = [S^-1]_11
        inv_yy = i11 + (p10 * (j00 * p10 + j01 * p11) + p11 * (j01 * p10 + j11 * p11))
        bounce, roll = 1.0 / inv_yy, 1.0 / j11
        coupled = np.asarray((b00 != 0) | (b11 != 0))
        bounce = np.where(coupled, bounce, bounce_sym)
        roll = np.where(coupled, roll, roll_sym)
        # a singular D(0) (no spring holds the body in that direction): stiffness 0
        return (np.where(np.isfinite(bounce), bounce, 0.0),
                np.where(np.isfinite(roll), roll, 0.0))


def _same_value(x, y) -> bool:
    """x == y for scalars or small arrays (frequency-only terms), else False."""
    if x is y:
        return True
    if type(x) in _NUM and type(y) in _NUM:
        return x == y
    if type(x) is np.ndarray and type(y) is np.ndarray and x.shape == y.shape and x.size <= 4096:
        return bool(np.array_equal(x, y))
    return False


def _general(ml, mr, tl, tr, ms, inertia, b, kss, kaa, ksa, s2, signals):
    """Responses of any design: D_q q = P^T F xi by 2x2 block elimination,

    D_q = [[A, B], [B^T, C]] with A the bounce block (w_s, y), C the roll block
    (w_a, theta) and B = [[m_d s^2 + t_d + k_sa, -b k_sa], [-k_sa, b k_sa]] their
    coupling (m_d, t_d the left-right differences of the wheel masses and tyres;
    zero for a mirror-symmetric design).  With v = D_q^-1 e0 and u = D_q^-1 e2
    (D_q symmetric, so u0 = v2), the in-phase input is the rhs (t2, 0, td, 0)
    and the anti-phase one (td, 0, t2, 0).
    """
    t2 = _add(tl, tr)
    td = 0 if _same_value(tl, tr) else _sub(tl, tr)
    m2 = ml + mr
    md = 0 if _same_value(ml, mr) else ml - mr
    wheel = _add(_mul(s2, m2), t2)
    a00 = _add(wheel, kss)
    a11 = _add(_mul(s2, ms), kss)
    bk = _mul(kaa, b)
    c00 = _add(wheel, kaa)
    c11 = _add(_mul(s2, inertia), _mul(bk, b))
    b00 = _add(_add(_mul(s2, md), td), ksa)
    b11 = None if b00 is ksa else _mul(ksa, b)  # b01 = -b11, b10 = -ksa
    ia = _div(1.0, _sub(_mul(a00, a11), _mul(kss, kss)))
    i00, i01, i11 = _mul(a11, ia), _mul(kss, ia), _mul(a00, ia)     # A^-1 (a01 = -kss)
    if b00 is ksa:
        # equal wheels and tyres: B = k_sa [[1, -b], [-1, b]] has rank one, and
        # P = A^-1 B = [[p00, -b p00], [p10, -b p10]]
        p00 = _mul(_sub(i00, i01), ksa)
        p10 = _mul(_sub(i01, i11), ksa)
        kd = _mul(ksa, _sub(p10, p00))
        s00 = _add(c00, kd)                                          # S = C - B^T P
        bkd = _mul(kd, b)
        ns01 = _add(bk, bkd)                                         # -s01
        s11 = _add(c11, _mul(bkd, b))
        i_s = _div(1.0, _sub(_mul(s00, s11), _mul(ns01, ns01)))
        u2, u3 = _mul(s11, i_s), _mul(ns01, i_s)                   # S^-1 e0
        w = _sub(u2, _mul(u3, b))
        nu0, nu1 = _mul(p00, w), _mul(p10, w)                        # u_top = -P S^-1 e0
        nv3 = _mul(p00, _sub(u3, _mul(_mul(s00, i_s), b)))          # v_bot = -S^-1 P^T e0
        y = _sub(nu0, _mul(nv3, b))
        v0, v1 = _add(i00, _mul(p00, y)), _add(i01, _mul(p10, y))    # A^-1 e0 - P v_bot
    else:
        # P = A^-1 B
        p00 = _sub(_mul(i00, b00), _mul(i01, ksa))
        p10 = _sub(_mul(i01, b00), _mul(i11, ksa))
        p01 = _mul(_sub(i01, i00), b11)
        p11 = _mul(_sub(i11, i01), b11)
        # Schur complement S = C - B^T P; ns01 = -s01
        s00 = _add(_sub(c00, _mul(b00, p00)), _mul(ksa, p10))
        ns01 = _sub(_add(bk, _mul(b00, p01)), _mul(ksa, p11))
        s11 = _sub(c11, _mul(b11, _sub(p11, p01)))
        i_s = _div(1.0, _sub(_mul(s00, s11), _mul(ns01, ns01)))
        u2, u3 = _mul(s11, i_s), _mul(ns01, i_s)                   # S^-1 e0
        nu0 = _madd(p00, u2, p01, u3)                                # u_top = -P S^-1 e0
        nu1 = _madd(p10, u2, p11, u3)
        nv3 = _madd(u3, p00, _mul(s00, i_s), p01)                    # v_bot = -S^-1 P^T e0
        v0 = _add(i00, _madd(p00, nu0, p01, nv3))                    # A^-1 e0 - P v_bot
        v1 = _add(i01, _madd(p10, nu0, p11, nv3))
    u0, u1 = _mul(nu0, -1.0), _mul(nu1, -1.0)
    v2 = u0                                                          # D^-1 symmetric
    v3 = _mul(nv3, -1.0)
    if _is0(td):        # equal tyres: q_s = t2 v, q_a = t2 u
        combos = ((0, (v0, v1, v2, v3), t2), (1, (u0, u1, u2, u3), t2))
    else:
        combos = ((0, tuple(_madd(t2, x, td, y) for x, y in zip((v0, v1, v2, v3),
                                                                 (u0, u1, u2, u3))), 1),
                  (1, tuple(_madd(td, x, t2, y) for x, y in zip((v0, v1, v2, v3),
                                                                 (u0, u1, u2, u3))), 1))
    out = {}
    s2g = {}
    for combo, (q0, q1, q2, q3), g in combos:
        xr = 1.0 if combo == 0 else -1.0
        if id(g) not in s2g:
            s2g[id(g)] = (_mul(s2, g), _mul(tl, g), _mul(tr, g))
        s2t, tlg, trg = s2g[id(g)]
        h = {}
        if "bounce" in signals:
            h["bounce"] = _mul(q1, s2t)
        if "roll" in signals:
            h["roll"] = _mul(q3, s2t)
        if "tyre_l" in signals:                                      # t_l (1 - y_wl)
            h["tyre_l"] = _sub(tl, _mul(_add(q0, q2), tlg))
        if "tyre_r" in signals:                                      # t_r (xi_r - y_wr)
            h["tyre_r"] = _sub(_mul(tr, xr), _mul(_sub(q0, q2), trg))
        if signals & {"defl_l", "defl_r"}:
            es, ea = _sub(q1, q0), _sub(_mul(q3, b), q2)
            if "defl_l" in signals:
                h["defl_l"] = _mul(_add(es, ea), g)
            if "defl_r" in signals:
                h["defl_r"] = _mul(_sub(es, ea), g)
        for name, val in h.items():
            out.setdefault(name, []).append((combo, val, 1.0))
    return out
