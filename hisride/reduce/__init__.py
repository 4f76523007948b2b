"""A small, well-conditioned ride-band model of the LTI car, for design.

Rooms: :mod:`.construct` (steps 1 and 2 below: the fast modes residualised,
the balanced realisation and its singular perturbation approximations),
:mod:`.judge` (step 3: the reference FRFs, the batched screen and the judge)
and here the search and the public API.

:func:`hisride.lti` is accurate but stiff: on the canonical car 34 states,
real poles down to -1.07e5 rad/s (the chamber compressibility behind the
valves), cond(A) ~ 1.4e7, and fluid-column modes at 220-250 Hz.  A model
for controller synthesis and sampled-data work needs neither the stiff
poles nor most of the states.  :func:`reduce` builds one in three steps,
each of which keeps the static gain G(0) = D - C A^-1 B exactly.

1. **Fast modes residualised.**  The ordered real Schur form
   A = U [[A_s, A_sf], [0, A_f]] U^T puts the poles with
   |lambda| <= omega_max first, where::

       omega_max = fast_factor * 2 pi f_hi      [rad/s]

   (f_hi the upper band edge; ``fast_factor`` 20 by default, 2513 rad/s =
   400 Hz on 0-20 Hz).  The Sylvester equation A_s X - X A_f = -A_sf
   decouples the two invariant subspaces exactly; the slow part keeps its
   dynamics and the fast part x_f' = A_f x_f + B_f u is replaced by its
   steady state (singular perturbation on the modal fast subspace)::

       G_1(s) = C_s (sI - A_s)^-1 B_s + D - C_f A_f^-1 B_f

   so G_1(0) = G(0), and the error is O(|s| / |lambda_f|): below 0.01 % of
   the response over the band on the canonical car, whose fast poles are
   200x and more above 20 Hz.  The limit is not lower because the rational
   model's fluid-column modes (220-250 Hz, 11-12.5x the 20 Hz edge) carry a
   quasi-static share of about (omega / omega_fluid)^2 ~ 1 % of the
   response at 20 Hz: residualising them costs 1.3 % / 2.5 deg there.  They
   are left to step 2.

2. **Balanced truncation with DC matching.**  Inputs and outputs are
   scaled (each input so that its largest response over the band is 1,
   then each output likewise), the controllability and observability
   Gramians of the slow part, A P + P A^T + B B^T = 0 and
   A^T Q + Q A + C^T C = 0, are factored (P = R R^T, Q = L L^T), and the
   square-root method, L^T R = U Sigma V^T, T = R V Sigma^-1/2,
   W = L U Sigma^-1/2, gives the balanced realisation (W^T A T, W^T B, C T)
   with Hankel singular values sigma_i.  An order-r model is its singular
   perturbation approximation (``control.balred(..., method="matchdc")``
   without slycot's per-order cost)::

       A_r = A_11 - A_12 A_22^-1 A_21,   B_r = B_1 - A_12 A_22^-1 B_2,
       C_r = C_1 - C_2 A_22^-1 A_21,     D_r = D_1 - C_2 A_22^-1 B_2,

   stable, exact at s = 0, and within 2 sum_{i>r} sigma_i of the scaled
   slow model in H-infinity norm.  Any pole the approximation leaves above
   omega_max is residualised as in step 1 (so no pole of the result is
   faster than omega_max).

3. **Smallest order within the bound.**  r = 1, 2, ... is tried until the
   model is within :data:`hisride.accuracy.MAG_BOUND` (1 %) and
   :data:`hisride.accuracy.PHASE_BOUND_DEG` (1 deg) over the band, with the
   normalisation of :mod:`hisride.accuracy`, and rolls off above the band
   (:data:`ROLLOFF_FACTOR`, below).  With a vehicle the reference is the
   *exact* model (T and H, as :func:`hisride.accuracy.accuracy`); without
   one it is the full system itself (every output, every input).

Roll-off criterion: over f_hi .. :data:`ROLLOFF_SPAN` f_hi (20-100 Hz on
0-20 Hz) every entry of T and H satisfies::

    max |G_red| <= ROLLOFF_FACTOR * max |G_ref| + MAG_BOUND * N

(maxima over that span, N the entry's normaliser over the band): no
resonance or plateau above the band that the reference has not.

Measured on the canonical car (``benchmarks/bench_reduce.py``): 34 states
-> 28 after step 1 -> 17, 0.58 % / 0.69 deg against the exact model (the
full model: 0.72 % / 0.64 deg), cond(A) 1.4e7 -> 246; orders 14-16 miss
the phase bound by 5-20 %.  A conventional car (no hydraulics: 8 states, no fast pole, exact)
is returned unchanged.

The search is most of the time (the construction is ~2 ms): the orders are
screened six at a time on one batched eigen-decomposition (padded, the rate
inputs folded into the height form, fast modes as their static gains;
tested equal to each candidate judged alone), and only an order that passes
the screen is split, judged on every fourth point, then on the whole grid.
18 ms for the canonical car's whole search (goal 20 ms; 43 ms order by order).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from ..accuracy import MAG_BOUND, PHASE_BOUND_DEG
from ..errors import ModelError, ParameterError
from ..params import Vehicle
from ..vehicle import check_band
from .construct import _balance, _scales, fast_split
from .judge import _SCREEN_SLACK, ROLLOFF_FACTOR, ROLLOFF_SPAN, _excess, _Reference, _screened

__all__ = ["FAST_FACTOR", "ROLLOFF_FACTOR", "ROLLOFF_SPAN", "Reduction", "reduce", "reduction",
           "reduce_for", "fast_split"]

#: Default fast-pole limit, in multiples of the upper band edge [rad/s per rad/s].
FAST_FACTOR = 20.0


@dataclass(frozen=True)
class Reduction:
    """A reduced ride-band model and what it achieves.

    Attributes
    ----------
    sys : control.StateSpace
        The reduced system: the full system's inputs and outputs (labels
        kept), states ``red_0`` ... ``red_<n-1>``.
    n_full : int
        States of the full system.
    n_slow : int
        States left after the fast modes are residualised (step 1).
    n_states : int
        States of the reduced system.
    fast_limit_rad_s : float
        omega_max [rad/s]: no pole of :attr:`sys` is faster.
    hsv : ndarray
        Hankel singular values of the scaled slow model (step 2) [-].
    max_mag, max_phase_deg : float
        Errors against the reference over the band [-], [deg].
    worst : str
        The worst entry, ``"<output>/<input>"``.
    rolloff : float
        Worst above-band ratio of the roll-off criterion (<= 1 passes) [-].
    reference : str
        ``"exact"`` (against the exact model of a vehicle) or ``"full"``.
    cond_full, cond_reduced : float
        2-norm condition numbers of A before and after [-].
    band_hz : tuple of float
    """

    sys: control.StateSpace
    n_full: int
    n_slow: int
    n_states: int
    fast_limit_rad_s: float
    hsv: np.ndarray
    max_mag: float
    max_phase_deg: float
    worst: str
    rolloff: float
    reference: str
    cond_full: float
    cond_reduced: float
    band_hz: tuple

    def within(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> bool:
        """True when both bounds hold and the model rolls off (always, for a
        reduction :func:`reduction` returns)."""
        return self.max_mag <= mag and self.max_phase_deg <= phase_deg and self.rolloff <= 1.0


# --------------------------------------------------------------- arguments

def _check_sys(sys) -> tuple:
    if not isinstance(sys, control.StateSpace):
        raise ParameterError("sys", sys, "must be a control.StateSpace (e.g. hisride.lti(car))")
    if not control.isctime(sys, strict=True):
        raise ParameterError("sys.dt", sys.dt, "must be 0 (a continuous-time system; "
                             "discretise the reduced model afterwards)")
    mats = tuple(np.array(x, dtype=float) for x in (sys.A, sys.B, sys.C, sys.D))
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise ParameterError("sys", sys.name, "must have finite A, B, C, D")
    return mats


def _check_factor(value, name: str, low: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not np.isfinite(value) or value <= low:
        raise ParameterError(name, value, f"must be a finite number > {low:g}")
    return float(value)


def _band(band_hz) -> tuple[float, float]:
    return check_band(band_hz, finite="(the band the reduced model is accurate over)")


def _cond(a) -> float:
    return float(np.linalg.cond(a)) if a.size else 1.0


# ----------------------------------------------------------------- public

def reduction(sys: control.StateSpace, v: Vehicle | None = None, band_hz=(0.0, 20.0),
              fast_factor: float = FAST_FACTOR, n_freq: int = 2001,
              mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG,
              name: str | None = None) -> Reduction:
    """Reduce ``sys`` to the smallest ride-band model within the bound (module docstring).

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time, stable, e.g. ``hisride.lti(car)``.
    v : Vehicle, optional
        The car ``sys`` models.  Given: the bound is checked against the
        exact model of ``v`` (T and H as :func:`hisride.accuracy.accuracy`;
        ``sys`` must carry :data:`hisride.statespace.ROAD_INPUTS` and the DOF
        and :data:`hisride.vehicle.OUTPUTS` outputs), and a car without
        hydraulics is returned unchanged.  None: checked against ``sys``
        itself, every output and input.
    band_hz : (float, float)
        Band [Hz], 0 <= low < high, finite.
    fast_factor : float
        omega_max = fast_factor * 2 pi band_hz[1] [rad/s], > 1: poles beyond
        are residualised and none of the result is faster.
    n_freq : int
        Points of the uniform comparison grid over the band, >= 2.
    mag, phase_deg : float
        The bound [-], [deg] (default 1 %, 1 deg).
    name : str, optional
        System name of the result (default ``sys.name``).

    Returns
    -------
    Reduction

    Raises
    ------
    ParameterError
        Bad arguments (not a continuous StateSpace, non-finite matrices, a
        band or factor out of range, signals missing for the exact check).
    ModelError
        If ``sys`` is not stable, or no order meets the bound (the message
        names the best order and its error).

    Examples
    --------
    >>> import hisride
    >>> car = hisride.typical()
    >>> red = reduction(hisride.lti(car), car)
    >>> red.n_full, red.n_states, red.within()
    (34, 17, True)
    """
    a, b, c, d = _check_sys(sys)
    lo, hi = _band(band_hz)
    if hi <= 0:
        raise ParameterError("band_hz", band_hz, "must have a high edge > 0 [Hz]")
    fast_factor = _check_factor(fast_factor, "fast_factor", 1.0)
    mag = _check_factor(mag, "mag", 0.0)
    phase_deg = _check_factor(phase_deg, "phase_deg", 0.0)
    if isinstance(n_freq, bool) or not isinstance(n_freq, (int, np.integer)) or n_freq < 2:
        raise ParameterError("n_freq", n_freq, "must be an integer >= 2")
    if v is not None and not isinstance(v, Vehicle):
        raise ParameterError("v", v, "must be a hisride Vehicle or None")
    if name is not None and (not isinstance(name, str) or not name):
        raise ParameterError("name", name, "must be a non-empty str (the system name)")
    name = sys.name if name is None else name
    limit = fast_factor * 2 * np.pi * hi
    lam = np.linalg.eigvals(a) if a.size else np.zeros(0)
    if np.any(lam.real >= 0):
        raise ModelError(f"system {sys.name!r} is not stable (largest real part of a pole "
                         f"{lam.real.max():.4g} rad/s): only a stable system can be reduced")
    ref = _Reference(v, (sys.input_labels, sys.output_labels), (a, b, c, d), (lo, hi),
                     int(n_freq))
    cond_full = _cond(a)
    if v is not None and v.hydraulics is None:
        m_, p_, r_ = ref.judge(a, b, c, d)
        return _result(sys.copy(name=name) if name != sys.name else sys, a, b, c, d,
                       ref, m_, p_, r_, a.shape[0], a.shape[0], limit, np.zeros(0),
                       cond_full, (lo, hi), keep=True)
    a1, b1, c1, d1, _ = fast_split(a, b, c, d, limit)
    u_scale, y_scale = _scales(a1, b1, c1, d1, (lo, hi))
    weightings = [y_scale]
    if v is not None:   # a second try: the checked outputs (T, H) weigh 10x the others
        others = np.ones(y_scale.size, dtype=bool)
        others[ref.rows] = False
        weightings.append(np.where(others, 0.1 * y_scale, y_scale))
    best = None
    skipped = []          # candidates the strict screen failed: judged only if none passes

    def consider(best, score, r, cand, errs, hsv):
        if best is None or (score <= 1.0 and (best[0] > 1.0 or r < best[1])) \
                or (best[0] > 1.0 and score < best[0]):
            return (score, r, cand, errs, hsv)
        return best

    for weights in weightings:
        ab, bb, cb, hsv = _balance(a1, b1, c1, u_scale, weights)
        top = ab.shape[0] if best is None or best[0] > 1.0 else best[1] - 1
        for r, cand, coarse in _screened(ref, ab, bb, cb, d1, top, limit, mag, phase_deg):
            if coarse == np.inf or (coarse > _SCREEN_SLACK and r < ab.shape[0]):
                continue                                        # unstable, or far outside
            if coarse > 1.0:     # outside on a subset: outside on the grid
                skipped.append((r, cand, hsv))
                continue
            cand = fast_split(*cand, limit)[:4]
            if _excess(*ref.judge(*cand, medium=True), mag, phase_deg) > 1.0:
                skipped.append((r, cand, hsv))
                continue
            errs = ref.judge(*cand)
            score = _excess(*errs, mag, phase_deg)
            best = consider(best, score, r, cand, errs, hsv)
            if score <= 1.0:
                break
    if best is None or best[0] > 1.0:
        for r, cand, hsv_r in skipped:        # none passed: the best of all, as judged fully
            cand = fast_split(*cand, limit)[:4]
            errs = ref.judge(*cand)
            best = consider(best, _excess(*errs, mag, phase_deg), r, cand, errs, hsv_r)
    if best is None:
        raise ModelError(f"no stable reduced model of {sys.name!r} was found")
    score, r, cand, errs, hsv = best
    if score > 1.0:
        out, inp, m_, p_ = _worst(ref, *errs, mag, phase_deg)
        raise ModelError(
            f"no reduced model of {sys.name!r} (from {a.shape[0]} states, poles beyond "
            f"{limit:.4g} rad/s residualised) meets {mag:.2%}, {phase_deg:g} deg over "
            f"{lo:g}-{hi:g} Hz against the {'exact' if v is not None else 'full'} model with "
            f"roll-off above it: the best ({cand[0].shape[0]} states) is "
            f"{np.max(errs[0]):.2%}, {np.max(errs[1]):.2f} deg, roll-off ratio "
            f"{np.max(errs[2]):.3g}, worst at {out}/{inp} ({m_:.2%}, {p_:.2f} deg); use the "
            "full model, or a higher fast_factor")
    ar, br, cr, dr = cand
    n = ar.shape[0]
    red = control.ss(ar, br, cr, dr, inputs=list(sys.input_labels),
                     outputs=list(sys.output_labels), states=[f"red_{i}" for i in range(n)],
                     name=name)
    return _result(red, *cand, ref, *errs, a.shape[0], a1.shape[0], limit, hsv, cond_full,
                   (lo, hi))


def _worst(ref, mag, phase, roll, bound_mag, bound_phase):
    score = np.maximum(np.maximum(mag / bound_mag, phase / bound_phase), roll).ravel()
    k = int(np.argmax(score))
    out, inp = ref.names[k]
    return out, inp, float(mag.ravel()[k]), float(phase.ravel()[k])


def _result(red, a, b, c, d, ref, mag, phase, roll, n_full, n_slow, limit, hsv, cond_full,
            band, keep=False) -> Reduction:
    out, inp, _, _ = _worst(ref, mag, phase, roll, MAG_BOUND, PHASE_BOUND_DEG)
    return Reduction(sys=red, n_full=n_full, n_slow=n_slow, n_states=a.shape[0],
                     fast_limit_rad_s=float(limit), hsv=np.asarray(hsv),
                     max_mag=float(np.max(mag)), max_phase_deg=float(np.max(phase)),
                     worst=f"{out}/{inp}", rolloff=float(np.max(roll)),
                     reference="exact" if ref.v is not None else "full",
                     cond_full=cond_full, cond_reduced=cond_full if keep else _cond(a),
                     band_hz=tuple(float(x) for x in band))


def reduce(sys: control.StateSpace, v: Vehicle | None = None, band_hz=(0.0, 20.0),
           fast_factor: float = FAST_FACTOR, n_freq: int = 2001,
           mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG,
           name: str | None = None) -> control.StateSpace:
    """The reduced system of :func:`reduction` (same arguments and errors).

    Returns
    -------
    control.StateSpace
        Inputs and outputs of ``sys`` (labels kept), states ``red_<i>``; no
        pole faster than ``fast_factor`` x 2 pi ``band_hz[1]`` rad/s; the
        static gain of ``sys``.

    Examples
    --------
    >>> import hisride, control
    >>> car = hisride.typical()
    >>> red = reduce(hisride.lti(car), car)
    >>> red.nstates, red.input_labels == hisride.lti(car).input_labels
    (17, True)
    """
    return reduction(sys, v, band_hz, fast_factor, n_freq, mag, phase_deg, name).sys


def reduce_for(v: Vehicle, sys: control.StateSpace | None = None, band_hz=(0.0, 20.0),
               name: str | None = None, **kwargs) -> control.StateSpace:
    """The ride-band model of a car: :func:`reduce` checked against its exact model.

    The hook of ``hisride.lti(car, reduce=True)``.

    Parameters
    ----------
    v : Vehicle
    sys : control.StateSpace, optional
        The full model (default ``hisride.lti(v, band_hz=band_hz)``).
    band_hz : (float, float)
        Band [Hz].
    name : str, optional
        System name (default ``sys.name``).
    **kwargs
        ``fast_factor``, ``n_freq``, ``mag``, ``phase_deg`` of :func:`reduction`.
    """
    if not isinstance(v, Vehicle):
        raise ParameterError("v", v, "must be a hisride Vehicle (e.g. hisride.typical())")
    if sys is None:
        from ..statespace import lti
        sys = lti(v, band_hz=band_hz)
    return reduction(sys, v, band_hz, name=name, **kwargs).sys
