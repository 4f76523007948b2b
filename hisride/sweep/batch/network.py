"""The hydraulic circuits of a batch: chains of operations on paths, their
batched transfer matrices and port impedances, and the struts' stiffness.

A circuit's port impedance needs (a, c, d) of its chain T = [[a, b], [c, d]]:
s Z = (s / c) [[a, 1], [1, d]].  Consecutive elements no path varies are
multiplied into one transfer matrix per frequency (:meth:`_Network.terms`);
identical circuits are computed once; a palindromic chain has d = a.
"""

from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from ...hydraulics import elements as _el
from ...params import Branch, Pipe, Valve
from .friction import _sqrt_friction
from .workspace import _IDENTITY, _add, _div, _is0, _madd, _mat, _mul, _sub, _unary, _ws


# ---------------------------------------------------------------------------
# Structure: the base vehicle's circuits as chains of operations on paths
# ---------------------------------------------------------------------------

_FLUID = "hydraulics.fluid"


class _Op:
    """One chain element: kind in {"shunt", "valve", "pipe", "branch"}.

    ``paths``: the parameters it reads (dotted paths); ``sub``: a branch's
    own chain (list of _Op); ``obj``: the base element (for fixed ops).
    """

    __slots__ = ("kind", "paths", "sub", "obj", "friction", "key")

    def __init__(self, kind, paths, obj=None, sub=(), friction=None):
        self.kind, self.paths, self.obj, self.friction = kind, paths, obj, friction
        self.sub = list(sub)
        self.key = None

    def all_paths(self):
        out = list(self.paths.values())
        for op in self.sub:
            out += op.all_paths()
        return out


def _element_ops(elements, prefix: str, leaves: dict):
    ops = []
    for j, e in enumerate(elements):
        p = f"{prefix}[{j}]"
        if isinstance(e, Valve):
            # an orifice valve is seen linearised: its laminar resistance R_0
            key = "laminar_resistance" if f"{p}.laminar_resistance" in leaves else "resistance"
            ops.append(_Op("valve", {"R": f"{p}.{key}"}, e))
        elif isinstance(e, Pipe):
            ops.append(_Op("pipe", {"L": f"{p}.length", "d": f"{p}.diameter",
                                    "rho": f"{_FLUID}.density", "nu": f"{_FLUID}.viscosity",
                                    "beta": f"{_FLUID}.bulk_modulus"}, e, friction=e.friction))
        elif isinstance(e, Branch):
            a = f"{p}.accumulator"
            acc = {"p": f"{a}.pressure", "n": f"{a}.polytropic_index"}
            if f"{a}.gas_volume" in leaves:
                acc["Vg"] = f"{a}.gas_volume"
            else:       # a precharge: V_m = V_0 (p_0 / p_m)^(1/n)
                acc["V0"], acc["p0"] = f"{a}.precharge_volume", f"{a}.precharge_pressure"
            ops.append(_Op("branch", acc, e, sub=_element_ops(e.elements, f"{p}.elements", leaves)))
        else:
            raise ParameterError(f"{p}", type(e).__name__,
                                 "is not an element the batched evaluator models "
                                 "(valves, pipes and branches)")
    return ops


def _capacitance(op, r):
    """An accumulator's capacitance C = V_m / (n p_m) [m^3/Pa] (per row)."""
    paths = op.paths
    n, pm = r[paths["n"]], r[paths["p"]]
    if "Vg" in paths:
        vm = r[paths["Vg"]]
    else:
        vm = r[paths["V0"]] * (r[paths["p0"]] / pm) ** (1.0 / n)
    return vm / (n * pm)


class _Circuit:
    """A circuit: its ops (chamber shunts included) and port geometry."""

    def __init__(self, i, circuit, hyd, leaves):
        self.index = i
        self.ports = [(p.side, p.chamber) for p in circuit.ports]
        shunts = [_Op("shunt", {"V": f"hydraulics.cylinders.{side}.volume_{ch}",
                                "beta": f"{_FLUID}.bulk_modulus"},
                      hyd.cylinder(side).volume(ch) / hyd.fluid.bulk_modulus)
                  for side, ch in self.ports]
        chain = _element_ops(circuit.elements, f"hydraulics.circuits[{i}].elements", leaves)
        self.ops = [shunts[0]] + chain + [shunts[1]]


