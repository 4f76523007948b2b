"""The reference evaluator of a sweep: today's per-design loop.

:func:`evaluate_reference` has the signature and the result type of the
batched evaluator (:func:`hisride.sweep.batch.evaluate`): for each design it
builds the car (:func:`~hisride.sweep.paths.apply` then
:func:`~hisride.sweep.paths.build`), integrates its ride table by
:func:`hisride.rms_quadrature` (a corner-form car by
:func:`hisride.car.ride.car_rms_quadrature`) at each speed, and takes its
static roll and bounce stiffness from :func:`hisride.stiffness`.  It is slow
(tens of designs per second) and simple: what the batched evaluator is
checked against, and what a sweep runs on when that one is missing.

:class:`BatchResult` is defined here, the one result type of both.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import HisrideError, ParameterError
from .paths import apply, build, vehicle_dict

__all__ = ["BatchResult", "evaluate_reference", "STIFFNESS_COLUMNS", "MAX_ERROR_CHARS"]

#: The static-stiffness columns every evaluator gives, and the key of
#: :func:`hisride.stiffness` each reads.
STIFFNESS_COLUMNS = {"roll_stiffness": "roll", "bounce_stiffness": "bounce"}
#: A row's error message is cut to this many characters.
MAX_ERROR_CHARS = 500


@dataclasses.dataclass(frozen=True)
class BatchResult:
    """The ride table of a batch of designs: the result of every evaluator
    (:func:`evaluate_reference`, :func:`hisride.sweep.batch.evaluate`).

    Attributes
    ----------
    columns : dict
        ``{f"{output}@{speed:g}": ndarray (n,), "roll_stiffness": (n,),
        "bounce_stiffness": (n,)}`` [SI: m/s^2, rad/s^2, N, m; N m/rad, N/m]:
        the RMS values, and the static stiffness of :func:`hisride.stiffness`
        (road held, wheels on their tyres, springs plus the HIS's quasi-static
        K_his(0)); the batched evaluator gives 0 where nothing holds the body
        in that direction (D(0) singular, where :func:`hisride.stiffness`
        raises).  NaN on a row that failed.
    error : ndarray of object, shape (n,)
        None where the design was evaluated, else the reason it could not
        be (one line: a parameter out of range, rod >= bore, a singular or
        non-finite response, no convergence of the quadrature).
    error_estimate : ndarray, shape (n,)
        Estimated relative error of the row's values, <= ``rtol`` on every
        successful row (NaN where it failed): the reference's quadrature
        tolerance; the batched evaluator's nested Gauss-Kronrod estimate.
    panels : ndarray of int, shape (n,), optional
        Gauss-Kronrod panels the row's quadrature used (diagnostic; given by
        the batched evaluator): the base grid's count, more where the row was
        refined, 0 for an invalid design.  None (the default) when the
        evaluator does not report it (:func:`evaluate_reference`).
    """

    columns: dict
    error: np.ndarray
    error_estimate: np.ndarray
    panels: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.error.shape[0])

    @property
    def n(self) -> int:
        """Rows (designs)."""
        return len(self)

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the rows that succeeded."""
        return np.array([e is None for e in self.error], dtype=bool)

    @property
    def failed(self) -> int:
        """Rows with an error."""
        return int(sum(e is not None for e in self.error))


def error_text(err: BaseException) -> str:
    """The one-line reason a design failed: hisride's message, or the type and
    message of another arithmetic or value error."""
    text = " ".join(str(err).split())
    if not isinstance(err, HisrideError):
        text = f"{type(err).__name__}: {text}" if text else type(err).__name__
    if len(text) > MAX_ERROR_CHARS:
        text = text[:MAX_ERROR_CHARS - 3] + "..."
    return text or type(err).__name__


def _rms(v, road, speed, band_hz, rtol):
    from ..params import Vehicle
    if isinstance(v, Vehicle):
        from ..ride import rms_quadrature
        return rms_quadrature(v, road, speed, band_hz, rtol=rtol)
    from ..car.ride import car_rms_quadrature
    return car_rms_quadrature(v, road, speed, band_hz, rtol=rtol)


def evaluate_reference(base, paths, values, speeds, outputs, band_hz, road,
                       rtol: float = 1e-3) -> BatchResult:
    """The ride table of the designs ``values``, one design at a time.

    Parameters
    ----------
    base : Vehicle, Car or dict
        The vehicle the designs start from (a dict: its parsed file).
    paths : sequence of str
        Dotted paths (:mod:`hisride.sweep.paths`), one per column of ``values``.
    values : array_like, shape (n, len(paths))
    speeds : sequence of float
        [m/s]
    outputs : sequence of str
        Names of :data:`hisride.RMS_KEYS` (a half-car) or of
        :func:`hisride.car.ride.car_rms_keys` (a corner-form car).
    band_hz : (float, float)
    road : hisride.Road
    rtol : float
        Relative tolerance of each mean square (the quadrature's).

    Returns
    -------
    BatchResult
        A design that cannot be built or evaluated (a rod >= its bore, an
        unstable car, a quadrature that does not converge) has its reason in
        ``error`` and NaN values; it never stops the batch.
    """
    data = base if isinstance(base, dict) else vehicle_dict(base)
    paths = tuple(paths)
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] != len(paths):
        raise ParameterError("values", values.shape, f"must have shape (n, {len(paths)}): "
                             "one column per path")
    n = values.shape[0]
    names = [(o, s, f"{o}@{s:g}") for o in outputs for s in speeds]
    columns = {name: np.full(n, math.nan) for _, _, name in names}
    for col in STIFFNESS_COLUMNS:
        columns[col] = np.full(n, math.nan)
    error = np.full(n, None, dtype=object)
    estimate = np.full(n, math.nan)
    for i, row in enumerate(values):
        try:
            v = build(apply(data, paths, row))
            from ..car.stiffness import stiffness
            k = stiffness(v)
            tables = {s: _rms(v, road, s, band_hz, rtol) for s in speeds}
            got = {name: tables[s][o] for o, s, name in names}
            for col, key in STIFFNESS_COLUMNS.items():
                got[col] = k.get(key, math.nan)
        except (HisrideError, ValueError, ArithmeticError) as err:
            error[i] = error_text(err)
            continue
        for col, x in got.items():
            columns[col][i] = x
        estimate[i] = rtol   # the quadrature met it on every mean square (or raised)
    return BatchResult(columns=columns, error=error, error_estimate=estimate)


#: Designs per task a sweep on this evaluator aims at (a few hundred ms each).
evaluate_reference.chunk_size = 8
