"""The half-car ride table of many designs at once (issue 13, item 1).

:func:`evaluate` takes a base :class:`~hisride.Vehicle`, the sweep's dotted
paths (:mod:`hisride.sweep.paths`, ``[*]`` allowed) and a matrix of values,
one row per design, and returns the RMS of the requested outputs at each
speed plus the static roll and bounce stiffness of every design, with a
per-row error estimate and, for a design that cannot be evaluated, a
one-line reason instead of an exception.

Method
------
The exact frequency-domain model of :mod:`hisride.vehicle` (the transfer
matrices of :mod:`hisride.hydraulics.elements`, the road spectra, coherence
and ISO 2631-1 weightings of :func:`hisride.rms_quadrature`) on a frequency
grid shared by the batch, as numpy arithmetic over (frequencies x designs)
arrays -- no Python loop per design or per frequency:

* **Coordinates.**  In q = [w_s, y, w_a, theta] (w_s, w_a the in- and
  anti-phase wheel motions) the strut forces depend only on the extensions
  e_s = y - w_s and e_a = b theta - w_a, so the suspension (springs, dampers
  and the HIS, K_his = sum W^T [s Z] W) is a 2x2 stiffness K_e(s) in
  (e_s, e_a).  A mirror-symmetric design has K_e diagonal and equal corners:
  two 2x2 solves in closed form (tyre forces and deflections without the
  low-frequency cancellation of 1 - T).  Any other design (asymmetric base,
  or a path that changes one side only) takes the general path: the 4x4
  complex symmetric solve by 2x2 block elimination.  The path is chosen row
  by row.
* **Circuits.**  A circuit's port impedance needs (a, c, d) of its chain
  T = [[a, b], [c, d]] (det T = 1): s Z = (s / c) [[a, 1], [1, d]].  T e0 and,
  unless the chain is a palindrome (then d = a), T e1 are evaluated right to
  left on column vectors; consecutive elements no path varies (valves,
  pipes, branches, the chambers' compressibility) are first multiplied into
  one transfer matrix per frequency; identical circuits (the two of a
  symmetric car under a ``[*]`` path) are computed once.
* **Road.**  The tracks are split into the uncorrelated in-phase and
  anti-phase inputs (one-sided PSDs G (1 +- gamma) / 2,
  :func:`hisride.road.track_psds`): a response PSD is |h_s|^2 G_s + |h_a|^2 G_a,
  and every speed and weighting is a weight vector on the same responses (the
  FRFs do not depend on speed).  Quadrature weights x road x |W|^2 are one
  table per panel; a panel's sums are one small matrix product.
* **Quadrature.**  Gauss-Kronrod 7/15 panels: one linear panel on
  [0, ``_F_LOG``] Hz, then panels of ``_DU`` in ln f (0-20 Hz: 5 panels, 75
  nodes, where a mode's peak has a width ~zeta whatever its frequency).  A
  row's value is its K15 sum, its error estimate the nested sum of
  |K15 - G7| over its panels (conservative: that is G7's error; the reported
  values are typically 10-100 times closer to ``rms_quadrature`` than the
  estimate).  A row whose estimate exceeds ``rtol`` (relative, on the RMS) is
  refined **on its own**: its worst panels (largest shares of the error
  budget first, until the rest fits in half of it) are bisected, every such
  (design, panel) pair of the batch evaluated together, one dense block per
  distinct panel, until the row meets ``rtol`` or gives up (``_MAX_ROUNDS``,
  ``_MAX_PANELS``: then an error row).  Lightly damped designs (roll zeta
  ~ 0.01 inside the usual valve ranges) are resolved, never silently wrong.
  The base grid depends only on the band and the refinement only on the row,
  so a row's result does not depend on the other rows of the batch or on
  ``chunk`` (to rounding).
* **Memory.**  A chunk is ~``_CHUNK_NODES`` (frequency, design) points; its
  temporaries live in a reused workspace (numpy temporaries of this size
  would be mmapped and page-faulted on every operation), so the working set
  stays the same however many designs an evaluate call gets.

Which paths are batched how
---------------------------
Every numeric field of a half-car file is batched (no per-design Python):

* masses, roll inertia, half spacing, tyres, springs, dampers, valve
  resistances (an orifice valve's ``laminar_resistance``: its linearisation),
  accumulator gas volume or precharge, pressure, polytropic index, chamber
  volumes, bore and rod: plain arithmetic per (frequency, design);
* pipe length, the fluid's density and bulk modulus: one complex exponential
  per (frequency, design) and pipe;
* pipe diameter and the fluid's viscosity: the laminar friction factor is no
  longer frequency-only; its square root is read from a cubic-Hermite table
  over ln of the Womersley number (within ~1e-9 of
  :func:`hisride.hydraulics.elements.laminar_factor`): the "pipes vary" cost,
  about twice the time of the other paths;
* ``body.track_width``: the road coherence becomes per design
  (``scipy.special.kve`` per (frequency, design)), the slower reduction;
* fields no linear ride number depends on (the handling-only ``cg_height``,
  ``yaw_inertia``, ``roll_centre_height``, ``cornering_stiffness``,
  ``load_sensitivity``, ``unsprung_cg_height``, and an orifice valve's
  ``coefficient``, ``discharge_coefficient``, ``area``) are range-checked only.

Speed (benchmarks/bench_sweep.py, one core of this 2-vCPU machine, 4 outputs
x 2 speeds, 0-20 Hz): about 60,000 designs/s for ``typical`` with valves,
accumulators, springs and mass varying (about 40,000/s when every design is
asymmetric), about 35,000/s with the pipes' lengths and diameters varying
too; within 4e-4 of ``rms_quadrature`` on the benchmark's sample (goal 1e-2).
A busy sibling vCPU costs up to a third of that.

Layout
------
Imports flow down this list, never up:

* :mod:`.workspace`: the reused (nodes x rows) buffers and the lazy 2x2 algebra;
* :mod:`.friction`: the laminar friction factor as a table;
* :mod:`.fields`: which paths name which model parameters, validation of the
  call and of the rows;
* :mod:`.network`: the circuits' chains, batched transfer matrices, port
  impedances and the struts' stiffness;
* :mod:`.solve`: the mechanics, the batched 2x2 / 4x4 solves and the static
  stiffness (``_Model``);
* :mod:`.weights`: road x weighting x quadrature tables, the per-panel sums;
* :mod:`.quadrature`: the panels, the nested rule and the refinement;
* this module: :func:`evaluate` and the public names
  (:class:`~hisride.sweep.reference.BatchResult` is the result type shared
  with the reference evaluator).
"""