def _same(x, y) -> bool:
    if np.isscalar(x) and np.isscalar(y):
        return x == y
    return bool(np.all(np.asarray(x) == np.asarray(y)))


class _Network:
    """The circuits of a batch (mixin of :class:`~.solve._Model`, which sets
    ``base``, ``values``, ``varied`` and ``circuits``): fixed groups, shared
    circuits and palindromes, frequency-only terms, the chains' transfer
    matrices and the struts' stiffness K_e(s) per (node, row)."""

    # -- structure ---------------------------------------------------------
    def fixed(self, op) -> bool:
        return not any(p in self.varied for p in op.all_paths())

    def _signature(self, ops):
        return [(op.kind, op.friction, tuple(self.values[p] for p in op.paths.values()),
                 self._signature(op.sub)) for op in ops]

    def _sig_equal(self, s1, s2) -> bool:
        if len(s1) != len(s2):
            return False
        for (k1, f1, v1, sub1), (k2, f2, v2, sub2) in zip(s1, s2):
            if k1 != k2 or f1 != f2 or len(v1) != len(v2):
                return False
            if not all(_same(a, b) for a, b in zip(v1, v2)):
                return False
            if not self._sig_equal(sub1, sub2):
                return False
        return True

    def _plan(self):
        """Fixed groups, duplicate circuits (computed once), palindromes (z11 = z22)."""
        self.groups = []        # per circuit: list of ("fixed", [ops]) / ("var", op)
        counter = [0]

        def groups(ops):
            out, run = [], []
            for op in ops:
                if self.fixed(op):
                    run.append(op)
                    continue
                if run:
                    out.append(("fixed", run, counter[0]))
                    counter[0] += 1
                    run = []
                if op.kind == "branch":
                    op.key = groups(op.sub)
                out.append(("var", op, None))
            if run:
                out.append(("fixed", run, counter[0]))
                counter[0] += 1
            return out

        sigs = []
        self.unique = []        # (circuit index to compute, [indices sharing it], palindromic)
        for c in self.circuits:
            sig = self._signature(c.ops)
            for u in self.unique:
                if self._sig_equal(sigs[u[0]], sig):
                    u[1].append(c.index)
                    break
            else:
                self.unique.append((c.index, [c.index], self._sig_equal(sig, sig[::-1])))
            sigs.append(sig)
            self.groups.append(groups(c.ops))
        self.n_fixed = counter[0]
        self.fixed_pipes_q = [op for c in self.circuits for op in self._var_pipes(c.ops)
                              if not self._pipe_radius_varies(op)]
        self.table_pipes = [op for c in self.circuits for op in self._var_pipes(c.ops)
                            if self._pipe_radius_varies(op) and op.friction == "dissipative"]

    def _var_pipes(self, ops):
        out = []
        for op in ops:
            if op.kind == "pipe" and not self.fixed(op):
                out.append(op)
            out += self._var_pipes(op.sub)
        return out

    def _pipe_radius_varies(self, op) -> bool:
        return any(op.paths[k] in self.varied for k in ("d", "nu", "rho"))


    # -- frequency-only terms ------------------------------------------------
    def terms(self, f) -> dict:
        """Everything that depends only on frequency, at the nodes ``f`` (any shape)."""
        s = 2j * np.pi * f
        out = {"s": s, "s2": s * s, "f": f}
        if self.table_pipes:
            out["half_log_omega"] = 0.5 * np.log(2 * np.pi * f)
        hyd = self.base.hydraulics
        cache: dict = {}

        def fixed_tm(op):
            if op.kind == "valve":
                return (1, op.obj.resistance, 0, 1)
            if op.kind == "shunt":
                return (1, 0, s * op.obj, 1)
            if op.kind == "pipe":
                key = ("friction", op.obj.radius, op.obj.friction)
                if key not in cache and op.obj.friction != "lossless":
                    cache[key] = _el.pipe_friction_factor(op.obj, hyd.fluid, s)
                a, b, c, _ = _el.pipe(op.obj, hyd.fluid, s, cache.get(key))
                return (a, b, c, a)
            return (1, 0, _el.branch_admittance(op.obj, hyd.fluid, s, cache), 1)

        def walk(gs):
            for kind, item, key in gs:
                if kind == "fixed":
                    tm = _IDENTITY
                    for op in item:
                        tm = _mat(tm, fixed_tm(op))
                    out[("grp", key)] = tm
                elif item.kind == "branch":
                    walk(item.key)

        for ci, _, _ in self.unique:
            walk(self.groups[ci])
        if hyd is not None:
            for op in self.fixed_pipes_q:
                if op.friction == "lossless":
                    out[("q", id(op))] = (1, 1)
                else:
                    key = ("friction", op.obj.radius, op.obj.friction)
                    if key not in cache:
                        cache[key] = _el.pipe_friction_factor(op.obj, hyd.fluid, s)
                    q = np.sqrt(cache[key])
                    out[("q", id(op))] = (q, 1 / q)
        return out

    # -- per (row, node) -------------------------------------------------------
    def _pipe_tm(self, op, r, t):
        s = t["s"]
        L, d = r[op.paths["L"]], r[op.paths["d"]]
        rho, nu, beta = r[op.paths["rho"]], r[op.paths["nu"]], r[op.paths["beta"]]
        c = np.sqrt(beta / rho)
        area = np.pi * d * d / 4
        if ("q", id(op)) in t:
            q, qi = t[("q", id(op))]
        elif op.friction == "lossless":
            q = qi = 1
        elif op.friction == "linear":
            q = np.sqrt(1 + 32 * nu / (d * d * s))      # F = 1 + 8 nu / (r0^2 s)
            qi = 1 / q
        else:
            tt = _add(np.log(d / 2) - 0.5 * np.log(nu), t["half_log_omega"])
            q, qi = _sqrt_friction(tt, self._table)
        gamma = _mul(_mul(s, L / c), q)
        grow = _unary(np.exp, gamma)
        decay = _div(1.0, grow)
        ch = _mul(_add(grow, decay), 0.5)
        sh = _mul(_sub(grow, decay), 0.5)
        zc = rho * c / area
        return (ch, _mul(sh, _mul(zc, q)), _mul(sh, _mul(1 / zc, qi)), ch)

    def _apply(self, kind, item, key, v, r, t, memo):
        """(element or fixed group) @ v for a lazy column vector v = (v0, v1)."""
        v0, v1 = v
        if kind == "fixed":
            ma, mb, mc, md = t[("grp", key)]
            return _madd(ma, v0, mb, v1), _madd(mc, v0, md, v1)
        op = item
        if op.kind == "valve":                          # [[1, R], [0, 1]]
            return _add(v0, _mul(r[op.paths["R"]], v1)), v1
        if op.kind == "shunt":                          # [[1, 0], [y, 1]]
            y = _mul(t["s"], r[op.paths["V"]] / r[op.paths["beta"]])
            return v0, _add(_mul(y, v0), v1)
        if op.kind == "pipe":
            tm = memo.get(id(op))
            if tm is None:
                tm = memo[id(op)] = self._pipe_tm(op, r, t)
            ma, mb, mc, md = tm
            return _madd(ma, v0, mb, v1), _madd(mc, v0, md, v1)
        y = memo.get(id(op))                            # branch
        if y is None:
            y = memo[id(op)] = self._admittance(op, r, t, memo)
        return v0, _add(_mul(y, v0), v1)

    def _admittance(self, op, r, t, memo):
        """A branch's input admittance Y = (c + d sC) / (a + b sC), (a b; c d) its chain."""
        sc = _mul(t["s"], _capacitance(op, r))
        w0, w1 = self._column(op.key, (1, sc), r, t, memo)
        return _div(w1, w0)

    def _column(self, gs, v, r, t, memo):
        """T @ v for the chain of groups ``gs``, evaluated right to left."""
        ws = _ws()
        mark = ws.mark() if ws is not None else 0
        for kind, item, key in reversed(gs):
            v = self._apply(kind, item, key, v, r, t, memo)
            if ws is not None:
                ws.release(mark, keep=(v, tuple(memo.values())))
        return v

    def port_z(self, ci, pal, r, t):
        """(a, c, d) of unique circuit ``ci``'s chain (chambers included): s Z =
        (s / c) [[a, 1], [1, d]]; d is not computed (0) for a palindromic chain."""
        memo: dict = {}
        a, c = self._column(self.groups[ci], (1, 0), r, t, memo)
        d = 0 if pal else self._column(self.groups[ci], (0, 1), r, t, memo)[1]
        return a, c, d

    def _areas(self, r, side):
        bore, rod = r[f"hydraulics.cylinders.{side}.bore"], r[f"hydraulics.cylinders.{side}.rod"]
        ap = np.pi * bore * bore / 4
        return ap, ap - np.pi * rod * rod / 4

    def port_coefficients(self, r):
        """Per unique circuit: coefficients of (z11, z12, z22) in Ke_ss, Ke_aa, Ke_sa."""
        areas = {side: self._areas(r, side) for side in ("left", "right")} if self.circuits else {}
        out = []
        for ci, members, pal in self.unique:
            coef = {"ss": [0, 0, 0], "aa": [0, 0, 0], "sa": [0, 0, 0]}
            for m in members:
                (s1, c1), (s2, c2) = self.circuits[m].ports
                a1 = areas[s1][0] if c1 == "lower" else -areas[s1][1]
                a2 = areas[s2][0] if c2 == "lower" else -areas[s2][1]
                g1, g2 = (1.0 if s1 == "left" else -1.0), (1.0 if s2 == "left" else -1.0)
                for key, (w1, w2) in (("ss", (1.0, 1.0)), ("aa", (g1, g2))):
                    coef[key][0] = coef[key][0] + a1 * a1 * w1 * w1
                    coef[key][1] = coef[key][1] + 2 * a1 * a2 * w1 * w2
                    coef[key][2] = coef[key][2] + a2 * a2 * w2 * w2
                coef["sa"][0] = coef["sa"][0] + a1 * a1 * g1
                coef["sa"][1] = coef["sa"][1] + a1 * a2 * (g1 + g2)
                coef["sa"][2] = coef["sa"][2] + a2 * a2 * g2
            if pal:   # z22 = z11
                for key in coef:
                    coef[key] = [coef[key][0] + coef[key][2], coef[key][1], 0]
            out.append(coef)
        return out


    def strut(self, r, t):
        """(K_ss, K_aa, K_sa) of the struts: springs, dampers and the HIS, per (row, node)."""
        s = t["s"]
        kl, kr = r["left.spring_stiffness"], r["right.spring_stiffness"]
        cl, cr = r["left.damper"], r["right.damper"]
        mech_s = _add(kl + kr, _mul(s, cl + cr))
        mech_a = _add(kl - kr, _mul(s, cl - cr))
        if not self.circuits:
            return mech_s, mech_s, mech_a
        ws = _ws()
        acc = {"ss": mech_s, "aa": mech_s, "sa": mech_a}
        for (ci, members, pal), coef in zip(self.unique, self.port_coefficients(r)):
            mark = ws.mark() if ws is not None else 0
            a, c, d = self.port_z(ci, pal, r, t)
            inv = _div(s, c)
            # sum_k coef_k z_k = (s / c) (coef_0 a + coef_2 d + coef_1), the first
            # two terms shared between the keys that have the same coefficients
            shared = []
            for key in ("ss", "aa", "sa"):
                w0, w1, w2 = coef[key]
                for (u0, u2), u in shared:
                    if _same(u0, w0) and _same(u2, w2):
                        break
                else:
                    u = _mul(a, w0)
                    if not pal:
                        u = _add(u, _mul(d, w2))
                    shared.append(((w0, w2), u))
                num = _add(u, w1)
                if _is0(num):
                    continue
                acc[key] = _add(acc[key], _mul(inv, num))
            if ws is not None:
                ws.release(mark, keep=tuple(acc.values()))
        return acc["ss"], acc["aa"], acc["sa"]
