"""The model of a batch of corner-form cars (:mod:`hisride.sweep.batch.car`):
which paths are batched, the affine mechanics, the hydraulic values per
design, K_his(s) and K_his(0)."""

from __future__ import annotations

import re

import numpy as np

from ...car.params import Car
from ...params import FIELD_BOUNDS
from ..paths import apply, build
from .fields import _NO_RIDE_EFFECT, _field, _leaves, _mark_precharge, _mark_rod

_AFFINE = re.compile(r"^(body\.(mass|roll_inertia|pitch_inertia)"
                     r"|corners\[\d+\]\.(unsprung_mass|tyre_stiffness|tyre_damping"
                     r"|spring_stiffness|damper)"
                     r"|anti_roll_bars\[\d+\]\.stiffness)$")
_EDGE_ELEMENT = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.edges\[(\d+)\]\.elements\[(\d+)\]\."
                     r"(resistance|laminar_resistance|length|diameter)$")
_TAP_ELEMENT = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.taps\[(\d+)\]\.elements\[(\d+)\]\."
                    r"(resistance|laminar_resistance|length|diameter)$")
_CYL = re.compile(r"^hydraulics\.cylinders\.([A-Za-z_][A-Za-z0-9_]*)\."
                  r"(bore|rod|volume_lower|volume_upper)$")
_TAP_ACC = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.taps\[(\d+)\]\.accumulator\."
                      r"(gas_volume|pressure|polytropic_index|precharge_pressure"
                      r"|precharge_volume)$")
#: The ranges of the fields, :data:`hisride.params.FIELD_BOUNDS` and the
#: anti-roll bars' (the AntiRollBar's own check).
_BOUNDS = dict(FIELD_BOUNDS, stiffness=(0.0, 1e14))


def batchable(base: Car, concrete) -> bool:
    """Whether every concrete path is one :func:`evaluate_car` batches."""
    patterns = (_AFFINE, _EDGE_ELEMENT, _TAP_ELEMENT, _TAP_ACC, _CYL)
    return all(any(p.match(cp) for p in patterns) or _field(cp) in _NO_RIDE_EFFECT
               for cp in concrete)


