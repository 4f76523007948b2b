"""Time-domain simulation of :class:`~hisride.nonlinear.NonlinearModel`.

The chamber poles reach 1e5 rad/s, far above any road content, so an
explicit method would be limited by them: both paths are implicit.

* ``method="fast"`` (default): the compiled model and the fixed-step,
  L-stable SDIRK integrator of :mod:`hisride.nonlinear.fast` (numba), with
  the road input sampled beforehand on the step grid; a step boundary on
  every breakpoint of the input (a bump's start and end, where the road rate
  jumps), the input's left limit used at the step ending there.
* ``method="Radau"`` or ``"BDF"``: ``scipy.integrate.solve_ivp`` with error
  control and the model's analytic Jacobian, stopping at every breakpoint;
  the reference, some 1e3 times slower.

A lateral model (``NonlinearModel(v, lateral=True)``) takes a fifth input,
the lateral acceleration a_y [m/s^2]: ``simulate(model, road, duration,
lateral=LateralStep(0.3 * GRAVITY))`` samples it like the road (its
breakpoints are step boundaries, or ``solve_ivp`` stops, as the road's;
``road=None`` is a flat road).  Without ``lateral`` a lateral model sees
a_y = 0.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import ModelError, ParameterError
from .fast import DEFAULT_STEP
from .inputs import LateralInput, RoadInput, _WithLateral
from .model import NonlinearModel

__all__ = ["simulate", "NonlinearResult"]


@dataclass
class NonlinearResult:
    """A simulated record.

    Attributes
    ----------
    t : ndarray (n,)
    x : ndarray (nstates, n)
        States (units of :attr:`NonlinearModel.state_labels`).
    u : ndarray (ninputs, n)
        Input [m, m, m/s, m/s]: the road, then a_y [m/s^2] for a lateral
        model (:attr:`NonlinearModel.input_labels`).
    outputs : dict of ndarray (n,)
        The mechanical outputs (:attr:`NonlinearModel.mech_outputs`:
        :data:`hisride.mechanics.MECH_OUTPUTS`, and ``load_transfer_axle`` [N]
        for a lateral model).
    work_in, dissipated, stored : ndarray (n,) or None
        With ``energy=True``: the work of the inputs since t[0] (the road's on
        the tyres, and a_y's inertial load's on a lateral model:
        :meth:`NonlinearModel.power`), the energy dissipated since t[0], and
        the stored energy [J].
    elapsed_s : float
        Wall time of the simulation [s] (input sampling, integration, outputs
        and energy; the fast path's one-off numba compilation excluded, see
        ``info["compile_s"]``).
    nfev, njev : int
        Right-hand side and Jacobian evaluations.
    info : dict
        ``method``, ``integrate_s`` (the integration's share of
        ``elapsed_s``); the fast path also ``step_s``, ``substeps``,
        ``steps``, ``newton_iterations``, ``inversions`` (of I - gamma h J),
        ``max_stage_iterations``, ``compile_s``.
    """
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    outputs: dict
    work_in: np.ndarray | None = None
    dissipated: np.ndarray | None = None
    stored: np.ndarray | None = None
    elapsed_s: float = 0.0
    nfev: int = 0
    njev: int = 0
    info: dict = field(default_factory=dict)

    @property
    def realtime_factor(self) -> float:
        """Simulated time over wall time, (t[-1] - t[0]) / elapsed_s (> 1: faster
        than real time)."""
        span = float(self.t[-1] - self.t[0]) if self.t.size else 0.0
        return span / self.elapsed_s if self.elapsed_s > 0 else math.inf

    def energy_residual(self) -> float:
        """|W_in - W_diss - (E(t_end) - E(t_0))| / max(|W_in|, tiny)."""
        if self.work_in is None:
            raise ParameterError("energy", None, "simulate with energy=True")
        gap = self.work_in[-1] - self.dissipated[-1] - (self.stored[-1] - self.stored[0])
        return abs(gap) / max(abs(self.work_in[-1]), 1e-300)


def simulate(model: NonlinearModel, road: RoadInput | None, duration: float,
             fs: float = 1000.0, x0=None, method: str = "fast", rtol: float | None = None,
             atol: float | None = None, energy: bool = False, outputs: bool = True,
             max_step: float | None = None,
             lateral: LateralInput | None = None) -> NonlinearResult:
    """Integrate ``model`` under ``road`` over [0, duration], output at ``fs``.

    Parameters
    ----------
    model : NonlinearModel
    road : RoadInput or None
        The road; None a flat one (a lateral model only).
    duration : float
        [s], > 0.
    fs : float
        Output rate [Hz].
    x0 : array_like, optional
        Initial state (default the static equilibrium, 0).
    method : {"fast", "Radau", "BDF"}
        ``"fast"`` (default): the compiled fixed-step SDIRK integrator
        (:mod:`hisride.nonlinear.fast`; order 2, L-stable; its notes give
        the accuracy of the default step) with internal step h = 1 / (fs m),
        m the smallest integer with h <= ``max_step``.
        ``"Radau"``, ``"BDF"``: ``solve_ivp`` with error control and the
        analytic Jacobian (the reference).
    rtol, atol : float, optional
        ``solve_ivp``: its tolerances (default 1e-6, 1e-9).  ``"fast"``
        (default 1e-5, 1e-8): the Newton iteration stops when its estimated
        error is below ``atol + rtol |x|`` (RMS over the states), which at
        the defaults leaves each state within ~1e-4 of its largest value
        from the exact solution of the same steps; ``rtol`` also sets the
        default step (``max_step``).  ``atol`` applies to every state in its
        units (m, m/s, MPa, 1e-4 m^3/s).
    energy : bool
        Also integrate the road's work and the dissipation (two quadrature
        states, with the integrator's own weights on the fast path) and
        evaluate the stored energy at every sample.
    outputs : bool
        Evaluate the mechanical outputs at every sample (default True).
    max_step : float, optional
        Longest step [s].  ``"fast"``: the internal step is the longest that
        divides the output step and is <= ``max_step``; by default 1 ms at
        the default rtol, shortened as sqrt(rtol / 1e-5) for a smaller rtol
        (the method is of order 2; the module notes of
        :mod:`hisride.nonlinear.fast` give the accuracy).  ``solve_ivp``:
        unbounded by default.
    lateral : LateralInput, optional
        The lateral acceleration a_y(t) [m/s^2] of a lateral model
        (``NonlinearModel(v, lateral=True)``), e.g. :class:`LateralStep`;
        default a_y = 0.  Its breakpoints join the road's.

    Raises
    ------
    ModelError
        When the integration fails (the time is named): on the fast path a
        Newton iteration that does not converge even with a Jacobian at every
        iterate, or a state outside the model (a gas pressure at vacuum, a
        chamber volume exhausted by the stroke).
    """
    if not isinstance(model, NonlinearModel):
        raise ParameterError("model", model, "must be a hisride.nonlinear.NonlinearModel")
    if model.ninputs == 4:
        if lateral is not None:
            raise ParameterError("lateral", lateral, "needs a lateral model, "
                                 "NonlinearModel(v, lateral=True)")
        if not isinstance(road, RoadInput):
            raise ParameterError("road", road, "must be a hisride.nonlinear.RoadInput")
    else:
        if road is not None and not isinstance(road, RoadInput):
            raise ParameterError("road", road, "must be a hisride.nonlinear.RoadInput or None "
                                 "(a flat road)")
        if lateral is not None and not isinstance(lateral, LateralInput):
            raise ParameterError("lateral", lateral, "must be a hisride.nonlinear.LateralInput "
                                 "(e.g. LateralStep) or None")
        road = _WithLateral(road, lateral)
    if method not in ("fast", "Radau", "BDF"):
        raise ParameterError("method", method, "must be 'fast', 'Radau' or 'BDF' (implicit)")
    for name, value in (("duration", duration), ("fs", fs)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not np.isfinite(value) or value <= 0:
            raise ParameterError(name, value, "must be a finite number > 0")
    if max_step is not None and (isinstance(max_step, bool) or
                                 not isinstance(max_step, (int, float)) or
                                 np.isnan(max_step) or max_step <= 0):
        raise ParameterError("max_step", max_step, "must be a number > 0 [s] (or None)")
    n = model.nstates
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (n,):
        raise ParameterError("x0", x0.shape, f"must have {n} states")
    t_out = np.arange(int(round(duration * fs)) + 1) / fs
    t_out = t_out[t_out <= duration + 1e-12]
    for name, value in (("rtol", rtol), ("atol", atol)):
        if value is not None and (isinstance(value, bool) or
                                  not isinstance(value, (int, float)) or
                                  not np.isfinite(value) or value <= 0):
            raise ParameterError(name, value, "must be a finite number > 0 (or None)")
    if method == "fast":
        rtol = _FAST_RTOL if rtol is None else float(rtol)
        if max_step is None:
            # the order-2 method's error scales as h^2: the step for this rtol
            step = min(DEFAULT_STEP * math.sqrt(rtol / _FAST_RTOL), DEFAULT_STEP)
        else:
            step = float(max_step)
        return _simulate_fast(model, road, fs, t_out, x0, rtol,
                              _FAST_ATOL if atol is None else float(atol), energy, outputs, step)
    return _simulate_ivp(model, road, duration, t_out, x0, method,
                         1e-6 if rtol is None else rtol, 1e-9 if atol is None else atol,
                         energy, outputs, np.inf if max_step is None else float(max_step))


# The fast path's default tolerances (the Newton iteration's; rtol also sets the step).
_FAST_RTOL, _FAST_ATOL = 1e-5, 1e-8
# The offset [in steps] at which the left limit of the input is sampled at a
# breakpoint: the rate's error there is O(1e-7 h) instead of the O(1) jump.
_LEFT = 1e-7
_WARM = set()


def _step_grid(t_out, fs, max_step, breakpoints):
    """Step boundaries tg, steps hs (equal ones bit-equal), output row of each
    boundary (-1: none) and which boundaries are breakpoints."""
    m = max(1, math.ceil(1.0 / (fs * max_step) - 1e-9))
    h = 1.0 / (fs * m)
    nseg = t_out.size - 1
    tg = np.arange(nseg * m + 1) * h
    tg[::m] = t_out
    hs = np.full(nseg * m, h)
    out_at = np.full(tg.size, -1, dtype=np.int64)
    out_at[::m] = np.arange(t_out.size)
    brk = np.zeros(tg.size, dtype=bool)
    for b in sorted(breakpoints):
        if not tg[0] < b < tg[-1]:
            continue
        i = int(np.searchsorted(tg, b))
        near = i if abs(tg[i] - b) <= abs(tg[i - 1] - b) else i - 1
        if abs(tg[near] - b) <= 1e-9 * h:
            brk[near] = True
            continue
        # split the step (tg[i-1], tg[i]) at b
        tg = np.insert(tg, i, b)
        hs = np.concatenate([hs[:i - 1], [b - tg[i - 1], tg[i + 1] - b], hs[i:]])
        out_at = np.insert(out_at, i, -1)
        brk = np.insert(brk, i, True)
    return tg, hs, out_at, brk, m, h


def _simulate_fast(model, road, fs, t_out, x0, rtol, atol, energy, outputs, max_step):
    from . import fast as fastmod
    compile_s = 0.0
    if "kernels" not in _WARM:
        t0 = time.perf_counter()
        fastmod.warm_up(fastmod.compile_model(model))
        compile_s = time.perf_counter() - t0
        _WARM.add("kernels")
    start = time.perf_counter()
    fm = fastmod.compile_model(model)
    tg, hs, out_at, brk, m, h = _step_grid(t_out, fs, max_step, road.breakpoints)
    t1 = tg[:-1] + fastmod.GAMMA * hs
    t2 = tg[1:] - np.where(brk[1:], _LEFT * hs, 0.0)
    u_all = road.many(np.concatenate([tg[:1], t1, t2]))
    ns = hs.size
    u0, u1, u2 = u_all[:, 0], u_all[:, 1:1 + ns], u_all[:, 1 + ns:]
    t_int = time.perf_counter()
    xs, ws, xlast, stats, failed = fastmod.integrate(
        fm, x0, hs, u0, u1, u2, out_at, t_out.size, rtol=rtol, atol=atol, energy=energy)
    t_int = time.perf_counter() - t_int
    if failed >= 0:
        raise ModelError(
            f"the nonlinear simulation (method 'fast') failed at t = {tg[failed]:.6g} s: "
            f"Newton's iteration did not converge on the step to t = {tg[failed + 1]:.6g} s "
            f"even with a Jacobian at every iterate ({_edges(fm, xlast, u1[:, failed])}); "
            "a shorter max_step may get further")
    x = xs
    u = road.many(t_out)
    res = NonlinearResult(t_out, x, u, {}, nfev=stats["nfev"], njev=stats["njev"])
    if outputs:
        y = fm.outputs(x, u)
        res.outputs = {k: y[i] for i, k in enumerate(model.mech_outputs)}
    if energy:
        res.work_in, res.dissipated = ws[0], ws[1]
        res.stored = fm.power(x, u)[2]
    res.elapsed_s = time.perf_counter() - start
    res.info = dict(method="fast", step_s=h, substeps=m, steps=int(ns),
                    newton_iterations=stats["newton_iterations"],
                    inversions=stats["inversions"],
                    max_stage_iterations=stats["max_stage_iterations"],
                    integrate_s=t_int, compile_s=compile_s)
    return res


def _edges(fm, x, u) -> str:
    """The model's edges near state ``x``, for an error message."""
    try:
        lim = fm.limits(x, u)
    except Exception:  # pragma: no cover - the message must not fail
        return "the state could not be evaluated"
    parts = []
    if lim["chamber_fraction"] is not None:
        parts.append(f"the smallest chamber holds {100 * lim['chamber_fraction']:.3g} % of its "
                     "static volume")
    if lim["gas_pressure_pa"] is not None:
        parts.append(f"the lowest gas pressure is {lim['gas_pressure_pa'] / 1e6:.3g} MPa abs")
    return "at the step's start " + " and ".join(parts) if parts else "no chamber or gas law"


