"""The ride table of many corner-form cars at once (issue 13, full cars).

:func:`evaluate_car` has the signature and result of
:func:`hisride.sweep.reference.evaluate_reference` and computes the same
numbers (the exact model of :mod:`hisride.car.model` on the four-wheel road
of :func:`hisride.car.ride.corner_spectral_matrix`) with numpy over
(frequency x design) arrays, no Python object per design.

Method
------
* **Mechanics, exactly affine.**  M, C, K and the road forcing K_t + s C_t
  are affine in the masses and inertias, tyre, spring, damper and anti-roll
  bar coefficients (each enters one term of the energy).  For each varied
  leaf the derivative matrices are one difference of the base car's matrices
  (``_Affine``), and a design's matrices are the base's plus the weighted
  sum of them: a small matrix product over the design axis.
* **Hydraulics.**  Valve resistances and pipe lengths and diameters (of
  edges and taps) and accumulators (gas volume, pressure, polytropic index,
  precharge) change the circuits' multi-port volume stiffness s Z(s); the
  network solver of :mod:`hisride.hydraulics.graph` (nodal analysis,
  junctions eliminated) runs on the flattened (design, frequency) axis with
  those values as arrays.  A pipe whose diameter is fixed keeps its
  frequency-only friction factor; pipes nothing varies are shared.  Without a varied hydraulic leaf the
  base car's K_his(s) serves every design.
* **Solve.**  D(s) with frequency last, the unpivoted LDL^T of
  :func:`hisride.car.model._ldl_solve_t` (pivoted where a pivot cancels).
* **Road and quadrature.**  One-sided response PSDs sum_ij H_i S_ij H_j^*
  with the corners' spectral matrix S (speed-dependent, design-independent:
  the geometry is fixed), ISO 2631-1 weightings |W|^2, Gauss-Kronrod 7/15
  panels (a linear one on [0, 1] Hz, then panels of 0.3 in ln f); a row's
  error estimate is its nested |K15 - G7| on each mean square, relative
  (an absolute floor of 1e-12 of sum_ij |H_i| |S_ij| |H_j|, the size of the
  terms, for outputs a symmetry cancels, as the reference's quadrature).  Rows above ``rtol`` are integrated again
  on panels half as wide, twice; rows still above it go to the reference
  (per-design adaptive quadrature).  So no row is silently wrong.
* **Static stiffness** (the ``roll_stiffness`` and ``bounce_stiffness``
  columns): 1 / [D(0)^-1]_jj of the body coordinate, K_his(0) from each
  circuit's total capacitance, as :func:`hisride.stiffness`.

Which paths are batched
-----------------------
``body.mass``, ``body.roll_inertia``, ``body.pitch_inertia``;
``corners[i].unsprung_mass | tyre_stiffness | tyre_damping |
spring_stiffness | damper``; ``anti_roll_bars[i].stiffness``; in graph-form
circuits a valve's ``...edges[i].elements[k].resistance`` (or
``laminar_resistance``), a pipe's ``length`` and ``diameter`` there, the same
in ``...taps[j].elements[k]``, and ``...taps[j].accumulator.<field>``; the
handling-only fields (no ride number depends on them); the cylinders'
``hydraulics.cylinders.<corner>.bore | rod | volume_lower | volume_upper``
(the ports' areas scale s Z per design, W = diag(a) L; the chambers'
compressibility is a shunt at the ports).  Any other path (geometry, the
fluid, the body points) makes the call run on the reference evaluator,
with the same result type.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ...car.model import _ldl_solve_t
from ...car.params import Car
from ...errors import ParameterError
from ...params import FIELD_BOUNDS, FIELD_UNITS, _range_text
from ...ride import _NODES, _W7, _W15
from ..paths import apply, build, vehicle_dict
from ..reference import BatchResult, evaluate_reference
from .fields import _NO_RIDE_EFFECT, _check_call, _design_params, _field, _leaves, _validate

__all__ = ["evaluate_car", "batchable"]

_AFFINE = re.compile(r"^(body\.(mass|roll_inertia|pitch_inertia)"
                     r"|corners\[\d+\]\.(unsprung_mass|tyre_stiffness|tyre_damping"
                     r"|spring_stiffness|damper)"
                     r"|anti_roll_bars\[\d+\]\.stiffness)$")
_EDGE_R = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.edges\[(\d+)\]\.elements\[(\d+)\]\."
                     r"(resistance|laminar_resistance|length|diameter)$")
_TAP_R = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.taps\[(\d+)\]\.elements\[(\d+)\]\."
                    r"(resistance|laminar_resistance|length|diameter)$")
_CYL = re.compile(r"^hydraulics\.cylinders\.([A-Za-z_][A-Za-z0-9_]*)\."
                  r"(bore|rod|volume_lower|volume_upper)$")
_TAP_ACC = re.compile(r"^hydraulics\.circuits\[(\d+)\]\.taps\[(\d+)\]\.accumulator\."
                      r"(gas_volume|pressure|polytropic_index|precharge_pressure"
                      r"|precharge_volume)$")
# Base grid: a linear GK15 panel on [0, _F_LOG] Hz, then panels of _DU in ln f.
_F_LOG = 1.0
_DU = 0.3
_REFINE = 4                     # halvings of the panels before the reference takes a row
_CHUNK_NODES = 40_000           # (frequency, design) points per dense pass
#: The ranges of the fields, :data:`hisride.params.FIELD_BOUNDS` and the
#: anti-roll bars' (the AntiRollBar's own check).
_BOUNDS = dict(FIELD_BOUNDS, stiffness=(0.0, 1e14))


def batchable(base: Car, concrete) -> bool:
    """Whether every concrete path is one :func:`evaluate_car` batches."""
    return all(_AFFINE.match(cp) or _EDGE_R.match(cp) or _TAP_R.match(cp) or _CYL.match(cp)
               or _TAP_ACC.match(cp) or _field(cp) in _NO_RIDE_EFFECT for cp in concrete)


# --------------------------------------------------------------------- the model

class _Model:
    """The base car, the affine derivatives and the hydraulic overrides of a batch."""

    def __init__(self, base: Car, data: dict, params: dict, varied: set, n: int):
        from ...car import mechanics as mech
        self.base, self.n = base, n
        self.nd, self.nc = len(base.dofs), len(base.corners)
        mats = (mech.mass_matrix, mech.damping_matrix, mech.stiffness_matrix,
                mech.road_stiffness, mech.road_damping)
        self.mats0 = [np.asarray(m(base), dtype=float) for m in mats]
        self.leaves, self.deriv, self.coef = [], [], []
        for cp in sorted(varied):
            if not _AFFINE.match(cp):
                continue
            x0 = float(_leaves(data)[cp])
            step = max(abs(x0), 1.0)
            if x0 + step > _BOUNDS[_field(cp)][1]:
                step = -0.5 * abs(x0)        # at the top of its range: a step down
            moved = build(apply(data, [cp], [x0 + step]))
            self.leaves.append(cp)
            # each matrix is affine in the leaf: one difference is the derivative
            self.deriv.append([(np.asarray(m(moved), dtype=float) - m0) / step
                               for m, m0 in zip(mats, self.mats0)])
            self.coef.append(np.broadcast_to(params[cp], (n,)) - x0)
        # (circuit, "edge" | "tap", index) -> {element index: value (a valve's
        # resistance) or {"length", "diameter"} (a pipe's)}; (circuit, "acc",
        # tap) -> {accumulator field: value}; values (n,)
        self.hyd = {}
        for cp in sorted(varied):
            for pat, kind in ((_EDGE_R, "edge"), (_TAP_R, "tap"), (_TAP_ACC, "acc")):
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
        self.params = params

    def cylinder_errors(self, err: np.ndarray) -> None:
        """A rod as wide as its bore (the Cylinder's own check) into ``err``."""
        hyd = self.base.hydraulics
        for corner, fields in self.cyl.items():
            if not {"bore", "rod"} & set(fields):
                continue
            cyl = hyd.cylinder(corner)
            bore = fields.get("bore", np.full(self.n, cyl.bore))
            rod = fields.get("rod", np.full(self.n, cyl.rod))
            for i in np.flatnonzero((rod >= bore) & np.equal(err, None)):
                err[i] = str(ParameterError(f"hydraulics.cylinders.{corner}.rod", float(rod[i]),
                                            f"must be smaller than the bore ({float(bore[i])} m)"))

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
            rows = np.arange(self.n)
            p0 = fields.get("precharge_pressure", np.full(self.n, acc.precharge_pressure))
            pm = fields.get("pressure", np.full(self.n, acc.pressure))
            where = f"hydraulics.circuits[{c}].taps[{j}].accumulator.precharge_pressure"
            for i in rows[(p0 > pm) & np.equal(err, None)]:
                err[i] = str(ParameterError(where, float(p0[i]), f"must be at most the static "
                                                                 f"pressure ({float(pm[i]):g} Pa)"))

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
        from ...hydraulics import graph
        hyd = self.base.hydraulics
        if hyd is None:
            return None
        nd = self.nd
        if not self.hyd and not self.cyl:            # one K_his(s) for every design
            kv_t, kron = graph.his_factors_t(self.base, s)
            k = (kron.T @ kv_t).reshape(nd, nd, 1, s.size)
            return np.broadcast_to(k, (nd, nd, rows.size, s.size))
        cache: dict = {}
        solved = []                  # [(signature, overrides, s Z, summed W (x) W)]
        for c, net in enumerate(hyd.circuits):
            over = self._overrides(c, net, rows)
            ports = self._ports(net, rows)
            if ports is None:
                wm = graph.displacement_matrix(self.base, net)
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
            w, u, nj = graph._nodal(net, hyd, s, cache, over, (rows.size, s.size))
            size = w.shape[0]
            sz = graph.port_volume_stiffness(w.reshape(size, size, -1), u.reshape(size, -1), nj)
            if areas is not None:
                n_ports = len(net.ports)
                sz = sz.reshape(n_ports, n_ports, rows.size, s.size) * \
                    (areas[:, None] * areas[None, :])[..., None]
            solved.append([key, over, areas, sz.reshape(-1, rows.size * s.size), kron])
        total = sum(kron @ sz for *_, sz, kron in solved)
        return total.reshape(nd, nd, rows.size, s.size)

    def his_static(self, rows: np.ndarray) -> np.ndarray:
        """K_his(0) = sum_c (W^T 1)(1^T W) / C_total (len(rows), nd, nd)."""
        from ...hydraulics import graph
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
                col = np.broadcast_to(graph.displacement_matrix(self.base, net).sum(axis=0),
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


# --------------------------------------------------------------------- the grid

def _panels(band, du):
    """Panels [(a, b, log)] over the band: linear to 1 Hz (one at the base width,
    split alike when ``du`` is refined), then ``du`` in ln f."""
    lo, hi = band
    out, start = [], lo
    if lo <= 0:
        f1 = min(_F_LOG, hi)
        n_lin = max(1, int(round(_DU / du)))
        edges = np.linspace(0.0, f1, n_lin + 1)
        out += [(float(a), float(b), False) for a, b in zip(edges[:-1], edges[1:])]
        start = f1
    if hi > start:
        n = max(1, int(math.ceil(math.log(hi / start) / du - 1e-9)))
        edges = np.linspace(math.log(start), math.log(hi), n + 1)
        out += [(float(a), float(b), True) for a, b in zip(edges[:-1], edges[1:])]
    return out


def _grid(band, du):
    """Nodes f [Hz] (n_p * 15,) and the K15 and G7 weights [Hz] on them."""
    f, w15, w7 = [], [], []
    for a, b, log in _panels(band, du):
        half, mid = 0.5 * (b - a), 0.5 * (b + a)
        x = mid + half * _NODES
        jac = np.exp(x) if log else np.ones_like(x)
        f.append(np.exp(x) if log else x)
        w15.append(half * _W15 * jac)
        w7.append(half * _W7 * jac)
    return np.concatenate(f), np.concatenate(w15), np.concatenate(w7)


# --------------------------------------------------------------------- integration

def _outputs_rows(car: Car, outputs):
    """Per requested output: (kind, index, weighting) with kind in
    {"body", "tyre", "defl", "point"}."""
    from ...car.mechanics import geometry
    body = ["bounce"] + (["roll"] if car.has_roll else []) + (["pitch"] if car.has_pitch else [])
    corners = list(car.corner_names)
    points = {p.name: row for p, row in zip(car.body_points, geometry(car, car.body_points))}
    out = []
    for o in outputs:
        for i, b in enumerate(body):
            if o == f"{b}_acc":
                out.append(("body", i, None))
            elif o == f"{b}_acc_{'wk' if b == 'bounce' else 'we'}":
                out.append(("body", i, "Wk" if b == "bounce" else "We"))
        if o.startswith("tyre_force_"):
            out.append(("tyre", corners.index(o[len("tyre_force_"):]), None))
        elif o.startswith("deflection_"):
            out.append(("defl", corners.index(o[len("deflection_"):]), None))
        elif o.startswith("point_acc_wk_"):
            out.append(("point", points[o[len("point_acc_wk_"):]], "Wk"))
    return out


def _mean_squares(model: _Model, rows, outputs, speeds, road, f, w15, w7):
    """Mean squares (len(rows), n_o, n_v), their nested error and the
    Cauchy-Schwarz scale, on one grid."""
    from ...car.mechanics import strut_rows
    from ...car.ride import corner_spectral_matrix
    from ...iso2631 import weighting_abs
    car = model.base
    nd, nc, nb = model.nd, model.nc, model.nd - model.nc
    s = 2j * np.pi * f
    spec = [np.ascontiguousarray(corner_spectral_matrix(road, car, f, v).transpose(1, 2, 0))
            for v in speeds]                                       # (nc, nc, n_f)
    wsq = {w: weighting_abs(w, f) ** 2 for w in ("Wk", "We")}
    kinds = _outputs_rows(car, outputs)
    lrows = strut_rows(car)
    n_o, n_v = len(outputs), len(speeds)
    ms = np.empty((rows.size, n_o, n_v))
    err = np.empty_like(ms)
    scale = np.empty_like(ms)
    per = max(1, _CHUNK_NODES // f.size)
    for b0 in range(0, rows.size, per):
        part = rows[b0:b0 + per]
        m_, c_, k_, kt, ct = model.matrices(part)
        # D with frequency last: (nd, nd, designs, n_f)
        d = (m_.transpose(1, 2, 0)[..., None] * s ** 2 + c_.transpose(1, 2, 0)[..., None] * s
             + k_.transpose(1, 2, 0)[..., None]).astype(complex)
        his = model.his(s, part)
        if his is not None:
            d = d + his
        fr = kt.transpose(1, 2, 0)[..., None] + ct.transpose(1, 2, 0)[..., None] * s
        shape = (part.size, f.size)
        t = _ldl_solve_t(d.reshape(nd, nd, -1), fr.reshape(nd, nc, -1)).reshape(
            (nd, nc) + shape)
        bad = ~np.all(np.isfinite(t), axis=(0, 1, 3))
        h = np.empty((n_o, nc) + shape, dtype=complex)
        for j, (kind, idx, _) in enumerate(kinds):
            if kind == "body":
                h[j] = s ** 2 * t[nc + idx]
            elif kind == "point":
                h[j] = s ** 2 * np.einsum("b,bkdf->kdf", idx, t[nc:nc + nb])
            elif kind == "defl":
                h[j] = np.einsum("i,ikdf->kdf", lrows[idx], t)
            else:      # tyre force f_c (xi_c - z_c), f_c = k_t + s c_t of the corner
                fc = fr[idx, idx]
                h[j] = -fc[None] * t[idx]
                h[j, idx] += fc
        for vi, sp in enumerate(spec):
            # sum_ij H_i S_ij H_j^* (real): the PSD of every output
            hs = np.einsum("okdf,klf->oldf", h, sp)
            psd = np.einsum("oldf,oldf->odf", hs, h.conj()).real
            ah = np.abs(h)
            bound = np.einsum("okdf,klf,oldf->odf", ah, np.abs(sp), ah, optimize=True)
            for j, (_, _, wname) in enumerate(kinds):
                if wname is not None:
                    psd[j] *= wsq[wname]
                    bound[j] *= wsq[wname]
            k15, g7 = psd @ w15, psd @ w7                          # (n_o, designs)
            ms[b0:b0 + part.size, :, vi] = k15.T
            err[b0:b0 + part.size, :, vi] = np.abs(k15 - g7).T
            scale[b0:b0 + part.size, :, vi] = (bound @ w15).T
        ms[b0:b0 + part.size][bad] = np.nan
    return ms, err, scale


def _converged(ms, err, scale, rtol):
    # relative on each RMS (half the mean square's), with an absolute floor
    ok = err <= 2 * rtol * np.abs(ms) + 1e-12 * scale
    return np.all(ok, axis=(1, 2)) & np.all(np.isfinite(ms), axis=(1, 2))


def _static(model: _Model, rows: np.ndarray):
    """(roll, bounce) static stiffness of the designs: 1 / [D(0)^-1]_jj."""
    _, _, k_, _, _ = model.matrices(rows)
    d0 = k_ + model.his_static(rows)
    nc = model.nc
    body = ["bounce"] + (["roll"] if model.base.has_roll else []) + \
        (["pitch"] if model.base.has_pitch else [])
    with np.errstate(all="ignore"):
        try:
            inv = np.linalg.inv(d0)
        except np.linalg.LinAlgError:
            inv = np.full_like(d0, np.nan)
    out = {}
    for key in ("roll", "bounce"):
        out[key] = 1.0 / inv[:, nc + body.index(key), nc + body.index(key)] \
            if key in body else np.full(rows.size, np.nan)
    return out["roll"], out["bounce"]


def _allowed(fld: str) -> str:
    if fld in FIELD_BOUNDS:
        return _range_text(fld, FIELD_UNITS[fld])
    lo, hi = _BOUNDS[fld]
    return f"must be a finite number in [{lo:g}, {hi:g}] N/m"


def _row_errors(vals, concrete, n) -> np.ndarray:
    """One-line reason per row with a value out of range (None where valid)."""
    err = np.full(n, None, dtype=object)
    for col, cps in enumerate(concrete):
        for cp in cps:
            fld = _field(cp)
            lo, hi = _BOUNDS[fld]
            x = vals[:, col]
            with np.errstate(invalid="ignore"):
                out = ~((x >= lo) & (x <= hi))
            for i in np.flatnonzero(out & np.equal(err, None)):
                err[i] = str(ParameterError(cp, float(x[i]), _allowed(fld)))
    return err


def evaluate_car(base, paths, values, speeds=(10.0, 30.0), outputs=("bounce_acc_wk",),
                 band_hz=(0.0, 20.0), road=None, rtol: float = 1e-3) -> BatchResult:
    """The ride table of many corner-form cars (module docstring).

    Parameters
    ----------
    base : Car
        The car every design starts from.
    paths, values, speeds, outputs, band_hz, road, rtol
        As :func:`hisride.sweep.reference.evaluate_reference`; ``outputs``
        among :func:`hisride.car.ride.car_rms_keys` of ``base``.

    Returns
    -------
    BatchResult
        Every row within ``rtol`` (its ``error_estimate``), or with its
        ``error``: a value out of :data:`hisride.params.FIELD_BOUNDS`, a
        singular response, or the reference's reason.
    """
    from ...car.ride import car_rms_keys
    if not isinstance(base, Car):
        raise ParameterError("base", base, "must be a corner-form hisride Car "
                                           "(hisride.preset('full_car_roll_his'), ...)")
    speeds, outputs, band, road = _check_call(speeds, outputs, car_rms_keys(base), band_hz,
                                              road, rtol)
    data = vehicle_dict(base)
    leaves = _leaves(data)
    paths, vals, concrete = _validate(paths, values, data, leaves, _BOUNDS)
    flat = [cp for cps in concrete for cp in cps]
    if not batchable(base, flat):
        return evaluate_reference(data, paths, vals, speeds, outputs, band, road, rtol)
    n = vals.shape[0]
    params = _design_params(leaves, concrete, vals)
    errors = _row_errors(vals, concrete, n)
    model = _Model(base, data, params, set(flat), n)
    model.precharge_errors(errors)
    model.cylinder_errors(errors)

    columns = {f"{o}@{v:g}": np.full(n, np.nan) for o in outputs for v in speeds}
    estimate = np.full(n, np.nan)
    panels = np.zeros(n, dtype=int)
    roll_k, bounce_k = np.full(n, np.nan), np.full(n, np.nan)
    todo = np.flatnonzero(np.equal(errors, None))
    if todo.size:
        roll_k[todo], bounce_k[todo] = _static(model, todo)
    ms_all = np.full((n, len(outputs), len(speeds)), np.nan)
    du = _DU
    for level in range(_REFINE + 1):
        if not todo.size:
            break
        f, w15, w7 = _grid(band, du)
        with np.errstate(all="ignore"):
            ms, err, scale = _mean_squares(model, todo, outputs, speeds, road, f, w15, w7)
        done = _converged(ms, err, scale, rtol)
        ms_all[todo[done]] = ms[done]
        rel = np.max(err / np.maximum(2 * np.abs(ms), 1e-300), axis=(1, 2))
        estimate[todo[done]] = np.minimum(rel[done], rtol)
        panels[todo[done]] = f.size // 15
        todo = todo[~done]
        du /= 2
    if todo.size:        # the reference's adaptive quadrature, per design
        ref = evaluate_reference(data, paths, vals[todo], speeds, outputs, band, road, rtol)
        for oi, o in enumerate(outputs):
            for vi, v in enumerate(speeds):
                ms_all[todo, oi, vi] = ref.columns[f"{o}@{v:g}"] ** 2
        estimate[todo] = ref.error_estimate
        errors[todo] = np.where(np.equal(ref.error, None), errors[todo], ref.error)
    for oi, o in enumerate(outputs):
        for vi, v in enumerate(speeds):
            columns[f"{o}@{v:g}"] = np.sqrt(np.maximum(ms_all[:, oi, vi], 0.0))
    failed = np.not_equal(errors, None)
    for col in columns.values():
        col[failed] = np.nan
    roll_k[failed] = bounce_k[failed] = np.nan
    estimate[failed] = np.nan
    columns["roll_stiffness"] = roll_k
    columns["bounce_stiffness"] = bounce_k
    return BatchResult(columns, errors, estimate, panels)


#: Designs per task a sweep on this evaluator aims at.
evaluate_car.chunk_size = 512
