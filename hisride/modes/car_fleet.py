"""Equivalent conventional cars of any HIS car (the seed's definitions on n corners).

For an HIS :class:`~hisride.car.Car` with modes s_bounce, s_roll:

* ``equivalent_bounce``: the same body, wheels and tyres, the HIS removed and
  every corner's spring and damper replaced by one pair (k_e, c_e), chosen so
  the conventional car's bounce eigenvalue equals the HIS car's s_bounce;
* ``equivalent_roll``: likewise for the roll eigenvalue;
* ``equivalent_realistic``: the bounce-matched springs and dampers plus an
  anti-roll bar on each axle, split front/rear as the HIS's own static roll
  stiffness is (:func:`roll_split`), scaled so the roll natural frequency
  equals the HIS car's (a bar adds stiffness, not damping: the roll damping
  ratio is what it is, and is reported).

Each complex condition is two real equations in (k_e, c_e), solved by a
damped Newton iteration in (log k_e, c_e) from the HIS car's static
stiffness; the eigenvalue followed is the one carrying the label (modal
participation, :mod:`hisride.modes.identify`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..car.mechanics import strut_rows
from ..car.params import AntiRollBar, Car
from ..errors import ConvergenceError, ModelError, ParameterError
from ..vehicle import his_matrix
from .identify import CarModes
from .roots import exact_modes

__all__ = ["CAR_EQUIVALENTS", "CarEquivalent", "CarFleet", "car_equivalent", "car_fleet",
           "roll_split", "strut_stiffness"]

CAR_EQUIVALENTS = ("equivalent_bounce", "equivalent_roll", "equivalent_realistic")


@dataclass(frozen=True)
class CarEquivalent:
    """A conventional car matched to one mode of an HIS car.

    Attributes
    ----------
    car : Car
    k, c : float
        Spring [N/m] and damper [N s/m] at every corner.
    bars : tuple of AntiRollBar
        The anti-roll bars (``equivalent_realistic`` only).
    modes : CarModes
    residual : float
        |s_matched - s_target| / |s_target| of the matched eigenvalue (for the
        realistic car: of the bounce eigenvalue and the roll frequency).
    """

    car: Car
    k: float
    c: float
    bars: tuple
    modes: CarModes = field(repr=False)
    residual: float


def _conventional(car: Car, k: float, c: float, bars=(), suffix="conventional") -> Car:
    corners = tuple(replace(x, spring_stiffness=k, damper=c) for x in car.corners)
    return Car(car.name[:48] + "-" + suffix, car.body, corners, tuple(bars), None,
               car.body_points)


def strut_stiffness(car: Car) -> np.ndarray:
    """K_s, the HIS's static stiffness in strut space [N/m]: K_his(0) = L^T K_s L
    (L the strut rows, full row rank, so K_s = L^+T K_his(0) L^+ exactly)."""
    pinv = np.linalg.pinv(strut_rows(car))
    return pinv.T @ his_matrix(car, [0.0])[0].real @ pinv


def _corner_static(car: Car) -> float:
    """A start for k_e: the HIS car's static strut stiffness per corner, bounce pattern."""
    n = len(car.corners)
    # the HIS seen as n springs: e^T K_s e / n for e = 1
    return max(float(np.mean([c.spring_stiffness for c in car.corners]) +
                     np.ones(n) @ strut_stiffness(car) @ np.ones(n) / n), 1e3)


def roll_split(car: Car) -> dict:
    """{axle x [m]: share} of the HIS's static roll moment taken at each axle.

    With the wheels held and the body rolled by theta, each strut extends by
    e_i = y_i theta; the HIS forces F = -K_s e (K_s: :func:`strut_stiffness`)
    give the axle moments sum y_i F_i.
    """
    k_struts = strut_stiffness(car)
    y = np.array([c.y for c in car.corners])
    x = np.array([c.x for c in car.corners])
    moments = y * (k_struts @ y)
    total = moments.sum()
    if not total > 0:
        raise ModelError("the HIS adds no static roll stiffness: no roll split to copy")
    return {float(a): float(moments[x == a].sum() / total) for a in np.unique(x)}


def _pole(car: Car, label: str) -> complex:
    return exact_modes(car)[label].pole


def _solve_kc(car: Car, label: str, target: complex, k0: float, c0: float, bars=(),
              tol: float = 1e-10, max_iter: int = 30):
    """(k, c) with the conventional car's ``label`` eigenvalue at ``target``."""
    x = np.array([np.log(k0), c0])

    def resid(x):
        conv = _conventional(car, float(np.exp(x[0])), float(x[1]), bars)
        lam = _pole(conv, label)
        r = (lam - target) / abs(target)
        return np.array([r.real, r.imag])

    r = resid(x)
    for _ in range(max_iter):
        if np.linalg.norm(r) < tol:
            break
        jac = np.empty((2, 2))
        steps = (1e-6, 1e-6 * max(abs(x[1]), 10.0))
        for j, h in enumerate(steps):
            dx = np.zeros(2)
            dx[j] = h
            jac[:, j] = (resid(x + dx) - r) / h
        step = np.linalg.solve(jac, -r)
        lam = 1.0
        while lam > 1e-3:
            trial = x + lam * step
            if trial[1] >= 0:
                try:
                    rt = resid(trial)
                except (ConvergenceError, ParameterError):
                    rt = None
                if rt is not None and np.linalg.norm(rt) < np.linalg.norm(r):
                    x, r = trial, rt
                    break
            lam /= 2
        else:
            break
    if not np.linalg.norm(r) < 1e-6:
        raise ConvergenceError(f"no conventional car has the {label} eigenvalue {target:.6g} "
                               f"rad/s with equal springs and dampers at every corner "
                               f"(residual {np.linalg.norm(r):.1e})")
    return float(np.exp(x[0])), float(x[1]), float(np.linalg.norm(r))