class _Model:
    """The base car, the affine derivatives and the hydraulic overrides of a batch."""

    def __init__(self, base: Car, data: dict, params: dict, varied: set, n: int):
        from ...car import mechanics as mech
        self.base, self.n = base, n
        self.nd, self.nc = len(base.dofs), len(base.corners)
        mats = (mech.mass_matrix, mech.damping_matrix, mech.stiffness_matrix,
                mech.road_stiffness, mech.road_damping)
        self.mats0 = [np.asarray(m(base), dtype=float) for m in mats]
        self.deriv, self.coef = [], []
        base_values = _leaves(data)
        for cp in sorted(varied):
            if not _AFFINE.match(cp):
                continue
            x0 = float(base_values[cp])
            step = max(abs(x0), 1.0)
            if x0 + step > _BOUNDS[_field(cp)][1]:
                step = -0.5 * abs(x0)        # at the top of its range: a step down
            moved = build(apply(data, [cp], [x0 + step]))
            # each matrix is affine in the leaf: one difference is the derivative
            self.deriv.append([(np.asarray(m(moved), dtype=float) - m0) / step
                               for m, m0 in zip(mats, self.mats0)])
            self.coef.append(np.broadcast_to(params[cp], (n,)) - x0)
        # (circuit, "edge" | "tap", index) -> {element index: value (a valve's
        # resistance) or {"length", "diameter"} (a pipe's)}; (circuit, "acc",
        # tap) -> {accumulator field: value}; values (n,)
        self.hyd = {}
        for cp in sorted(varied):
            for pat, kind in ((_EDGE_ELEMENT, "edge"), (_TAP_ELEMENT, "tap"), (_TAP_ACC, "acc")):
                m = pat.match(cp)
                if not m:
                    continue
                c, i = int(m.group(1)), int(m.group(2))
                value = np.broadcast_to(params[cp], (n,))
                entry = self.hyd.setdefault((c, kind, i), {})
                if kind == "acc":
                    entry[m.group(3)] = value
                elif m.group(4) in ("length", "diameter"):
                    entry.setdefault(int(m.group(3)), {})[m.group(4)] = value
                else:
                    entry[int(m.group(3))] = value
        self.cyl = {}                                 # corner -> {cylinder field: (n,)}
        for cp in sorted(varied):
            m = _CYL.match(cp)
            if m:
                self.cyl.setdefault(m.group(1), {})[m.group(2)] = \
                    np.broadcast_to(params[cp], (n,))

    def cylinder_errors(self, err: np.ndarray) -> None:
        """A rod as wide as its bore (the Cylinder's own check) into ``err``."""
        hyd = self.base.hydraulics
        for corner, fields in self.cyl.items():
            if not {"bore", "rod"} & set(fields):
                continue
            cyl = hyd.cylinder(corner)
            _mark_rod(err, f"hydraulics.cylinders.{corner}.rod", fields.get("rod", cyl.rod),
                      fields.get("bore", cyl.bore))

    def _ports(self, net, rows: np.ndarray):
        """(signed areas (P, len(rows)) [m^2], chamber capacitances (P, len(rows))
        [m^3/Pa]) of a circuit's ports, or None when no cylinder of theirs varies."""
        hyd = self.base.hydraulics
        if not any(p.split(".")[0] in self.cyl for p in net.ports):
            return None
        beta = hyd.fluid.bulk_modulus
        areas, caps = [], []
        for port in net.ports:
            corner, chamber = port.split(".")
            cyl, fields = hyd.cylinder(corner), self.cyl.get(corner, {})

            def get(name, default):
                return fields[name][rows] if name in fields else np.full(rows.size, default)

            full = np.pi / 4 * get("bore", cyl.bore) ** 2
            areas.append(full if chamber == "lower" else -(full - np.pi / 4 *
                                                           get("rod", cyl.rod) ** 2))
            caps.append(get(f"volume_{chamber}", cyl.volume(chamber)) / beta)
        return np.array(areas), np.array(caps)

    def _unit_rows(self, net) -> np.ndarray:
        """The strut rows L_c of a circuit's ports' corners (P, nd): W = diag(a) L."""
        from ...car.mechanics import strut_rows
        rows = strut_rows(self.base)
        index = {c: i for i, c in enumerate(self.base.corner_names)}
        return np.array([rows[index[p.split(".")[0]]] for p in net.ports])

    def precharge_errors(self, err: np.ndarray) -> None:
        """A precharge above the static pressure (the Accumulator's own check):
        the row's reason into ``err`` where it has none yet."""
        hyd = self.base.hydraulics
        for (c, kind, j), fields in self.hyd.items():
            acc = hyd.circuits[c].taps[j].branch.accumulator if kind == "acc" else None
            if acc is None or acc.gas_volume is not None or \
                    not {"precharge_pressure", "pressure"} & set(fields):
                continue
            _mark_precharge(err, f"hydraulics.circuits[{c}].taps[{j}].accumulator."
                                 "precharge_pressure",
                            fields.get("precharge_pressure", acc.precharge_pressure),
                            fields.get("pressure", acc.pressure))

    def matrices(self, rows: np.ndarray):
        """(M, C, K, K_t, C_t) of the designs ``rows``, each (len(rows), ...)."""
        out = [np.broadcast_to(m0, (rows.size,) + m0.shape).copy() for m0 in self.mats0]
        for der, coef in zip(self.deriv, self.coef):
            for k, d in enumerate(der):
                if np.any(d):
                    out[k] += coef[rows][:, None, None] * d
        return out

    def _overrides(self, circuit: int, net, rows: np.ndarray):
        """{("edge", i): resistances, ("tap", j): (resistances, C_acc)} of a
        circuit for the designs ``rows`` (arrays of shape (len(rows), 1))."""
        def per_element(fields, elements):
            out = []
            for k in range(len(elements)):
                v = fields.get(k)
                if isinstance(v, dict):
                    out.append({f: x[rows][:, None] for f, x in v.items()})
                else:
                    out.append(None if v is None else v[rows][:, None])
            return out

        out = {}
        for i, edge in enumerate(net.edges):
            fields = self.hyd.get((circuit, "edge", i))
            if fields is not None:
                out[("edge", i)] = per_element(fields, edge.elements)
        for j, tap in enumerate(net.taps):
            res_f = self.hyd.get((circuit, "tap", j))
            acc_f = self.hyd.get((circuit, "acc", j))
            if res_f is None and acc_f is None:
                continue
            res = None if res_f is None else per_element(res_f, tap.branch.elements)
            cap = None if acc_f is None else self._capacitance(tap, acc_f, rows)[:, None]
            out[("tap", j)] = (res, cap)
        return out

    @staticmethod
    def _capacitance(tap, fields: dict, rows: np.ndarray) -> np.ndarray:
        """C_a = V_m / (n p_m), V_m = V_0 (p_0 / p_m)^(1/n) with a precharge [m^3/Pa]."""
        acc = tap.branch.accumulator

        def get(name):
            return fields[name][rows] if name in fields else getattr(acc, name)

        n_pol, p = get("polytropic_index"), get("pressure")
        if acc.gas_volume is not None:
            vol = get("gas_volume")
        else:
            vol = get("precharge_volume") * (get("precharge_pressure") / p) ** (1.0 / n_pol)
        return np.broadcast_to(vol / (n_pol * p), rows.shape).astype(float)

    def his(self, s: np.ndarray, rows: np.ndarray) -> np.ndarray | None:
        """K_his(s) of the designs, (nd, nd, len(rows), len(s)), or None without HIS."""
        from ...hydraulics import coupling, graph
        hyd = self.base.hydraulics
        if hyd is None:
            return None
        nd = self.nd
        if not self.hyd and not self.cyl:            # one K_his(s) for every design
            kv_t, kron = coupling.his_factors_t(self.base, s)
            k = (kron.T @ kv_t).reshape(nd, nd, 1, s.size)
            return np.broadcast_to(k, (nd, nd, rows.size, s.size))
        cache: dict = {}
        solved = []                  # [(signature, overrides, s Z, summed W (x) W)]
        for c, net in enumerate(hyd.circuits):
            over = self._overrides(c, net, rows)
            ports = self._ports(net, rows)
            if ports is None:
                wm = coupling.displacement_matrix(self.base, net)
                areas = None
            else:             # W = diag(a) L per design: the areas go with s Z
                wm, (areas, over[("chambers",)]) = self._unit_rows(net), \
                    (ports[0], ports[1][:, :, None])
            kron = np.einsum("ia,jb->abij", wm, wm).reshape(nd * nd, -1)
            key = graph.signature(net, hyd)
            # a mirrored circuit with the same values (a [*] path) has the same s Z
            twin = next((x for x in solved if x[0] == key and _same(x[1], over)
                         and _same(x[2], areas)), None)
            if twin is not None:
                twin[4] = twin[4] + kron
                continue
            sz = graph.batch_volume_stiffness(net, hyd, s, over, rows.size, cache)
            if areas is not None:
                sz = sz * (areas[:, None] * areas[None, :])[..., None]
            solved.append([key, over, areas, sz.reshape(-1, rows.size * s.size), kron])
        total = sum(kron @ sz for *_, sz, kron in solved)
        return total.reshape(nd, nd, rows.size, s.size)

    def his_static(self, rows: np.ndarray) -> np.ndarray:
        """K_his(0) = sum_c (W^T 1)(1^T W) / C_total (len(rows), nd, nd)."""
        from ...hydraulics import coupling, graph
        hyd = self.base.hydraulics
        out = np.zeros((rows.size, self.nd, self.nd))
        if hyd is None:
            return out
        beta = hyd.fluid.bulk_modulus
        for c, net in enumerate(hyd.circuits):
            total = np.full(rows.size, graph.network_capacitance(net, hyd))
            for j, tap in enumerate(net.taps):
                acc_f = self.hyd.get((c, "acc", j))
                if acc_f is not None:
                    total += self._capacitance(tap, acc_f, rows) - \
                        tap.branch.accumulator.capacitance
            # a pipe's volume is capacitance too: V / beta
            chains = [(("edge", i), e.elements) for i, e in enumerate(net.edges)] + \
                [(("tap", j), t.branch.elements) for j, t in enumerate(net.taps)]
            for (kind, i), elements in chains:
                for k, v in self.hyd.get((c, kind, i), {}).items():
                    if isinstance(v, dict):
                        p = elements[k]
                        length = v.get("length", np.full(self.n, p.length))[rows]
                        diam = v.get("diameter", np.full(self.n, p.diameter))[rows]
                        total += (np.pi / 4 * diam ** 2 * length - p.volume) / beta
            ports = self._ports(net, rows)
            if ports is None:
                col = np.broadcast_to(coupling.displacement_matrix(self.base, net).sum(axis=0),
                                      (rows.size, self.nd))
            else:
                areas, caps = ports
                col = areas.T @ self._unit_rows(net)            # (designs, nd): W^T 1
                total += caps.sum(axis=0) - \
                    sum(hyd.cylinder(p.split(".")[0]).volume(p.split(".")[1])
                        for p in net.ports) / beta
            out += col[:, :, None] * col[:, None, :] / total[:, None, None]
        return out


def _same(x, y) -> bool:
    """Two circuits' overrides (dicts, lists, tuples of arrays, None) hold the
    same values."""
    if x is None or y is None:
        return x is y
    if isinstance(x, dict) or isinstance(y, dict):
        return isinstance(x, dict) and isinstance(y, dict) and x.keys() == y.keys() and \
            all(_same(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)) or isinstance(y, (list, tuple)):
        return isinstance(x, (list, tuple)) and isinstance(y, (list, tuple)) and \
            len(x) == len(y) and all(_same(a, b) for a, b in zip(x, y))
    return bool(np.array_equal(x, y))
