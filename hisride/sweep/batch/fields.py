"""Which paths name which model parameters, and how the call and the rows are
validated.

A path names concrete leaves of the parsed vehicle file (:func:`_leaves`,
:func:`~hisride.sweep.paths.expand`); each must be a parameter the model reads,
or one no linear ride number depends on (``_NO_RIDE_EFFECT``).  A row with a
value out of :data:`hisride.params.FIELD_BOUNDS` (or rod >= bore, a precharge
above the static pressure) gets its one-line reason instead of a result.
"""

from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from ...params import FIELD_BOUNDS, FIELD_UNITS, _range_text
from ..paths import expand


#: Fields no linear ride number depends on: the handling-only ones and an orifice
#: valve's quadratic law (its linearisation is the laminar resistance).  A path
#: may name them (they are range-checked); any other field must be one the
#: model reads.
_NO_RIDE_EFFECT = {"cg_height", "yaw_inertia", "roll_centre_height", "cornering_stiffness",
                   "load_sensitivity", "unsprung_cg_height", "coefficient",
                   "discharge_coefficient", "area"}
_MECH_PATHS = tuple(f"{side}.{f}" for side in ("left", "right")
                    for f in ("unsprung_mass", "tyre_stiffness", "tyre_damping",
                              "spring_stiffness", "damper")) + \
    ("body.mass", "body.roll_inertia", "body.half_spacing", "body.track_width")


def _leaves(node, prefix="", out=None) -> dict:
    """{concrete path: float} of every number of a parsed vehicle file."""
    out = {} if out is None else out
    if isinstance(node, dict):
        for k, v in node.items():
            _leaves(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _leaves(v, f"{prefix}[{i}]", out)
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        out[prefix] = float(node)
    return out


def _field(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def _check_call(speeds, outputs, keys, band_hz, road, rtol):
    """(speeds, outputs, band, road) of an evaluator's call, checked: distinct
    ``outputs`` among ``keys``, a finite band, rtol in [1e-6, 0.05]."""
    from ...ride import check_road, check_speeds
    from ...road import Road
    from ...vehicle import check_band
    speeds = check_speeds(speeds)
    if isinstance(outputs, str) or not hasattr(outputs, "__iter__"):
        raise ParameterError("outputs", outputs, f"must be a sequence of {', '.join(keys)}")
    outputs = tuple(outputs)
    for o in outputs:
        if o not in keys:
            raise ParameterError("outputs", o, f"must be one of {', '.join(keys)}")
    if not outputs or len(set(outputs)) != len(outputs):
        raise ParameterError("outputs", outputs, "must be a non-empty sequence of distinct outputs")
    band = check_band(band_hz, finite="for the batched quadrature")
    road = Road() if road is None else check_road(road)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-6 <= rtol <= 0.05:
        raise ParameterError("rtol", rtol, "must be a number in [1e-6, 0.05]")
    return speeds, outputs, band, road


def _validate(paths, values, data, leaves, bounds=FIELD_BOUNDS):
    """Concrete paths per parameter column, the values array, checks of the call
    (every concrete path a number of the file whose field has ``bounds``)."""
    if isinstance(paths, str) or not hasattr(paths, "__iter__"):
        raise ParameterError("paths", paths, "must be a sequence of dotted paths")
    paths = list(paths)
    try:
        vals = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("values", values,
                             "must be an (n, len(paths)) array of numbers") from None
    if vals.ndim == 1 and len(paths) == 1:
        vals = vals[:, None]
    if vals.ndim != 2 or vals.shape[1] != len(paths):
        raise ParameterError("values", f"<array of shape {vals.shape}>",
                             f"must have shape (n, {len(paths)}): one column per path")
    concrete = []
    for p in paths:
        cps = expand(data, p)
        for cp in cps:
            if cp not in leaves or _field(cp) not in bounds:
                raise ParameterError("parameters.path", p,
                                     f"names {cp}, which is not a parameter of the ride model")
        concrete.append(cps)
    return paths, vals, concrete


def _design_params(leaves: dict, concrete, vals) -> dict:
    """{concrete path: value or (n,) column}: the base file's numbers with each
    parameter column set on every concrete path it names."""
    params = dict(leaves)
    for col, cps in enumerate(concrete):
        for cp in cps:
            params[cp] = vals[:, col].copy()
    return params


def _check_modelled(model, paths, concrete) -> None:
    """A ParameterError for a path the model neither reads nor knows to be
    irrelevant to the ride (a field this evaluator does not know)."""
    read = model.read_paths()
    for p, cps in zip(paths, concrete):
        for cp in cps:
            if cp not in read and _field(cp) not in _NO_RIDE_EFFECT:
                raise ParameterError("parameters.path", p,
                                     f"names {cp}, which the batched evaluator does not model")


def _mark(err: np.ndarray, mask: np.ndarray, reason) -> None:
    """``reason(i)`` into ``err[i]`` for the rows of ``mask`` that have none yet."""
    for i in np.flatnonzero(mask & np.equal(err, None)):
        err[i] = reason(i)


def _mark_range(err, cp: str, x, bounds=FIELD_BOUNDS, allowed: str | None = None) -> None:
    """Rows whose value ``x`` of the concrete path ``cp`` is outside ``bounds``."""
    fld = _field(cp)
    lo, hi = bounds[fld]
    allowed = _range_text(fld, FIELD_UNITS[fld]) if allowed is None else allowed
    x = np.broadcast_to(x, err.shape)
    with np.errstate(invalid="ignore"):
        out = ~((x >= lo) & (x <= hi))
    _mark(err, out, lambda i: str(ParameterError(cp, float(x[i]), allowed)))


def _mark_rod(err, where: str, rod, bore) -> None:
    """Rows whose rod is as wide as its bore (the Cylinder's own check)."""
    rod, bore = np.broadcast_to(rod, err.shape), np.broadcast_to(bore, err.shape)
    _mark(err, rod >= bore, lambda i: str(ParameterError(
        where, float(rod[i]), f"must be smaller than the bore ({float(bore[i])} m)")))


def _mark_precharge(err, where: str, p0, pm) -> None:
    """Rows whose precharge is above the static pressure (the Accumulator's check)."""
    p0, pm = np.broadcast_to(p0, err.shape), np.broadcast_to(pm, err.shape)
    _mark(err, p0 > pm, lambda i: str(ParameterError(
        where, float(p0[i]), f"must be at most the static pressure ({float(pm[i]):g} Pa)")))


def _row_errors(model, vals, concrete, n) -> np.ndarray:
    """One-line reason per invalid row (None where valid), as hisride's own checks word it."""
    err = np.full(n, None, dtype=object)
    for cp in dict.fromkeys(cp for cps in concrete for cp in cps):
        _mark_range(err, cp, model.values[cp])
    for side in ("left", "right"):
        key = f"hydraulics.cylinders.{side}"
        if model.base.hydraulics is None or not ({f"{key}.bore", f"{key}.rod"} & model.varied):
            continue
        _mark_rod(err, f"{key}.rod", model.values[f"{key}.rod"], model.values[f"{key}.bore"])
    for c in model.circuits:                 # a precharge is at most the static pressure
        for op in _all_ops(c.ops):
            if op.kind != "branch" or "p0" not in op.paths:
                continue
            if not ({op.paths["p0"], op.paths["p"]} & model.varied):
                continue
            _mark_precharge(err, op.paths["p0"], model.values[op.paths["p0"]],
                            model.values[op.paths["p"]])
    return err


def _all_ops(ops):
    for op in ops:
        yield op
        yield from _all_ops(op.sub)
