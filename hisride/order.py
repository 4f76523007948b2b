"""The pipe model order that makes the LTI model meet its accuracy bound.

:func:`hisride.lti` builds the rational model of :mod:`hisride.hydraulics.rational`
at an order chosen for the car: :func:`lti_order` returns a per-pipe order
(radial-mode branches, Pi-sections) with which the model is within
:data:`hisride.accuracy.MAG_BOUND` (1 %) and
:data:`hisride.accuracy.PHASE_BOUND_DEG` (1 deg) of the exact model over the
band (default 0-20 Hz), with the normalisation of :mod:`hisride.accuracy`.

How the order is chosen
-----------------------
1. Every pipe starts at the default order (3 branches, 1 Pi-section).  When
   that model meets the bound it is the answer: the canonical car keeps its
   first-wave model (34 states) and numbers.
2. Otherwise the order grows greedily.  Equal pipes (e.g. the mirrored lines
   of a symmetric car) form one group and share an order, so the model keeps
   the car's symmetry.  Each step tries one more branch or one more section
   in one group, and in every group at once (mirrored pipes that share the
   worst entry must improve together), and keeps the step that lowers the
   error excess max(mag / 1 %, phase / 1 deg) most per added state; on a
   plateau, where no step lowers the worst entry, the one that lowers the sum
   of every entry's excess^4 most per state.  Branches act on the friction
   (wide pipes, whose radial modes relax inside the band), sections on the
   compressibility (long lines, stiff circuits with small valve resistances).
   Steps are ranked on every 5th point of the grid; the step taken is
   evaluated on the whole grid.
3. Once within the bound, orders are lowered again, one step per group, as
   long as the bound holds (the greedy path can overshoot in one pipe while
   another does the work): a pipe that matters little may end below the
   default, and no single step down of any group keeps the bound.
4. When every group has reached :data:`AUTO_MAX_BRANCHES` branches and
   :data:`AUTO_MAX_SEGMENTS` sections without meeting the bound,
   :class:`hisride.ModelError` names the car and the worst FRF entry of the
   best model tried: use the exact methods instead.

Each candidate is evaluated in the frequency domain (:func:`rational_frf`:
the rational circuits' volume stiffness,
:func:`hisride.hydraulics.rational.volume_stiffness`, in the car's dynamic
stiffness).  That is the frequency response of the state-space model without
building it: the same numbers as :func:`hisride.accuracy.accuracy` of the
built model to round-off (tested), at a fraction of the cost (about 5 ms per
candidate on 2001 frequencies).  The result, or the failure, is cached per
(vehicle, band): vehicles are frozen and hashable, so repeated ``lti(car)``
calls do not redo the search.

Measured (``benchmarks/bench_order.py``) on random plausible cars, every
parameter of the canonical car scaled by a log-uniform factor in 0.3-3: on
1000 cars the greedy never needed more than 9 branches or 4 sections in any
pipe (uncapped), so the caps are 12 and 6 (a model of at most about 340
states); a car that no order up to them fits, e.g. 30 m lines whose fluid
columns resonate at c / 4L = 11 Hz, is declared in about 0.2 s.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, Accuracy, entry_errors, exact_reference
from .errors import ModelError, ParameterError
from .hydraulics.network import displacement_matrix
from .hydraulics.rational import (DEFAULT_BRANCHES, DEFAULT_SEGMENTS, pipe_paths, state_count,
                                  volume_stiffness)
from .mechanics import DOFS, damping_matrix, mass_matrix, stiffness_matrix
from .params import Vehicle
from .statespace import _check_order
from .vehicle import check_band, check_freqs_hz, outputs_from_frf, road_forcing
from .vehicle import check_vehicle as _check_vehicle

__all__ = ["AUTO_MAX_BRANCHES", "AUTO_MAX_SEGMENTS", "N_FREQ", "AccuracyWarning", "PipeOrder",
           "LtiOrder", "lti_order", "check_order", "rational_frf"]

#: Most radial-mode branches per pipe the automatic order uses.
AUTO_MAX_BRANCHES = 12
#: Most Pi-sections per pipe the automatic order uses.
AUTO_MAX_SEGMENTS = 6
#: Grid points over the band for the check (as :func:`hisride.accuracy.accuracy`).
N_FREQ = 2001
_MECH_STATES = 2 * len(DOFS)
#: Candidate steps are ranked on every 5th point of the grid (401 of 2001).
_SCREEN_STEP = 5


class AccuracyWarning(UserWarning):
    """An LTI model of an explicitly requested order misses the accuracy bound."""


@dataclass(frozen=True)
class PipeOrder:
    """The rational model order of one pipe.

    Attributes
    ----------
    path : str
        The pipe's field path, e.g. ``"hydraulics.circuits[0].elements[1]"``.
    branches : int
        Radial-mode branches (plus the remainder branch).
    segments : int
        Pi-sections.
    """

    path: str
    branches: int
    segments: int


@dataclass(frozen=True)
class LtiOrder:
    """The pipe model order :func:`hisride.lti` chose for a car, and what it achieves.

    Attributes
    ----------
    branches, segments : int
        The highest order over the pipes (every pipe's when :attr:`uniform`).
    pipes : tuple of PipeOrder
        Per pipe, in the order of :func:`hisride.hydraulics.rational.pipe_paths`.
    max_mag : float
        Largest normalised magnitude error of the model over the band [-].
    max_phase_deg : float
        Largest phase error [deg].
    worst : str
        The worst FRF entry, ``"<output>/<input>"``, e.g. ``"roll_acc/xi_l"``.
    n_states : int
        States of the whole car model (8 mechanical + hydraulic).
    band_hz : tuple of float
        The band the order was chosen for [Hz].
    evaluations : int
        Candidate models evaluated to find it.
    """

    branches: int
    segments: int
    pipes: tuple
    max_mag: float
    max_phase_deg: float
    worst: str
    n_states: int
    band_hz: tuple
    evaluations: int = 1

    @property
    def uniform(self) -> bool:
        """True when every pipe has the same order."""
        return all((p.branches, p.segments) == (self.branches, self.segments) for p in self.pipes)

    @property
    def orders(self) -> dict:
        """{pipe path: (branches, segments)}: the ``orders`` argument of
        :func:`hisride.statespace.assemble` and of the rational builders."""
        return {p.path: (p.branches, p.segments) for p in self.pipes}

    def within(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> bool:
        """True when both bounds hold (always, for an order :func:`lti_order` returns)."""
        return self.max_mag <= mag and self.max_phase_deg <= phase_deg


def rational_frf(v: Vehicle, freqs_hz, branches: int = DEFAULT_BRANCHES,
                 segments: int = DEFAULT_SEGMENTS, orders: Mapping | None = None,
                 cache: dict | None = None):
    """T and H of the rational LTI model, from its circuits' volume stiffness.

    D(s) = s^2 M + s C + K + sum_circuits W^T [s Z_rational(s)] W, T = D^-1 F,
    H from T as :func:`hisride.vehicle.outputs_from_frf`: the frequency
    response of :func:`hisride.statespace.assemble` at this order, without a
    state space.

    Parameters
    ----------
    v : Vehicle
        An HIS car.
    freqs_hz : array_like
        Frequencies [Hz].
    branches, segments : int
        Uniform pipe model order.
    orders : mapping, optional
        Per-pipe orders (:attr:`LtiOrder.orders`).
    cache : dict, optional
        Pipe matrices, valid for one ``freqs_hz`` (see
        :func:`hisride.hydraulics.rational.volume_stiffness`).

    Returns
    -------
    t : ndarray of complex, shape (n, 4, 2)
    h : ndarray of complex, shape (n, 6, 2)
    """
    if v.hydraulics is None:
        raise ParameterError("v", v.name, "must be an HIS car (a conventional car is exact)")
    f = check_freqs_hz(freqs_hz)
    s = 2j * np.pi * f
    cache = {} if cache is None else cache
    mech = _mech_stiffness(v, s)
    return _solve(v, s, mech, _kron(v), branches, segments, orders, cache)


def _mech_stiffness(v: Vehicle, s) -> np.ndarray:
    """s^2 M + s C + K, shape (n, 4, 4)."""
    ss = s[:, None, None]
    return (ss ** 2 * mass_matrix(v) + ss * damping_matrix(v) + stiffness_matrix(v)).astype(complex)


def _kron(v: Vehicle) -> list:
    """Per circuit, W (x) W as a (4, 16) map: K_his = sum vec(sZ) @ kron (one matmul)."""
    hyd, b = v.hydraulics, v.body.half_spacing
    return [np.einsum("ia,jb->ijab", w, w).reshape(4, 16).astype(complex)
            for w in (displacement_matrix(c, hyd, b) for c in hyd.circuits)]


def _solve(v: Vehicle, s, mech, kron, branches, segments, orders, cache):
    hyd = v.hydraulics
    d = mech.reshape(s.size, 16).copy()
    for circuit, kr in zip(hyd.circuits, kron):
        kv = volume_stiffness(circuit, hyd, s, branches, segments, orders, cache)
        d += kv.reshape(s.size, 4) @ kr
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        try:
            t = np.linalg.solve(d.reshape(s.size, 4, 4), road_forcing(v, s))
        except np.linalg.LinAlgError:   # singular on the grid: no usable candidate
            t = np.full((s.size, 4, 2), np.nan, dtype=complex)
        return t, outputs_from_frf(v, s, t)


class _Grid:
    """One frequency grid of the check: exact FRFs, floors, mechanics, pipe cache."""

    def __init__(self, v: Vehicle, f, t, h, floor_t, floor_h):
        self.v, self.f, self.t, self.h = v, f, t, h
        self.floor_t, self.floor_h = floor_t, floor_h
        self.s = 2j * np.pi * f
        self.mech = _mech_stiffness(v, self.s)
        self.kron = _kron(v)
        self.cache: dict = {}

    def accuracy(self, band, branches, segments, orders, n_states: int) -> Accuracy:
        t, h = _solve(self.v, self.s, self.mech, self.kron, branches, segments, orders,
                      self.cache)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(h))):
            inf_t, inf_h = np.full((4, 2), np.inf), np.full((6, 2), np.inf)
            return Accuracy(band, n_states, inf_t, inf_t, inf_h, inf_h)
        mag_t, phase_t = entry_errors(t, self.t, self.floor_t)
        mag_h, phase_h = entry_errors(h, self.h, self.floor_h)
        return Accuracy(band, n_states, mag_t, phase_t, mag_h, phase_h)


class _Reference:
    """The exact FRFs of one car on the check grid, and the candidate evaluator.

    ``screen`` evaluates on every :data:`_SCREEN_STEP`-th point of the grid
    (to rank candidate steps); ``accuracy`` on the whole grid (to accept).
    """

    def __init__(self, v: Vehicle, band_hz):
        self.v = v
        f, t, h, floor_t, floor_h = exact_reference(v, band_hz, N_FREQ)
        self.band = (float(f[0]), float(f[-1]))
        self.full = _Grid(v, f, t, h, floor_t, floor_h)
        sub = np.unique(np.r_[np.arange(0, f.size, _SCREEN_STEP), f.size - 1])
        self.coarse = _Grid(v, f[sub], t[sub], h[sub], floor_t, floor_h)
        self.evaluations = 0

    def accuracy(self, branches: int, segments: int, orders: Mapping | None = None,
                 count: bool = True) -> Accuracy:
        """The candidate's errors on the whole grid; ``n_states`` is -1 unless ``count``."""
        self.evaluations += 1
        n = _MECH_STATES + state_count(self.v.hydraulics, branches, segments, orders) \
            if count else -1
        return self.full.accuracy(self.band, branches, segments, orders, n)

    def screen(self, branches: int, segments: int, orders: Mapping | None = None) -> Accuracy:
        """The candidate's errors on the coarse grid (for ranking only)."""
        self.evaluations += 1
        return self.coarse.accuracy(self.band, branches, segments, orders, -1)


def _band(band_hz) -> tuple[float, float]:
    return check_band(band_hz, finite="(the band the model is checked over)")


def check_order(v: Vehicle, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
                band_hz=(0.0, 20.0)) -> Accuracy:
    """Accuracy of the LTI model of ``v`` at a uniform order (cached).

    The numbers of :func:`hisride.accuracy.accuracy` for that model (to
    round-off), evaluated in the frequency domain.

    Parameters
    ----------
    v : Vehicle
        An HIS car.
    branches, segments : int
        Within :data:`hisride.statespace.MAX_BRANCHES` / ``MAX_SEGMENTS``.
    band_hz : (float, float)
        Band [Hz], finite.

    Examples
    --------
    >>> import hisride
    >>> check_order(hisride.typical(), 1, 1).within()     # 5.4 %, 3.1 deg
    False
    """
    v = _check_vehicle(v)
    branches, segments = _check_order(branches, segments)
    if v.hydraulics is None:
        raise ParameterError("v", v.name, "must be an HIS car (a conventional car is exact)")
    return _check_order_cached(v, branches, segments, _band(band_hz))


@functools.lru_cache(maxsize=256)
def _check_order_cached(v: Vehicle, branches: int, segments: int, band: tuple) -> Accuracy:
    return _Reference(v, band).accuracy(branches, segments)


def lti_order(v: Vehicle, band_hz=(0.0, 20.0)) -> LtiOrder | None:
    """The pipe model order :func:`hisride.lti` uses for ``v`` (cached).

    Parameters
    ----------
    v : Vehicle
    band_hz : (float, float)
        Band [Hz] over which the bound must hold, finite.

    Returns
    -------
    LtiOrder or None
        None for a conventional car (its LTI model is exact: no order).

    Raises
    ------
    ModelError
        When no order up to :data:`AUTO_MAX_BRANCHES` branches and
        :data:`AUTO_MAX_SEGMENTS` Pi-sections per pipe meets the bound; the
        message names the car and the worst FRF entry.

    Examples
    --------
    >>> import hisride
    >>> o = lti_order(hisride.typical())
    >>> o.branches, o.segments, o.uniform, o.n_states
    (3, 1, True, 34)
    """
    v = _check_vehicle(v)
    if v.hydraulics is None:
        return None
    result = _lti_order_cached(v, _band(band_hz), AUTO_MAX_BRANCHES, AUTO_MAX_SEGMENTS)
    if isinstance(result, ModelError):
        raise ModelError(str(result))
    return result


@functools.lru_cache(maxsize=512)
def _lti_order_cached(v: Vehicle, band: tuple, max_branches: int, max_segments: int):
    # Keyed on the caps too; a failure is cached as its error (lru_cache
    # does not cache raised ones).
    try:
        return _search(v, band, max_branches, max_segments)
    except ModelError as err:
        return err


def _excess(acc: Accuracy) -> float:
    return acc.excess(MAG_BOUND, PHASE_BOUND_DEG)


def _smooth(acc: Accuracy) -> float:
    """Sum over entries of the 4th power of each entry's excess (rewards any reduction)."""
    e = np.concatenate([(acc.mag_t / MAG_BOUND).ravel(), (acc.mag_h / MAG_BOUND).ravel(),
                        (acc.phase_t / PHASE_BOUND_DEG).ravel(),
                        (acc.phase_h / PHASE_BOUND_DEG).ravel()])
    return float(np.sum(e ** 4))


def _moves(groups: dict, order: dict, max_branches: int, max_segments: int) -> list:
    """Candidate steps [(new order, added states)]: one more branch or section in
    one pipe group, or in every group at once (mirrored pipes that share the
    worst entry must improve together)."""
    moves = []
    every = {"b": (dict(order), 0), "s": (dict(order), 0)}
    for pipe, ps in groups.items():
        nbr, nseg = order[pipe]
        banks = nbr + 1 if pipe.friction == "dissipative" else 1
        steps = []
        if pipe.friction == "dissipative" and nbr < max_branches:
            steps.append(("b", (nbr + 1, nseg), len(ps) * nseg))
        if nseg < max_segments:
            steps.append(("s", (nbr, nseg + 1), len(ps) * (banks + 1)))
        for kind, new, cost in steps:
            trial = dict(order)
            trial[pipe] = new
            moves.append((trial, cost))
            every[kind][0][pipe] = new
            every[kind] = (every[kind][0], every[kind][1] + cost)
    if len(groups) > 1:
        for trial, cost in every.values():
            if cost and sum(1 for p in groups if trial[p] != order[p]) > 1:
                moves.append((trial, cost))
    return moves


def _prune(ref: _Reference, groups: dict, order: dict, acc: Accuracy, per_path):
    """Lower pipe orders while the bound holds: undoes the greedy path's detours.

    Each round screens every one-step decrement (one branch or one section
    less in one pipe group) on the coarse grid and accepts, in order of
    states saved, the first that stays within the bound on the whole grid.
    The coarse grid only ranks and drops hopeless steps (excess > 1.5): its
    sampled peaks set the phase mask lower, so it can read a step that is
    within the bound as up to ~20 % outside.
    """
    while True:
        steps = []
        for pipe, ps in groups.items():
            nbr, nseg = order[pipe]
            banks = nbr + 1 if pipe.friction == "dissipative" else 1
            if pipe.friction == "dissipative" and nbr > 0:
                steps.append(((nbr - 1, nseg), pipe, len(ps) * nseg))
            if nseg > 1:
                steps.append(((nbr, nseg - 1), pipe, len(ps) * (banks + 1)))
        ranked = []
        for new, pipe, saved in steps:
            trial = dict(order)
            trial[pipe] = new
            screened = ref.screen(0, 1, per_path(trial))
            if _excess(screened) <= 1.5:
                ranked.append((-saved, _excess(screened), trial))
        for _, _, trial in sorted(ranked, key=lambda r: r[:2]):
            full = ref.accuracy(0, 1, per_path(trial), count=False)
            if _excess(full) <= 1.0:
                order, acc = trial, full
                break
        else:
            return acc, order


def _search(v: Vehicle, band: tuple, max_branches: int, max_segments: int) -> LtiOrder:
    ref = _Reference(v, band)
    paths = pipe_paths(v.hydraulics)
    groups: dict = {}                      # equal pipes share one order
    for path, pipe in paths:
        groups.setdefault(pipe, []).append(path)
    order = {pipe: (DEFAULT_BRANCHES, DEFAULT_SEGMENTS) for pipe in groups}

    def per_path(order):
        return {path: order[pipe] for pipe, ps in groups.items() for path in ps}

    acc = ref.accuracy(DEFAULT_BRANCHES, DEFAULT_SEGMENTS, per_path(order), count=False)
    best = (acc, dict(order))
    screened = None
    while _excess(acc) > 1.0:
        if screened is None:
            screened = ref.screen(0, 1, per_path(order))
        moves = _moves(groups, order, max_branches, max_segments)
        if not moves:
            break
        tried = [(ref.screen(0, 1, per_path(trial)), trial, cost) for trial, cost in moves]
        now, smooth = _excess(screened), _smooth(screened)
        gains = [((now - _excess(a)) / cost, a, trial) for a, trial, cost in tried
                 if _excess(a) < now]
        if not gains:  # a plateau of the worst entry: rank by all entries' excess
            gains = [((smooth - _smooth(a)) / cost, a, trial) for a, trial, cost in tried]
        _, screened, order = max(gains, key=lambda g: g[0])
        acc = ref.accuracy(0, 1, per_path(order), count=False)
        if _excess(acc) < _excess(best[0]):
            best = (acc, dict(order))
    acc, order = best
    if _excess(acc) <= 1.0 and ref.evaluations > 1:
        acc, order = _prune(ref, groups, order, acc, per_path)
    acc = dataclasses.replace(acc, n_states=_MECH_STATES + state_count(
        v.hydraulics, 0, 1, per_path(order)))
    out, inp, mag, phase = acc.worst()
    if _excess(acc) > 1.0:
        lo, hi = band
        raise ModelError(
            f"no LTI model of vehicle {v.name!r} with branches <= {max_branches} and "
            f"segments <= {max_segments} per pipe meets the accuracy bound "
            f"({MAG_BOUND:.0%}, {PHASE_BOUND_DEG:g} deg) over {lo:g}-{hi:g} Hz: the best "
            f"({acc.n_states} states) is {acc.max_mag:.2%}, {acc.max_phase_deg:.2f} deg off, "
            f"worst at {out}/{inp} ({mag:.2%}, {phase:.2f} deg); use the exact methods "
            "instead (hisride.frf / output_frf with method=\"exact\", rms_table with "
            "method=\"quadrature\", hisride.exact_modes)")
    pipes = tuple(PipeOrder(path, *order[pipe]) for path, pipe in paths)
    return LtiOrder(branches=max((p.branches for p in pipes), default=DEFAULT_BRANCHES),
                    segments=max((p.segments for p in pipes), default=DEFAULT_SEGMENTS),
                    pipes=pipes,
                    max_mag=acc.max_mag, max_phase_deg=acc.max_phase_deg,
                    worst=f"{out}/{inp}", n_states=acc.n_states, band_hz=band,
                    evaluations=ref.evaluations)
