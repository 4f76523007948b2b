"""The 'equivalent' conventional cars and the fleet of the study.

The equivalent cars (seed paper, "System description", steps 1-4) keep the
masses and tyres and replace springs and cylinders by one spring k_e and one
damper c_e per side, chosen so that their bounce (resp. roll) eigenvalue
equals the HIS car's.  For a target eigenvalue lambda the conventional
dynamic stiffness is A0 + kappa L^T L with kappa = k_e + lambda c_e; since
L^T L has rank 2, det is a quadratic in kappa, solved in closed form, then
polished by Newton's method on the eigenvalue residual.  A candidate is
accepted only when the conventional car's own mode identification gives the
target eigenvalue the targeted label.

An equivalent need not exist (the target may need k_e < 0, e.g. a bounce
mode above what the tyres allow): :func:`fleet` then keeps the HIS car's
results and records why in :attr:`Fleet.errors`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ConvergenceError, ModelError, ParameterError
from ..mechanics import damping_matrix, mass_matrix, stiffness_matrix, strut_rows
from ..params import Vehicle
from .identify import MODE_LABELS, Modes, energy_shares
from .roots import _check_vehicle, conventional_modes, exact_modes, lti_modes

__all__ = ["Equivalent", "equivalent", "equivalents", "Fleet", "fleet", "EQUIVALENTS"]

#: Names of the two equivalent cars, in order.
EQUIVALENTS = ("equivalent_bounce", "equivalent_roll")


@dataclass(frozen=True)
class Equivalent:
    """A conventional car whose ``mode`` eigenvalue equals the HIS car's.

    Attributes
    ----------
    mode : str
        ``"bounce"`` or ``"roll"``.
    vehicle : Vehicle
        The conventional car (k_e, c_e on both sides, no hydraulics).
    k : float
        Equivalent spring per side k_e [N/m].
    c : float
        Equivalent damper per side c_e [N s/m].
    target : complex
        The HIS car's eigenvalue [rad/s].
    modes : Modes
        All four modes of the equivalent car.
    residual : float
        |lambda_equivalent - target| / |target| [-].
    """

    mode: str
    vehicle: Vehicle
    k: float
    c: float
    target: complex
    modes: Modes
    residual: float


def _conventional(v: Vehicle, k: float, c: float, mode: str) -> Vehicle:
    try:
        return v.conventional(k, c, name=f"equivalent_{mode}")
    except ParameterError as err:   # a fit that leaves the plausible springs/dampers
        raise ConvergenceError(f"the equivalent {mode} car needs {err}") from None


def _eigen(car: Vehicle) -> np.ndarray:
    m, c, k = mass_matrix(car), damping_matrix(car), stiffness_matrix(car)
    n = m.shape[0]
    minv = np.linalg.inv(m)
    return np.linalg.eigvals(np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]]))


def _nearest_eigen(v, mode, k, c, lam) -> complex:
    eig = _eigen(_conventional(v, k, c, mode))
    return complex(eig[np.argmin(np.abs(eig - lam))])


def _polish(v, mode, lam, k_e, c_e, tol, max_iter=8):
    """Newton on (k_e, c_e) for the car's eigenvalue nearest to ``lam``.

    Returns (k_e, c_e, relative residual)."""
    p = _nearest_eigen(v, mode, k_e, c_e, lam)
    res = abs(p - lam) / abs(lam)
    for _ in range(max_iter):
        if res <= tol * 1e-2:
            break
        hk, hc = 1e-6 * k_e, 1e-6 * max(c_e, 1.0)
        dk = (_nearest_eigen(v, mode, k_e + hk, c_e, lam) - p) / hk
        dc = (_nearest_eigen(v, mode, k_e, c_e + hc, lam) - p) / hc
        jac = np.array([[dk.real, dc.real], [dk.imag, dc.imag]])
        try:
            step = np.linalg.solve(jac, [lam.real - p.real, lam.imag - p.imag])
        except np.linalg.LinAlgError:
            break
        k_new, c_new = k_e + step[0], max(c_e + step[1], 0.0)
        if not k_new > 0:
            break
        p_new = _nearest_eigen(v, mode, k_new, c_new, lam)
        res_new = abs(p_new - lam) / abs(lam)
        if res_new >= res:
            break
        k_e, c_e, p, res = k_new, c_new, p_new, res_new
    return k_e, c_e, res


def _with_target(car: Vehicle, mode: str, lam: complex):
    """The car's modes with the target eigenvalue as its ``mode``, or (None, label).

    When the participation labels give ``mode`` to another root while the
    target is left unlabelled (heavily damped cars, where the roll and
    roll-hop roots mix), the target still qualifies if its kinetic energy is
    more in the body coordinate than in the hop partner's; it then takes the
    label and the other root moves to ``extra``.
    """
    modes = conventional_modes(car)
    near = 1e-6 * abs(lam)
    if abs(modes[mode].pole - lam) <= near:
        return modes, mode
    for m in modes:
        if abs(m.pole - lam) <= near:
            return None, m.label
    match = [m for m in modes.extra if abs(m.pole - lam) <= near]
    if not match:
        return None, "no"
    body = MODE_LABELS.index(mode)
    share = energy_shares(car, [match[0].pole], [match[0].shape])[0]
    if share[body] <= share[body + 2]:
        return None, "a wheel-hop"
    extra = tuple(m for m in modes.extra if m is not match[0]) + (replace(modes[mode],
                                                                           label="hydraulic"),)
    return replace(modes, **{mode: replace(match[0], label=mode)}, extra=extra), mode


def equivalent(v: Vehicle, mode: str, target: complex | None = None,
               tol: float = 1e-10) -> Equivalent:
    """The conventional car matching the HIS car's ``mode`` eigenvalue.

    Parameters
    ----------
    v : Vehicle
        The HIS car (its masses and tyres are kept).
    mode : {"bounce", "roll"}
    target : complex, optional
        The eigenvalue to match [rad/s]; default the exact HIS mode.
    tol : float
        Relative eigenvalue residual to reach, 0 < tol < 1e-3.

    Raises
    ------
    ConvergenceError
        When no positive (k_e, c_e) reproduces the target as the ``mode``
        eigenvalue of the conventional car.
    """
    _check_vehicle(v)
    if mode not in ("bounce", "roll"):
        raise ParameterError("mode", mode, "must be 'bounce' or 'roll'")
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1e-3:
        raise ParameterError("tol", tol, "must be a number with 0 < tol < 1e-3")
    if target is None:
        target = exact_modes(v)[mode].pole
    try:
        lam = complex(target)
    except (TypeError, ValueError):
        raise ParameterError("target", target, "must be a complex eigenvalue [rad/s]") from None
    if not np.isfinite(lam):
        raise ParameterError("target", target, "must be finite [rad/s]")
    if lam.imag <= 0:
        raise ConvergenceError(f"target eigenvalue {lam:.6g} rad/s is not an oscillatory "
                               "mode (Im <= 0): no equivalent (k_e, c_e) exists")
    base = _conventional(v, 0.0, 0.0, mode)
    a0 = lam ** 2 * mass_matrix(base) + lam * damping_matrix(base) + stiffness_matrix(base)
    l_rows = strut_rows(v.body.half_spacing)
    b = l_rows.T @ l_rows
    scale = max(v.left.spring_stiffness, v.left.tyre_stiffness * 0.1, 1.0)
    p0 = np.linalg.det(a0)
    pp, pm = np.linalg.det(a0 + scale * b), np.linalg.det(a0 - scale * b)
    # det(A0 + kappa B) = c0 + c1 kappa + c2 kappa^2 exactly (rank-2 B).
    c2 = (pp + pm - 2 * p0) / (2 * scale ** 2)
    c1 = (pp - pm) / (2 * scale)
    candidates = np.roots([c2, c1, p0]) if c2 != 0 else np.array([-p0 / c1])
    best, tried = None, []
    for kappa in candidates:
        c_e = kappa.imag / lam.imag
        k_e = kappa.real - lam.real * c_e
        why = f"({k_e:.4g} N/m, {c_e:.4g} N s/m)"
        if not (k_e > 0 and c_e >= 0):
            tried.append(why + " not positive")
            continue
        k_e, c_e, res = _polish(v, mode, lam, k_e, c_e, tol)
        if res > tol:
            tried.append(why + f" residual {res:.1e}")
            continue
        modes, other = _with_target(_conventional(v, k_e, c_e, mode), mode, lam)
        if modes is None:   # the target is another mode of that car (e.g. its wheel hop)
            tried.append(why + f" makes it the {other} mode")
            continue
        if best is None or res < best[2]:
            best = (k_e, c_e, res, modes)
    if best is None:
        raise ConvergenceError(
            f"no conventional car has a {mode} mode at {abs(lam) / (2 * np.pi):.4g} Hz, "
            f"zeta {-lam.real / abs(lam):.3g} with k_e > 0, c_e >= 0 (candidates "
            + "; ".join(tried) + ")")
    k_e, c_e, res, modes = best
    return Equivalent(mode, _conventional(v, k_e, c_e, mode), float(k_e), float(c_e), lam,
                      modes, float(res))


def equivalents(v: Vehicle, modes: Modes | None = None) -> dict:
    """Both equivalent cars: {"equivalent_bounce": Equivalent, "equivalent_roll": Equivalent}.

    Raises ConvergenceError if either cannot be built (:func:`fleet` does not).
    """
    modes = exact_modes(v) if modes is None else modes
    return {f"equivalent_{m}": equivalent(v, m, modes[m].pole) for m in ("bounce", "roll")}


@dataclass(frozen=True)
class Fleet:
    """The vehicles of the study: the HIS car and the equivalents that exist.

    Attributes
    ----------
    his : Vehicle
        The subject car (normally with hydraulics).
    modes : Modes
        Its modes.
    equivalent_bounce, equivalent_roll : Equivalent or None
        None when that equivalent cannot exist; :attr:`errors` says why.
    errors : dict
        {"equivalent_bounce" | "equivalent_roll": one-line reason} for each
        equivalent that could not be built.
    """

    his: Vehicle
    modes: Modes
    equivalent_bounce: Equivalent | None
    equivalent_roll: Equivalent | None
    errors: dict = field(default_factory=dict)

    @property
    def equivalents(self) -> dict:
        """{name: Equivalent} of the equivalents that exist."""
        return {n: getattr(self, n) for n in EQUIVALENTS if getattr(self, n) is not None}

    @property
    def vehicles(self) -> dict:
        """{"his": .., "equivalent_bounce": .., "equivalent_roll": ..} as Vehicles
        (the missing equivalents left out)."""
        return {"his": self.his, **{n: e.vehicle for n, e in self.equivalents.items()}}

    @property
    def all_modes(self) -> dict:
        """{vehicle name: Modes} of the vehicles that exist."""
        return {"his": self.modes, **{n: e.modes for n, e in self.equivalents.items()}}

    @property
    def warnings(self) -> list:
        """One line per missing equivalent."""
        return [f"{n} left out: {why}" for n, why in self.errors.items()]

    def resonances(self) -> dict:
        """{vehicle name: [f_n of each mode, Hz]}: breakpoints for quadrature."""
        return {n: [m.f_hz for m in mo] for n, mo in self.all_modes.items()}

    def as_dict(self) -> dict:
        """The JSON form of ``hisride modes --json``: a missing equivalent is
        ``null`` with a sibling ``"<name>_error"``."""
        out = {"his": self.modes.as_dict()}
        for name in EQUIVALENTS:
            eq = getattr(self, name)
            if eq is None:
                out[name] = None
                out[f"{name}_error"] = self.errors.get(name, "not built")
            else:
                out[name] = {"k": eq.k, "c": eq.c, "modes": eq.modes.as_dict()}
        return out


def fleet(v: Vehicle, method: str = "exact", systems: dict | None = None) -> Fleet:
    """``v`` and its equivalent conventional cars, with their modes.

    Parameters
    ----------
    v : Vehicle
    method : {"exact", "ss"}
        ``"exact"``: roots of the exact det D(s); ``"ss"``: poles of the LTI
        models (:func:`lti_modes`), the equivalents then matching the LTI
        eigenvalues of the HIS car.
    systems : dict, optional
        {"his" | "equivalent_bounce" | "equivalent_roll": LTI model} to reuse
        with ``method="ss"``.

    Notes
    -----
    An equivalent that cannot be built (:class:`ConvergenceError` from
    :func:`equivalent`) is left out and its reason kept in
    :attr:`Fleet.errors`; the HIS car's own modes must exist.
    """
    _check_vehicle(v)
    if method not in ("exact", "ss"):
        raise ParameterError("method", method, "must be 'exact' or 'ss'")
    if systems is not None and not isinstance(systems, dict):
        raise ParameterError("systems", systems, "must be a dict of LTI models")
    systems = systems or {}
    modes = exact_modes(v) if method == "exact" else lti_modes(v, systems.get("his"))
    found, errors = {}, {}
    for name in EQUIVALENTS:
        mode = name[len("equivalent_"):]
        try:
            eq = equivalent(v, mode, modes[mode].pole)
            if method == "ss":
                eq = replace(eq, modes=lti_modes(eq.vehicle, systems.get(name)))
            found[name] = eq
        except (ConvergenceError, ModelError, np.linalg.LinAlgError) as err:
            errors[name] = str(err)
    return Fleet(v, modes, found.get("equivalent_bounce"), found.get("equivalent_roll"), errors)
