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
  (:class:`~hisride.sweep.batch.car_model._Model`), and a design's matrices
  are the base's plus the weighted sum of them.
* **Hydraulics.**  Valve resistances, pipe lengths and diameters (of edges
  and taps) and accumulators (gas volume, pressure, polytropic index,
  precharge) change the circuits' multi-port volume stiffness s Z(s): the
  network solver of :mod:`hisride.hydraulics.graph` runs on the flattened
  (design, frequency) axis with those values as arrays
  (:func:`~hisride.hydraulics.graph.batch_volume_stiffness`).  A pipe whose
  diameter is fixed keeps its frequency-only friction factor.  The
  cylinders' areas scale each port's part (W = diag(a) L), their chambers
  are shunts at the ports.  Without a varied hydraulic leaf the base car's
  K_his(s) serves every design.
* **Solve.**  D(s) with frequency last, the unpivoted LDL^T of
  :func:`hisride.car.model._ldl_solve_t` (pivoted where a pivot cancels).
* **Road and quadrature.**  One-sided response PSDs sum_ij H_i S_ij H_j^*
  with the corners' spectral matrix S (speed-dependent, design-independent:
  the geometry is fixed), ISO 2631-1 weightings |W|^2, Gauss-Kronrod 7/15
  panels (one on [0, 1] Hz in f = t^2, then panels of 0.3 in ln f).  A row's
  error estimate is its nested |K15 - G7| on each mean square, relative,
  with an absolute floor of 1e-12 of sum_ij |H_i| |S_ij| |H_j| (the size of
  the terms) for outputs a symmetry cancels, as the reference's quadrature.
  Rows above ``rtol`` are integrated again on panels half as wide, up to four
  times; rows still above it go to the reference (per-design adaptive
  quadrature).  So no row is silently wrong.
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

import numpy as np

from ...car.model import _ldl_solve_t
from ...car.params import Car
from ...errors import ParameterError
from ...params import FIELD_BOUNDS
from ...ride import _NODES, _W7, _W15
from ..paths import vehicle_dict
from ..reference import BatchResult, evaluate_reference
from .car_model import _BOUNDS, _Model, batchable
from .fields import _check_call, _design_params, _field, _leaves, _mark_range, _validate

__all__ = ["evaluate_car", "batchable"]

# Base grid: a linear GK15 panel on [0, _F_LOG] Hz, then panels of _DU in ln f.
_F_LOG = 1.0
_DU = 0.3
_REFINE = 4                     # halvings of the panels before the reference takes a row
_CHUNK_NODES = 40_000           # (frequency, design) points per dense pass


# --------------------------------------------------------------------- the grid

def _panels(band, du):
    """Panels [(a, b, kind)] over the band: linear to 1 Hz (one at the base
    width, split alike when ``du`` is refined; the first from 0 Hz in
    f = b t^2, kind "sqrt"), then ``du`` in ln f (kind "log")."""
    lo, hi = band
    out, start = [], lo
    if lo <= 0:
        f1 = min(_F_LOG, hi)
        n_lin = max(1, int(round(_DU / du)))
        edges = np.linspace(0.0, f1, n_lin + 1)
        out += [(float(a), float(b), "sqrt" if a == 0 else "lin")
                for a, b in zip(edges[:-1], edges[1:])]
        start = f1
    if hi > start:
        n = max(1, int(math.ceil(math.log(hi / start) / du - 1e-9)))
        edges = np.linspace(math.log(start), math.log(hi), n + 1)
        out += [(float(a), float(b), "log") for a, b in zip(edges[:-1], edges[1:])]
    return out


def _grid(band, du):
    """Nodes f [Hz] (n_p * 15,) and the K15 and G7 weights [Hz] on them.

    A panel from 0 Hz is integrated in t with f = b t^2 (df = 2 b t dt): a PSD
    growing like f^-1/2 towards 0 (a car's warp on independent tracks) is
    smooth in t."""
    f, w15, w7 = [], [], []
    for a, b, kind in _panels(band, du):
        if kind == "sqrt":
            t = 0.5 * (1 + _NODES)
            x, half, jac = b * t * t, 0.5, 2 * b * t
        else:
            half, mid = 0.5 * (b - a), 0.5 * (b + a)
            u = mid + half * _NODES
            x, jac = (np.exp(u), np.exp(u)) if kind == "log" else (u, np.ones_like(u))
        f.append(x)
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


def _row_errors(params: dict, concrete, n) -> np.ndarray:
    """One-line reason per row with a value out of range (None where valid), on
    the values the designs end with (a later path overrides an earlier one)."""
    err = np.full(n, None, dtype=object)
    for cp in dict.fromkeys(cp for cps in concrete for cp in cps):
        fld = _field(cp)
        lo, hi = _BOUNDS[fld]
        allowed = None if fld in FIELD_BOUNDS else \
            f"must be a finite number in [{lo:g}, {hi:g}] N/m"    # an anti-roll bar's
        _mark_range(err, cp, params[cp], _BOUNDS, allowed)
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
    errors = _row_errors(params, concrete, n)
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
