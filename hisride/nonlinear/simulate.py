"""Time-domain simulation of :class:`~hisride.nonlinear.NonlinearModel`.

The fast path is ``scipy.integrate.solve_ivp`` with an implicit method
(Radau by default, or BDF) and the model's analytic Jacobian: the chamber
poles reach 1e5 rad/s, far above any road content, so an explicit method
would be limited by them.  The integration stops at every breakpoint of the
input (a bump's start and end, where the road rate jumps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import ModelError, ParameterError
from .inputs import RoadInput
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
    u : ndarray (4, n)
        Road input [m, m, m/s, m/s].
    outputs : dict of ndarray (n,)
        The mechanical outputs (:data:`hisride.mechanics.MECH_OUTPUTS`).
    work_in, dissipated, stored : ndarray (n,) or None
        With ``energy=True``: the road's work on the tyres since t[0], the
        energy dissipated since t[0], and the stored energy [J].
    elapsed_s : float
        Wall time of the integration [s].
    nfev, njev : int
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

    def energy_residual(self) -> float:
        """|W_in - W_diss - (E(t_end) - E(t_0))| / max(|W_in|, tiny)."""
        if self.work_in is None:
            raise ParameterError("energy", None, "simulate with energy=True")
        gap = self.work_in[-1] - self.dissipated[-1] - (self.stored[-1] - self.stored[0])
        return abs(gap) / max(abs(self.work_in[-1]), 1e-300)


def simulate(model: NonlinearModel, road: RoadInput, duration: float, fs: float = 1000.0,
             x0=None, method: str = "Radau", rtol: float = 1e-6, atol: float = 1e-9,
             energy: bool = False, outputs: bool = True, max_step: float = np.inf
             ) -> NonlinearResult:
    """Integrate ``model`` under ``road`` over [0, duration], output at ``fs``.

    Parameters
    ----------
    model : NonlinearModel
    road : RoadInput
    duration : float
        [s], > 0.
    fs : float
        Output rate [Hz].
    x0 : array_like, optional
        Initial state (default the static equilibrium, 0).
    method : {"Radau", "BDF"}
        Implicit solver of ``solve_ivp``; the analytic Jacobian is passed.
    rtol, atol : float
        Tolerances; ``atol`` applies to every state in its units (m, m/s,
        MPa, 1e-4 m^3/s).
    energy : bool
        Also integrate the road's work and the dissipation (two extra
        quadrature states) and evaluate the stored energy at every sample.
    outputs : bool
        Evaluate the mechanical outputs at every sample (default True).
    """
    if not isinstance(model, NonlinearModel):
        raise ParameterError("model", model, "must be a hisride.nonlinear.NonlinearModel")
    if not isinstance(road, RoadInput):
        raise ParameterError("road", road, "must be a hisride.nonlinear.RoadInput")
    if method not in ("Radau", "BDF"):
        raise ParameterError("method", method, "must be 'Radau' or 'BDF' (implicit)")
    for name, value in (("duration", duration), ("fs", fs)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not np.isfinite(value) or value <= 0:
            raise ParameterError(name, value, "must be a finite number > 0")
    n = model.nstates
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (n,):
        raise ParameterError("x0", x0.shape, f"must have {n} states")
    t_out = np.arange(int(round(duration * fs)) + 1) / fs
    t_out = t_out[t_out <= duration + 1e-12]
    extra = 2 if energy else 0

    def fun(t, x):
        u = road(t)
        f = model.rhs(t, x[:n], u)
        if not energy:
            return f
        p_in, diss, _ = model.power(x[:n], u)
        return np.concatenate([f, [p_in, diss]])

    def jac(t, x):
        j = model.jacobian(t, x[:n], road(t))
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
        inside = t_out[(t_out >= a) & (t_out <= b)]
        if ts and inside.size and inside[0] == ts[-1][-1]:
            inside = inside[1:]
        sol = solve_ivp(fun, (a, b), state, method=method, jac=jac, rtol=rtol, atol=atol,
                        t_eval=inside if inside.size else None, dense_output=False,
                        max_step=max_step)
        if not sol.success:
            raise ModelError(f"the nonlinear simulation failed at t = {sol.t[-1]:.6g} s: "
                             f"{sol.message}")
        nfev += sol.nfev
        njev += sol.njev
        if inside.size:
            xs.append(sol.y)
            ts.append(sol.t)
        # the state at b: integrate to b exactly
        if sol.t[-1] == b:
            state = sol.y[:, -1]
        else:  # pragma: no cover - t_eval always ends at b when b is a sample
            state = solve_ivp(fun, (a, b), state, method=method, jac=jac, rtol=rtol,
                              atol=atol).y[:, -1]
    elapsed = time.perf_counter() - start
    t = np.concatenate(ts)
    x = np.hstack(xs)
    u = road.many(t)
    res = NonlinearResult(t, x[:n], u, {}, elapsed_s=elapsed, nfev=nfev, njev=njev)
    if outputs:
        y = np.column_stack([model.outputs(x[:n, i], u[:, i]) for i in range(t.size)])
        res.outputs = {k: y[i] for i, k in enumerate(model.mech_outputs)}
    if energy:
        res.work_in, res.dissipated = x[n], x[n + 1]
        res.stored = np.array([model.power(x[:n, i], u[:, i])[2] for i in range(t.size)])
    return res