def car_equivalent(car: Car, mode: str, modes: CarModes | None = None) -> CarEquivalent:
    """The equivalent conventional car of ``car`` for ``mode`` ("bounce", "roll"
    or "realistic"); see the module docstring."""
    if not isinstance(car, Car) or car.hydraulics is None:
        raise ParameterError("car", getattr(car, "name", car), "must be a Car with hydraulics")
    if mode not in ("bounce", "roll", "realistic"):
        raise ParameterError("mode", mode, "must be 'bounce', 'roll' or 'realistic'")
    modes = exact_modes(car) if modes is None else modes
    k0 = _corner_static(car)
    if mode in ("bounce", "roll"):
        target = modes[mode].pole
        c0 = 2 * abs(target.real) * car.body.mass / len(car.corners)
        k, c, res = _solve_kc(car, mode, target, k0, c0)
        conv = _conventional(car, k, c, suffix=f"equivalent-{mode}")
        return CarEquivalent(conv, k, c, (), exact_modes(conv), res)
    bounce = car_equivalent(car, "bounce", modes)
    split = roll_split(car)
    target_f = modes["roll"].f_hz
    axles = {}
    for c in car.corners:
        axles.setdefault(c.x, []).append(c)

    def bars_for(scale):
        out = []
        for x, cs in axles.items():
            if len(cs) == 2:
                dy = cs[0].y - cs[1].y
                out.append(AntiRollBar((cs[0].name, cs[1].name), scale * split[x] / dy ** 2))
        return tuple(out)

    def roll_f(scale):
        return exact_modes(_conventional(car, bounce.k, bounce.c, bars_for(scale)))["roll"].f_hz

    from scipy.optimize import brentq
    lo, hi = 0.0, 1e3
    f_lo = roll_f(lo) - target_f
    if f_lo >= 0:
        raise ConvergenceError(f"the bounce-matched car already rolls at {f_lo + target_f:.3g} "
                               f"Hz >= the HIS car's {target_f:.3g} Hz: no anti-roll bar lowers it")
    while roll_f(hi) - target_f < 0:
        hi *= 10
        if hi > 1e9:
            raise ConvergenceError("no anti-roll bar stiffness reaches the HIS roll frequency")
    scale = brentq(lambda s: roll_f(s) - target_f, lo, hi, xtol=1e-9 * hi, rtol=1e-12)
    conv = _conventional(car, bounce.k, bounce.c, bars_for(scale), suffix="equivalent-realistic")
    m = exact_modes(conv)
    res = max(bounce.residual, abs(m["roll"].f_hz - target_f) / target_f)
    return CarEquivalent(conv, bounce.k, bounce.c, conv.anti_roll_bars, m, res)


@dataclass(frozen=True)
class CarFleet:
    """An HIS car, its modes and the equivalents that exist (see :data:`CAR_EQUIVALENTS`).

    Attributes
    ----------
    car : Car
    modes : CarModes
    equivalents : dict
        {name: CarEquivalent} of those that could be built.
    errors : dict
        {name: one-line reason} of those that could not.
    """

    car: Car
    modes: CarModes
    equivalents: dict
    errors: dict = field(default_factory=dict)

    @property
    def cars(self) -> dict:
        """{"his" (or "car" without HIS): Car, name: equivalent Car, ...}."""
        key = "his" if self.car.hydraulics is not None else "car"
        return {key: self.car, **{n: e.car for n, e in self.equivalents.items()}}

    @property
    def all_modes(self) -> dict:
        """{car name: CarModes}, keyed as :attr:`cars`."""
        key = next(iter(self.cars))
        return {key: self.modes, **{n: e.modes for n, e in self.equivalents.items()}}

    def resonances(self) -> dict:
        """{car name: [f_n of each mode, Hz]}: breakpoints for quadrature."""
        return {n: [m.f_hz for m in mo] for n, mo in self.all_modes.items()}

    def as_dict(self) -> dict:
        """The JSON form of ``hisride modes --json`` for a corner-form car."""
        if self.car.hydraulics is None:
            return {"car": self.modes.as_dict()}
        out = {"his": self.modes.as_dict()}
        for name in CAR_EQUIVALENTS:
            eq = self.equivalents.get(name)
            if eq is None:
                out[name] = None
                out[f"{name}_error"] = self.errors.get(name, "not built")
            else:
                d = {"k": eq.k, "c": eq.c, "modes": eq.modes.as_dict()}
                if eq.bars:
                    d["anti_roll_bars"] = {"-".join(b.corners): b.stiffness for b in eq.bars}
                out[name] = d
        return out


def car_fleet(car: Car, method: str = "exact") -> CarFleet:
    """``car`` with its modes and, for an HIS car, its equivalent conventional cars.

    ``method="ss"`` labels the poles of the LTI models instead
    (:func:`hisride.lti_modes`); the equivalents then match the LTI
    eigenvalues of the HIS car."""
    if not isinstance(car, Car):
        raise ParameterError("car", car, "must be a hisride Car")
    if method not in ("exact", "ss"):
        raise ParameterError("method", method, "must be 'exact' or 'ss'")
    from .roots import lti_modes
    modes = exact_modes(car) if method == "exact" else lti_modes(car)
    found, errors = {}, {}
    if car.hydraulics is not None:
        for name in CAR_EQUIVALENTS:
            try:
                eq = car_equivalent(car, name[len("equivalent_"):], modes)
                if method == "ss":
                    eq = replace(eq, modes=lti_modes(eq.car))
                found[name] = eq
            except (ConvergenceError, ModelError, np.linalg.LinAlgError) as err:
                errors[name] = str(err)
    return CarFleet(car, modes, found, errors)
