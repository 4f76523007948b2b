"""Where the linear model stops being true: the validity map.

For each ISO 8608 road class and speed, seeded ride records of the nonlinear
model (:func:`hisride.nonlinear.ride_record`) are set against records of the
linear model (the car linearised at rest, every number of the linear tables)
and of the equivalent-linear one (:func:`hisride.nonlinear.equivalent_linear`)
driven over *the same* road realisations.  The error of a linear model on one
output is

    err = mean over seeds of RMS_linear / RMS_nonlinear - 1,

a ratio on a shared road, so most of the realisation's scatter cancels (common
random numbers); the scatter left is reported as the standard error of that
mean.  Beside it, the frequency-domain answers a user reads off the tables
(:func:`hisride.rms_quadrature` of the linear and of the equivalent-linear
car) are compared with the Monte-Carlo mean of the nonlinear RMS, whose own
standard error is given.  A cell whose nonlinear record fails (a gas pressure
below zero, a solver failure) is recorded with its reason, never dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import HisrideError, ParameterError
from ..params import Vehicle
from ..ride import rms_quadrature
from ..road import Road, check_speed
from ..vehicle import check_band, check_vehicle
from .equivalent import equivalent_linear
from .model import linearised
from .record import ride_record

__all__ = ["ValidityMap", "validity_map", "MAP_KEYS"]

#: Outputs of the map (SI): the ride table's headline indices.
MAP_KEYS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left")


@dataclass(frozen=True)
class ValidityMap:
    """Errors of the linear and equivalent-linear models against the nonlinear one.

    Every dict is keyed ``(road class, speed)`` then output name.

    Attributes
    ----------
    car_name : str
    classes : tuple of str
        ISO 8608 classes (rows).
    speeds : tuple of float
        [m/s] (columns).
    seeds : tuple of int
    duration : float
        Record length per seed [s].
    keys : tuple of str
    nonlinear : dict
        Monte-Carlo mean of the nonlinear RMS (SI).
    nonlinear_se : dict
        Its relative standard error (std over seeds / sqrt(n) / mean).
    linear, equivalent : dict
        Same-road errors of the linear and equivalent-linear records (above).
    linear_se, equivalent_se : dict
        Standard errors of those means.
    linear_table, equivalent_table : dict
        Quadrature RMS of the linear / equivalent-linear car over the
        Monte-Carlo mean, minus 1.
    failures : dict
        {(class, speed): reason} of the cells without a result.
    tolerance : float
        The bound :meth:`within` tests (default 0.05).
    """

    car_name: str
    classes: tuple
    speeds: tuple
    seeds: tuple
    duration: float
    keys: tuple
    nonlinear: dict
    nonlinear_se: dict
    linear: dict
    linear_se: dict
    equivalent: dict
    equivalent_se: dict
    linear_table: dict
    equivalent_table: dict
    failures: dict
    tolerance: float = 0.05

    def within(self, model: str = "equivalent") -> dict:
        """{output: [(class, speed), ...]} of the cells where |error| <= tolerance
        for ``model`` "linear" or "equivalent" (same-road errors)."""
        errors = {"linear": self.linear, "equivalent": self.equivalent}
        if model not in errors:
            raise ParameterError("model", model, "must be 'linear' or 'equivalent'")
        return {k: [cell for cell, row in errors[model].items()
                    if math.isfinite(row[k]) and abs(row[k]) <= self.tolerance]
                for k in self.keys}

    def error(self, model: str, key: str) -> np.ndarray:
        """The (classes, speeds) array of ``model``'s same-road error on ``key``
        (NaN in a failed cell)."""
        table = {"linear": self.linear, "equivalent": self.equivalent}[model]
        return np.array([[table.get((c, s), {}).get(key, math.nan) for s in self.speeds]
                         for c in self.classes])

    def as_dict(self) -> dict:
        """JSON form: cells as ``"<class>@<speed>"`` (NaN of a failed cell as None)."""
        def clean(x):
            return None if not math.isfinite(x) else x

        cells = {}
        for c in self.classes:
            for s in self.speeds:
                cell = (c, s)
                key = f"{c}@{s:g}"
                if cell in self.failures:
                    cells[key] = {"failed": self.failures[cell]}
                    continue
                cells[key] = {name: {k: clean(getattr(self, name)[cell][k]) for k in self.keys}
                              for name in ("nonlinear", "nonlinear_se", "linear", "linear_se",
                                           "equivalent", "equivalent_se", "linear_table",
                                           "equivalent_table")}
        return {"car": self.car_name, "classes": list(self.classes),
                "speeds": list(self.speeds), "seeds": list(self.seeds),
                "duration_s": self.duration, "tolerance": self.tolerance,
                "cells": cells,
                "within": {m: {k: [f"{c}@{s:g}" for c, s in v] for k, v in self.within(m).items()}
                           for m in ("linear", "equivalent")}}

    def plot(self):
        """Heat maps of the same-road errors, linear and equivalent-linear, per
        output; returns (fig, axes)."""
        from ..plots_nonlinear import plot_validity_map
        return plot_validity_map(self)


def _ratio_stats(num: list, den: list) -> tuple:
    r = np.array(num) / np.array(den)
    se = float(np.std(r, ddof=1) / math.sqrt(r.size)) if r.size > 1 else math.nan
    return float(r.mean() - 1.0), se


def validity_map(v: Vehicle, classes="ABCDE", speeds=(10.0, 20.0, 30.0), seeds=(1, 2, 3),
                 duration: float = 30.0, fs: float = 1000.0, band_hz=(0.0, 20.0),
                 keys=MAP_KEYS, tolerance: float = 0.05, progress=None) -> ValidityMap:
    """The validity map of ``v`` (module docstring).

    Parameters
    ----------
    v : Vehicle
        A half-car with nonlinear elements (orifices, precharged
        accumulators, stroke-dependent chambers).
    classes : str or sequence of str
        ISO 8608 classes, e.g. ``"ABCDE"``.
    speeds : sequence of float
        [m/s]
    seeds : sequence of int
        One road realisation per seed (the same for the three models).
    duration : float
        Record length [s] per seed.
    fs : float
        Output rate [Hz].
    band_hz : (float, float)
        Road content and RMS band [Hz].
    keys : sequence of str
        Outputs (of :data:`hisride.ride.RMS_KEYS`).
    tolerance : float
        Bound of :meth:`ValidityMap.within`.
    progress : callable, optional
        Called with a line of text after each cell.

    Returns
    -------
    ValidityMap
    """
    from ..ride import RMS_KEYS
    v = check_vehicle(v)
    classes = tuple(classes)
    for c in classes:
        if c not in "ABCDEFGH" or len(c) != 1:
            raise ParameterError("classes", c, "must be ISO 8608 classes A..H")
    speeds = tuple(check_speed(s) for s in speeds)
    seeds = tuple(int(s) for s in seeds)
    if not seeds or any(s < 0 for s in seeds):
        raise ParameterError("seeds", seeds, "must be one or more integers >= 0")
    keys = tuple(keys)
    for k in keys:
        if k not in RMS_KEYS:
            raise ParameterError("keys", k, f"must be among {', '.join(RMS_KEYS)}")
    band = check_band(band_hz, finite="for the road records")
    lin_car = linearised(v)
    out = {name: {} for name in ("nonlinear", "nonlinear_se", "linear", "linear_se",
                                 "equivalent", "equivalent_se", "linear_table",
                                 "equivalent_table")}
    failures = {}
    for c in classes:
        road = Road.iso8608(c)
        for s in speeds:
            cell = (c, s)
            try:
                eq = equivalent_linear(v, road, s, band)
                eq_car = linearised(eq.car)
                recs = {"nonlinear": [], "linear": [], "equivalent": []}
                for seed in seeds:
                    for name, car, model in (("nonlinear", v, "nonlinear"),
                                             ("linear", lin_car, "linear"),
                                             ("equivalent", eq_car, "linear")):
                        rec = ride_record(car, road, s, duration, np.random.default_rng(seed),
                                          model=model, fs=fs, band_hz=band)
                        recs[name].append(rec.rms())
                lin_q = rms_quadrature(lin_car, road, s, band)
                eq_q = rms_quadrature(eq_car, road, s, band)
            except (HisrideError, ArithmeticError) as err:
                failures[cell] = f"{type(err).__name__}: {err}"
                if progress is not None:
                    progress(f"class {c} at {s:g} m/s: failed ({failures[cell]})")
                continue
            for name in out:
                out[name][cell] = {}
            for k in keys:
                nl = [r[k] for r in recs["nonlinear"]]
                mean = float(np.mean(nl))
                out["nonlinear"][cell][k] = mean
                out["nonlinear_se"][cell][k] = (float(np.std(nl, ddof=1) / math.sqrt(len(nl))
                                                      / mean) if len(nl) > 1 else math.nan)
                for name in ("linear", "equivalent"):
                    err, se = _ratio_stats([r[k] for r in recs[name]], nl)
                    out[name][cell][k], out[f"{name}_se"][cell][k] = err, se
                out["linear_table"][cell][k] = lin_q[k] / mean - 1.0
                out["equivalent_table"][cell][k] = eq_q[k] / mean - 1.0
            if progress is not None:
                progress(f"class {c} at {s:g} m/s: linear error "
                         + ", ".join(f"{k} {out['linear'][cell][k]:+.1%}" for k in keys[:2])
                         + "; equivalent-linear "
                         + ", ".join(f"{k} {out['equivalent'][cell][k]:+.1%}" for k in keys[:2]))
    return ValidityMap(v.name, classes, speeds, seeds, float(duration), keys, **out,
                       failures=failures, tolerance=float(tolerance))