def _simulate_ivp(model, road, duration, t_out, x0, method, rtol, atol, energy, outputs,
                  max_step):
    n = model.nstates
    extra = 2 if energy else 0

    # a lateral input's left limit at the end of each piece (a step's value
    # before it), its value from the piece's start on
    end = [0.0]
    if isinstance(road, _WithLateral):
        def source(t):
            return road(t, left=t >= end[0])
    else:
        source = road

    def fun(t, x):
        u = source(t)
        f = model.rhs(t, x[:n], u)
        if not energy:
            return f
        p_in, diss, _ = model.power(x[:n], u)
        return np.concatenate([f, [p_in, diss]])

    def jac(t, x):
        j = model.jacobian(t, x[:n], source(t))
        if not energy:
            return j
        out = np.zeros((n + 2, n + 2))
        out[:n, :n] = j
        return out

    cuts = [0.0] + [b for b in road.breakpoints if 0.0 < b < duration] + [float(duration)]
    start = time.perf_counter()
    state = np.concatenate([x0, np.zeros(extra)])
    xs, ts = [], []
    nfev = njev = 0
    for a, b in zip(cuts[:-1], cuts[1:]):
        inside = t_out[((t_out >= a) if not ts else (t_out > a)) & (t_out <= b)]
        # end every piece exactly at b, a sample or not, to start the next from it
        on_b = bool(inside.size) and inside[-1] == b
        end[0] = b
        sol = solve_ivp(fun, (a, b), state, method=method, jac=jac, rtol=rtol, atol=atol,
                        t_eval=inside if on_b else np.append(inside, b), dense_output=False,
                        max_step=max_step)
        if not sol.success:
            raise ModelError(f"the nonlinear simulation failed at t = {sol.t[-1]:.6g} s: "
                             f"{sol.message}")
        nfev += sol.nfev
        njev += sol.njev
        state = sol.y[:, -1]
        xs.append(sol.y if on_b else sol.y[:, :-1])
        ts.append(sol.t if on_b else sol.t[:-1])
    t = np.concatenate(ts)
    x = np.hstack(xs)
    u = road.many(t)
    res = NonlinearResult(t, x[:n], u, {}, nfev=nfev, njev=njev,
                          info={"method": method, "integrate_s": time.perf_counter() - start})
    if outputs or energy:
        from .fast import compile_model
        fm = compile_model(model)
    if outputs:
        y = fm.outputs(x[:n], u)
        res.outputs = {k: y[i] for i, k in enumerate(model.mech_outputs)}
    if energy:
        res.work_in, res.dissipated = x[n], x[n + 1]
        res.stored = fm.power(x[:n], u)[2]
    res.elapsed_s = time.perf_counter() - start
    return res