from __future__ import annotations

import numpy as np

from ...errors import ParameterError
from ...params import Vehicle
from ...ride import RMS_KEYS
from ..paths import vehicle_dict
from ..reference import BatchResult
from .fields import _check_call, _check_modelled, _design_params, _leaves, _row_errors, _validate
from .quadrature import _integrate
from .solve import _Model

__all__ = ["BatchResult", "evaluate", "DEFAULT_OUTPUTS"]

DEFAULT_OUTPUTS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left")

# Rows per block of an evaluate call (the refinement keeps per-panel sums of a
# block's unconverged rows; the result does not depend on it).
_BLOCK = 20_000


def evaluate(base, paths, values, speeds=(10.0, 30.0), outputs=DEFAULT_OUTPUTS,
             band_hz=(0.0, 20.0), road=None, rtol=1e-3, chunk=None) -> BatchResult:
    """The ride table (RMS of ``outputs`` at each speed, static stiffness) of many designs.

    Parameters
    ----------
    base : Vehicle
        The half-car every design starts from (symmetric or not).
    paths : sequence of str
        Dotted paths into the vehicle file (:mod:`hisride.sweep.paths`); ``[*]``
        sets every item.  Every numeric field of a half-car file is accepted
        (see the module docstring for how each is batched).
    values : array_like, shape (n, len(paths))
        One row per design; each column's value is set on all expansions of
        its path (a later path overrides an earlier one on a shared field).
    speeds : sequence of float
        [m/s].
    outputs : sequence of str
        Members of :data:`hisride.RMS_KEYS`.
    band_hz : (float, float)
        Finite integration band [Hz].
    road : Road, optional
        Default: the paper's average road, ``hisride.Road()``.
    rtol : float
        Target relative error of every RMS value (estimated by the nested
        rule; rows above it are refined), in [1e-6, 0.05].
    chunk : int, optional
        Designs per chunk of the dense pass (default: about ``_CHUNK_NODES``
        (frequency, design) points a chunk).  The result does not depend on it.

    Returns
    -------
    BatchResult
        Invalid designs (a value outside :data:`hisride.params.FIELD_BOUNDS`,
        rod >= bore) and designs the model cannot evaluate (a singular or
        non-finite response, no convergence) are rows with their ``error``.

    Raises
    ------
    ParameterError
        For a malformed call (unknown path or output, bad shapes, band,
        speeds, road or rtol) -- never for a bad design.

    Examples
    --------
    >>> import numpy as np, hisride
    >>> from hisride.sweep.batch import evaluate
    >>> res = evaluate(hisride.typical(),
    ...                ["hydraulics.circuits[*].elements[2].accumulator.gas_volume"],
    ...                np.array([[4e-4], [8e-4], [1.6e-3]]))
    >>> sorted(res.columns)[:2]
    ['bounce_acc_wk@10', 'bounce_acc_wk@30']
    >>> bool(np.all(res.error_estimate <= 1e-3))
    True
    """
    if not isinstance(base, Vehicle):
        raise ParameterError("base", base, "must be a half-car hisride Vehicle (hisride.typical(), "
                                           "hisride.load_vehicle(path))")
    speeds, outputs, band, road = _check_call(speeds, outputs, RMS_KEYS, band_hz, road, rtol)
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer))
                              or chunk < 1):
        raise ParameterError("chunk", chunk, "must be a positive integer (designs per chunk)")

    data = vehicle_dict(base)
    leaves = _leaves(data)
    paths, vals, concrete = _validate(paths, values, data, leaves)
    n = vals.shape[0]
    params = _design_params(leaves, concrete, vals)
    model = _Model(base, params, n)
    _check_modelled(model, paths, concrete)
    errors = _row_errors(model, vals, concrete, n)
    valid = np.equal(errors, None)

    n_o, n_v = len(outputs), len(speeds)
    columns = {f"{o}@{v:g}": np.full(n, np.nan) for o in outputs for v in speeds}
    estimate = np.full(n, np.nan)
    npanels = np.zeros(n, dtype=int)
    roll_k, bounce_k = np.full(n, np.nan), np.full(n, np.nan)
    rows = np.flatnonzero(valid)
    if rows.size:
        for b0 in range(0, rows.size, 4096):        # small temporaries (no mmap)
            part = rows[b0:b0 + 4096]
            with np.errstate(all="ignore"):
                kb, kr = model.static_stiffness(model.rows(part))
            bounce_k[part] = np.broadcast_to(np.asarray(kb, dtype=float).reshape(-1), part.shape)
            roll_k[part] = np.broadcast_to(np.asarray(kr, dtype=float).reshape(-1), part.shape)
        ms = np.empty((rows.size, n_o, n_v))
        est = np.empty(rows.size)
        why = np.full(rows.size, None, dtype=object)
        for b0 in range(0, rows.size, _BLOCK):      # bounds the refinement's memory
            blk = slice(b0, b0 + _BLOCK)
            ms[blk], est[blk], npanels[rows[blk]], why[blk] = _integrate(
                model, rows[blk], outputs, speeds, band, road, rtol, chunk)
        for oi, o in enumerate(outputs):
            for vi, v in enumerate(speeds):
                columns[f"{o}@{v:g}"][rows] = np.sqrt(np.maximum(ms[:, oi, vi], 0.0))
        estimate[rows] = est
        bad = np.flatnonzero(np.not_equal(why, None))
        errors[rows[bad]] = why[bad]
        failed = np.not_equal(errors, None)
        for col in columns.values():
            col[failed] = np.nan
        bounce_k[~valid] = roll_k[~valid] = np.nan
    columns["roll_stiffness"] = roll_k
    columns["bounce_stiffness"] = bounce_k
    return BatchResult(columns, errors, estimate, npanels)
