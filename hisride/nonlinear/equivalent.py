"""Statistical (equivalent) linearisation of the orifice valves on a random road.

An orifice's pressure drop R_0 Q + K Q |Q| under a zero-mean Gaussian flow of
RMS sigma_Q is best replaced, in the mean-square sense, by the linear valve

    R_eq = R_0 + sqrt(8 / pi) K sigma_Q                                   (1)

(minimise E[(R_0 Q + K Q|Q| - R Q)^2]: R = E[Q (R_0 Q + K Q|Q|)] / E[Q^2]
and E[|Q|^3] = sqrt(8/pi) sigma^3).  sigma_Q is the RMS flow through the
valve in the linear model that uses R_eq, so (1) is a fixed point:
:func:`equivalent_linear` iterates

    R^(k+1) = R^(k) + alpha (G(R^(k)) - R^(k)),   G(R) = R_0 + sqrt(8/pi) K sigma_Q(R),

from R^(0) = R_0, with alpha = 1 halved whenever the residual max |G - R| / R
grows.  G decreases in R (a stiffer valve passes less flow), so a fixed point
exists and is unique for one valve; with alpha = 1 the iteration converges
when |G'| < 1 and the halving handles the rest (on the presets: 8 - 12
iterations to 1e-6).  sigma_Q is the band-limited RMS (the ``band_hz`` of the
ride table: the seeded road of :func:`hisride.nonlinear.random_road` has no
content above 20 Hz either), by adaptive quadrature of the flow FRF of the
linear model against the two-track spectral matrix of the road.

Gas and stroke-dependent chambers stay linearised at the static equilibrium,
as in every linear model: only the valves have an amplitude-dependent law that
a random road moves far from its linearisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ModelError, ParameterError
from ..params import Branch, OrificeValve, Valve, Vehicle
from ..ride import adaptive_quad, check_road
from ..road import Road, check_speed, spectral_matrix
from ..vehicle import check_band, check_vehicle
from .model import NonlinearModel

__all__ = ["EquivalentLinear", "equivalent_linear", "equivalent_rms_table", "flow_rms"]

_GAIN = math.sqrt(8 / math.pi)


@dataclass(frozen=True)
class EquivalentLinear:
    """The equivalent-linear car of one road and speed.

    Attributes
    ----------
    car : Vehicle
        The car with each orifice's ``linearisation_flow`` set to its sigma_Q
        (so every linear tool, :func:`hisride.rms_quadrature`,
        :func:`hisride.lti`, sees R_eq; the nonlinear model still sees the
        orifice law).
    sigma_q : dict
        {valve path: RMS flow sigma_Q [m^3/s]} at the fixed point.
    resistance : dict
        {valve path: R_eq [Pa s/m^3]}, eq. (1).
    laminar : dict
        {valve path: R_0 [Pa s/m^3]} (the zero-flow linearisation).
    iterations : int
    residuals : tuple of float
        max |G(R) - R| / R at each iteration (the last <= ``tol``).
    speed : float
        [m/s]
    band_hz : tuple
    """

    car: Vehicle
    sigma_q: dict
    resistance: dict
    laminar: dict
    iterations: int
    residuals: tuple
    speed: float
    band_hz: tuple

    def as_dict(self) -> dict:
        """JSON form: iterations, the last residual, and per valve path its
        sigma_q [m^3/s], resistance R_eq and laminar_resistance R_0 [Pa s/m^3]."""
        valves = {p: {"sigma_q": self.sigma_q[p], "resistance": self.resistance[p],
                      "laminar_resistance": self.laminar[p]} for p in self.sigma_q}
        return {"iterations": self.iterations,
                "residual": self.residuals[-1] if self.residuals else 0.0, "valves": valves}


def _orifices(v: Vehicle) -> dict:
    """{vehicle path: OrificeValve} of every orifice of ``v``."""
    out = {}
    if v.hydraulics is None:
        return out
    for ci, circuit in enumerate(v.hydraulics.circuits):
        for i, e in enumerate(circuit.elements):
            here = f"hydraulics.circuits[{ci}].elements[{i}]"
            if isinstance(e, OrificeValve):
                out[here] = e
            elif isinstance(e, Branch):
                for j, b in enumerate(e.elements):
                    if isinstance(b, OrificeValve):
                        out[f"{here}.elements[{j}]"] = b
    return out


def _with_valves(v: Vehicle, new: dict) -> Vehicle:
    """``v`` with the valve at each path of ``new`` replaced by ``new[path]``."""
    h = v.hydraulics
    circuits = []
    for ci, circuit in enumerate(h.circuits):
        elements = []
        for i, e in enumerate(circuit.elements):
            here = f"hydraulics.circuits[{ci}].elements[{i}]"
            if isinstance(e, Branch):
                e = replace(e, elements=tuple(new.get(f"{here}.elements[{j}]", b)
                                              for j, b in enumerate(e.elements)))
            elements.append(new.get(here, e))
        circuits.append(replace(circuit, elements=tuple(elements)))
    return replace(v, hydraulics=replace(h, circuits=tuple(circuits)))


def _coefficient_form(v: Vehicle) -> Vehicle:
    """Orifices given by Cd and area rewritten with their coefficient K (the
    same law), so that a ``linearisation_flow`` can be set on every one."""
    rho = v.hydraulics.fluid.density
    return _with_valves(v, {p: OrificeValve(laminar_resistance=e.laminar_resistance,
                                            coefficient=e.orifice_coefficient(rho),
                                            linearisation_flow=e.linearisation_flow)
                            for p, e in _orifices(v).items() if e.coefficient is None})


def flow_rms(v: Vehicle, road: Road, speed: float, band_hz=(0.0, 20.0), order=None,
             rtol: float = 1e-6) -> dict:
    """RMS flow [m^3/s] through every orifice of ``v``'s linear model on ``road``.

    The linear model is ``v``'s (each orifice at its ``resistance``: R_0, or
    R_eq with a ``linearisation_flow``); the flow FRF H_Q(j omega) = C_Q
    (j omega I - A)^-1 (B_xi + j omega B_xidot) of the LTI state of
    :class:`NonlinearModel`, integrated against the one-sided two-track road
    spectral matrix over ``band_hz``: sigma_Q^2 = int H_Q S_xi H_Q^H df.

    Returns
    -------
    dict
        {valve path: sigma_Q}; valves in series (one lumped resistor) share it.
    """
    orifices = _orifices(v)
    linear = _with_valves(v, {p: Valve(e.resistance) for p, e in orifices.items()})
    branches, segments, orders = order if order is not None else (None, None, None)
    model = NonlinearModel(linear, branches, segments, orders, band_hz=band_hz)
    n = model.nstates
    x0, u0 = np.zeros(n), np.zeros(4)
    _, a, b = model.rhs(0.0, x0, u0, jac=True)
    _, c, d = model.valve_flows(x0, u0, jac=True)
    rows = [k for k, (_, paths, _, _) in enumerate(model.resistors)
            if any(p in orifices for p in paths)]
    c, d = c[rows], d[rows]
    lo, hi = band_hz
    track = v.body.track_width

    def integrand(f):
        jw = 2j * np.pi * f
        rhs = b[:, :2][None] + jw[:, None, None] * b[:, 2:][None]           # (nf, n, 2)
        xs = np.linalg.solve(jw[:, None, None] * np.eye(n)[None] - a[None], rhs)
        h = np.einsum("qi,nij->nqj", c, xs) + d[:, :2][None] + jw[:, None, None] * d[:, 2:][None]
        s = spectral_matrix(road, f, speed, track)
        return np.einsum("nqi,nij,nqj->nq", np.conj(h), s, h).real

    with np.errstate(all="ignore"):
        ms, _ = adaptive_quad(integrand, lo, hi, rtol=rtol,
                              breakpoints=list(np.linspace(lo, hi, 9)[1:-1]))
    if not np.all(np.isfinite(ms)):
        raise ModelError(f"{v.name}: the valve flow RMS is not finite at {speed:g} m/s "
                         "(an unstable linear model?)")
    out = {}
    for k, m in zip(rows, ms):
        for p in model.resistors[k][1]:
            if p in orifices:
                out[p] = float(math.sqrt(max(m, 0.0)))
    return out


def equivalent_linear(v: Vehicle, road: Road, speed: float, band_hz=(0.0, 20.0),
                      tol: float = 1e-6, max_iter: int = 100) -> EquivalentLinear:
    """The equivalent-linear car of ``v`` on ``road`` at ``speed`` (module docstring).

    Parameters
    ----------
    v : Vehicle
        A half-car; one without orifice valves is its own equivalent (0
        iterations).
    road : Road
    speed : float
        [m/s]
    band_hz : (float, float)
        Band of sigma_Q [Hz], finite.
    tol : float
        Converged when max |G(R) - R| / R <= tol.
    max_iter : int

    Returns
    -------
    EquivalentLinear

    Raises
    ------
    ModelError
        If the iteration does not converge in ``max_iter`` steps.
    """
    v = check_vehicle(v)
    check_road(road)
    speed = check_speed(speed)
    band = check_band(band_hz, finite="for the valve flows' quadrature")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 1e-12 <= tol <= 0.1:
        raise ParameterError("tol", tol, "must be a number in [1e-12, 0.1]")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ParameterError("max_iter", max_iter, "must be an integer >= 1")
    if not _orifices(v):
        return EquivalentLinear(v, {}, {}, {}, 0, (), speed, band)
    v = _coefficient_form(v)
    valves = _orifices(v)
    paths = list(valves)
    r0 = np.array([valves[p].laminar_resistance for p in paths])
    k = np.array([valves[p].coefficient for p in paths])
    # the order of the zero-flow model for every iterate (the order depends on the pipes)
    base = NonlinearModel(_with_valves(v, {p: Valve(valves[p].laminar_resistance)
                                           for p in paths}), band_hz=band)
    order = base.order
    sigma = np.zeros(len(paths))
    r = r0.copy()
    alpha, residuals = 1.0, []
    for it in range(1, max_iter + 1):
        car = _with_valves(v, {p: replace(valves[p], linearisation_flow=float(s))
                               for p, s in zip(paths, sigma)})
        flows = flow_rms(car, road, speed, band, order=order)
        target = r0 + _GAIN * k * np.array([flows[p] for p in paths])
        res = float(np.max(np.abs(target - r) / r))
        residuals.append(res)
        if res <= tol:
            sigma = np.array([flows[p] for p in paths])
            car = _with_valves(v, {p: replace(valves[p], linearisation_flow=float(s))
                                   for p, s in zip(paths, sigma)})
            return EquivalentLinear(car, dict(zip(paths, map(float, sigma))),
                                    {p: float(valves[p].laminar_resistance + _GAIN * k[i] *
                                              sigma[i]) for i, p in enumerate(paths)},
                                    dict(zip(paths, map(float, r0))), it, tuple(residuals),
                                    speed, band)
        if len(residuals) > 1 and res > residuals[-2]:
            alpha /= 2
        r = r + alpha * (target - r)
        sigma = (r - r0) / (_GAIN * k)
    raise ModelError(f"{v.name}: the equivalent linearisation did not converge in {max_iter} "
                     f"iterations at {speed:g} m/s (residual {residuals[-1]:.2e} > {tol:g})")


def equivalent_rms_table(vehicles: dict, road: Road, speeds, band_hz=(0.0, 20.0),
                         via: str = "quadrature", resonances: dict | None = None):
    """The ride table of the equivalent-linear cars (one per vehicle and speed).

    Parameters
    ----------
    vehicles : dict
        {name: Vehicle}; cars without orifices are their own equivalents.
    road : Road
    speeds : sequence of float
        [m/s]
    band_hz : (float, float)
        Finite band [Hz] of the valve flows and of the table.
    via : {"quadrature", "h2"}
        Quadrature of the exact model (default) or band-limited H2 of the LTI
        model, each with the equivalent resistances.
    resonances : dict, optional
        {name: [f_hz, ..]} quadrature breakpoints.

    Returns
    -------
    (RideRMS, dict)
        The table (``method`` "equivalent-linear") and {name: {speed:
        :class:`EquivalentLinear`}}.
    """
    from ..ride import RideRMS, check_speeds, finite_rms, rms_h2, rms_quadrature, ride_system
    if not isinstance(vehicles, dict) or not vehicles:
        raise ParameterError("vehicles", vehicles, "must be a non-empty dict {name: Vehicle}")
    if via not in ("quadrature", "h2"):
        raise ParameterError("via", via, "must be 'quadrature' or 'h2'")
    check_road(road)
    band = check_band(band_hz, finite="for the equivalent linearisation")
    speeds = check_speeds(speeds)
    values, fixed = {}, {}
    for name, veh in vehicles.items():
        check_vehicle(veh, f"vehicles[{name!r}]")
        values[name], fixed[name] = {}, {}
        for s in speeds:
            eq = equivalent_linear(veh, road, s, band)
            fixed[name][s] = eq
            if via == "quadrature":
                values[name][s] = rms_quadrature(eq.car, road, s, band,
                                                 resonances=(resonances or {}).get(name))
            else:
                values[name][s] = finite_rms(rms_h2(ride_system(eq.car, road, s, band_hz=band),
                                                    band), eq.car, road, s)
    return RideRMS("equivalent-linear", band, road, speeds, values), fixed
