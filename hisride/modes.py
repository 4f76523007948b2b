"""Modes of the half-cars and the two 'equivalent' conventional cars.

Exact modes of the HIS car are the roots of det D(s) = 0, D(s) the exact
(irrational) dynamic stiffness of :func:`hisride.vehicle.dynamic_stiffness`.
They are found per mode in two stages:

1. a fixed-point start: the quadratic eigenproblem with the HIS stiffness
   frozen at the current modal frequency, K + Re K_his(j w) and
   C + Im K_his(j w) / w, solved and re-solved at the new frequency (the
   classic iteration for frequency-dependent stiffness);
2. Newton's method on det D(s) with a central-difference derivative
   (D is holomorphic in s), to machine precision.

Labels come from the mode shapes by a one-to-one assignment (Hungarian
method) on kinetic-energy fractions, so no root carries two labels:
``bounce`` (body heave), ``roll`` (body roll), ``hop_bounce`` (wheels in
phase) and ``hop_roll`` (wheels in anti-phase).

The equivalent cars (seed paper, "System description", steps 1-4) keep the
masses and tyres and replace springs and cylinders by one spring k_e and one
damper c_e per side, chosen so that their bounce (resp. roll) eigenvalue
equals the HIS car's.  For a target eigenvalue lambda the conventional
dynamic stiffness is A0 + kappa L^T L with kappa = k_e + lambda c_e; since
L^T L has rank 2, det is a quadratic in kappa, solved in closed form, then
polished by Newton's method on the eigenvalue residual.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import linalg
from scipy.optimize import linear_sum_assignment

from .errors import ConvergenceError, ParameterError
from .hydraulics.network import his_stiffness
from .mechanics import DOFS, damping_matrix, mass_matrix, stiffness_matrix, strut_rows
from .params import Vehicle
from .vehicle import dynamic_stiffness

__all__ = ["MODE_LABELS", "Mode", "Modes", "Equivalent", "label_shapes",
           "conventional_modes", "exact_modes", "equivalent", "equivalents"]

MODE_LABELS = ("bounce", "roll", "hop_bounce", "hop_roll")


@dataclass(frozen=True)
class Mode:
    """One mode of vibration.

    Attributes
    ----------
    label : str
        One of :data:`MODE_LABELS`, or ``"hydraulic"`` for the fast poles of
        the hydraulic states of an LTI model.
    pole : complex
        The eigenvalue s = -zeta w_n + j w_d [rad/s].
    shape : ndarray of complex, shape (4,)
        Mode shape in Y = [y_wl, y_wr, y, theta], largest |entry| = 1.
    """

    label: str
    pole: complex
    shape: np.ndarray = field(repr=False, compare=False)

    @property
    def f_hz(self) -> float:
        """Undamped natural frequency |s| / (2 pi) [Hz]."""
        return abs(self.pole) / (2 * np.pi)

    @property
    def zeta(self) -> float:
        """Damping ratio -Re(s) / |s| [-]."""
        return -self.pole.real / abs(self.pole)

    @property
    def f_damped_hz(self) -> float:
        """Damped natural frequency Im(s) / (2 pi) [Hz]."""
        return abs(self.pole.imag) / (2 * np.pi)

    def as_dict(self) -> dict:
        """{"f_hz": .., "zeta": ..}: the JSON form of the CLI."""
        return {"f_hz": self.f_hz, "zeta": self.zeta}


@dataclass(frozen=True)
class Modes:
    """The four structural modes of a half-car (plus any extra poles).

    Attributes
    ----------
    bounce, roll, hop_bounce, hop_roll : Mode
    extra : tuple of Mode
        Poles that are not structural modes (e.g. hydraulic ones of an LTI model).
    """

    bounce: Mode
    roll: Mode
    hop_bounce: Mode
    hop_roll: Mode
    extra: tuple = ()

    def __getitem__(self, label: str) -> Mode:
        if label not in MODE_LABELS:
            raise KeyError(label)
        return getattr(self, label)

    def __iter__(self):
        return (getattr(self, k) for k in MODE_LABELS)

    def as_dict(self) -> dict:
        """{label: {"f_hz": .., "zeta": ..}} for the four structural modes."""
        return {m.label: m.as_dict() for m in self}


def _normalise(shape) -> np.ndarray:
    shape = np.asarray(shape, dtype=complex)
    return shape / shape[np.argmax(np.abs(shape))]


def _energy_scores(v: Vehicle, shapes: np.ndarray) -> np.ndarray:
    """Kinetic-energy fractions per label, shape (n, 4), for shapes (n, 4)."""
    shapes = np.atleast_2d(shapes)
    mu = 0.5 * (v.left.unsprung_mass + v.right.unsprung_mass)
    wl, wr, y, th = shapes.T
    parts = np.stack([v.body.mass * abs(y) ** 2,
                      v.body.roll_inertia * abs(th) ** 2,
                      2 * mu * abs(0.5 * (wl + wr)) ** 2,
                      2 * mu * abs(0.5 * (wl - wr)) ** 2], axis=1)
    return parts / parts.sum(axis=1, keepdims=True)


def label_shapes(v: Vehicle, shapes) -> np.ndarray:
    """Assign each label of :data:`MODE_LABELS` to one distinct shape.

    Parameters
    ----------
    v : Vehicle
        Supplies the masses that weight the energy fractions.
    shapes : array_like, shape (n, 4), n >= 4
        Candidate mode shapes in Y coordinates.

    Returns
    -------
    ndarray of int, shape (4,)
        Index into ``shapes`` for bounce, roll, hop_bounce, hop_roll.
    """
    scores = _energy_scores(v, shapes)
    if scores.shape[0] < 4:
        raise ConvergenceError(f"need at least 4 mode shapes to label, got {scores.shape[0]}")
    rows, cols = linear_sum_assignment(-scores)
    out = np.empty(4, dtype=int)
    out[cols] = rows
    return out


def _qep(m, c, k):
    """Eigenvalues and displacement eigenvectors of s^2 M + s C + K."""
    n = m.shape[0]
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
    lam, vec = linalg.eig(a)
    return lam, vec[:n].T


def conventional_modes(v: Vehicle) -> Modes:
    """Exact modes of a car without hydraulics (a quadratic eigenproblem).

    Raises
    ------
    ParameterError
        If ``v`` carries hydraulics (use :func:`exact_modes`).
    """
    if v.hydraulics is not None:
        raise ParameterError("vehicle.hydraulics", "present", "must be None for conventional_modes")
    return _modes_from_qep(v, mass_matrix(v), damping_matrix(v), stiffness_matrix(v))


def _modes_from_qep(v, m, c, k, force=None) -> Modes:
    lam, shapes = _qep(m, c, k)
    # One eigenvalue per mode: the upper half-plane (or, for an overdamped
    # mode, the real eigenvalue closer to the origin, picked by the labelling).
    keep = lam.imag >= -1e-9 * np.abs(lam)
    lam, shapes = lam[keep], shapes[keep]
    if force is None:
        idx = label_shapes(v, shapes)
    else:  # (label, eigenvalue): that eigenvalue must carry that label
        scores = _energy_scores(v, shapes)
        scores[int(np.argmin(np.abs(lam - force[1]))), MODE_LABELS.index(force[0])] = 10.0
        rows, cols = linear_sum_assignment(-scores)
        idx = np.empty(4, dtype=int)
        idx[cols] = rows
    return Modes(*(Mode(lbl, complex(lam[i]), _normalise(shapes[i]))
                   for lbl, i in zip(MODE_LABELS, idx)))


def _newton_root(v: Vehicle, s0: complex, found=(), tol: float = 1e-13,
                 max_iter: int = 80) -> complex:
    """Newton on det D(s), deflated by the roots already ``found``.

    Deflation, det D(s) / prod(s - r_k), keeps the iteration from falling
    back into a known root when two modes are close (the two wheel-hop modes).
    """
    s = complex(s0)
    found = np.asarray(found, dtype=complex)
    found = np.concatenate([found, found.conj()])   # a found root's conjugate is found too

    def g(x):
        return np.linalg.det(dynamic_stiffness(v, x)) / \
            np.prod(x[:, None] - found[None, :], axis=1)

    for _ in range(max_iter):
        h = 1e-6 * abs(s)
        val = g(np.array([s, s + h, s - h]))
        deriv = (val[1] - val[2]) / (2 * h)
        if deriv == 0 or not np.isfinite(deriv):
            break
        step = val[0] / deriv
        # Damp wild steps: a root is never further away than the mode's |s|.
        if abs(step) > 0.5 * abs(s):
            step *= 0.5 * abs(s) / abs(step)
        s -= step
        if abs(step) <= tol * abs(s):
            return s.conjugate() if s.imag < 0 else s   # roots come in conjugate pairs
    raise ConvergenceError(f"Newton iteration on det D(s) did not converge from s0 = {s0:.6g} "
                           f"(last s = {s:.6g} rad/s)")


def _frozen_qep(v: Vehicle, omega: float):
    """QEP matrices with the HIS stiffness frozen at frequency ``omega`` [rad/s]."""
    m, c, k = mass_matrix(v), damping_matrix(v), stiffness_matrix(v)
    if omega <= 0:
        kh = his_stiffness(v.hydraulics, v.body.half_spacing, [0.0])[0].real
        w = 1e-3
        ch = his_stiffness(v.hydraulics, v.body.half_spacing, [1j * w])[0].imag / w
    else:
        khs = his_stiffness(v.hydraulics, v.body.half_spacing, [1j * omega])[0]
        kh, ch = khs.real, khs.imag / omega
    return m, c + ch, k + kh


def _frozen_starts(v: Vehicle) -> dict:
    """Starts from the frozen-stiffness QEP iteration."""
    starts = {}
    static = _modes_from_qep(v, *_frozen_qep(v, 0.0))
    for label in MODE_LABELS:
        guess = static[label].pole
        for _ in range(4):
            guess = _modes_from_qep(v, *_frozen_qep(v, abs(guess)))[label].pole
        starts[label] = guess
    return starts


def _lti_starts(v: Vehicle) -> dict | None:
    """Starts from the structural poles of the LTI model (None if it cannot be built)."""
    try:
        return {m.label: m.pole for m in lti_modes(v)}
    except (ConvergenceError, ArithmeticError, np.linalg.LinAlgError):
        return None


def exact_modes(v: Vehicle, starts: dict | None = None) -> Modes:
    """Exact complex modes of a half-car (with or without HIS).

    Parameters
    ----------
    v : Vehicle
    starts : dict, optional
        {label: s0} starting guesses [rad/s]; each root keeps the label of its
        start.  By default the structural poles of the LTI model
        (:func:`lti_modes`, within 0.5 % of the roots in the band), or, if
        they cannot be found, the frozen-stiffness QEP iteration, whose roots
        are then labelled by their shapes.

    Returns
    -------
    Modes
        Poles with |det D(s)| below 1e-10 of Hadamard's bound.

    Raises
    ------
    ConvergenceError
        If an iteration fails or two labels converge to the same root.
    """
    if v.hydraulics is None:
        return conventional_modes(v)
    relabel = False
    if starts is None:
        starts = _lti_starts(v)
        if starts is None:
            # QEP labels can swap between close modes: label the roots by shape below
            starts, relabel = _frozen_starts(v), True
    roots: list = []
    for label in MODE_LABELS:
        s0, rejected = complex(starts[label]), []
        for _ in range(4):
            root = _newton_root(v, s0, found=roots + rejected)
            # An oscillatory start that lands on a real root has found one of the
            # hydraulic relaxations: deflate it and search again.
            if abs(s0.imag) > 1e-3 * abs(s0) and abs(root.imag) <= 1e-9 * abs(root):
                rejected.append(root)
                continue
            break
        roots.append(root)
    shapes = []
    for s in roots:
        d = dynamic_stiffness(v, [s])[0]
        det, bound = np.linalg.det(d), np.prod(np.linalg.norm(d, axis=1))
        if abs(det) > 1e-10 * bound:
            raise ConvergenceError(f"root s = {s:.6g} rad/s leaves |det D| / bound = "
                                   f"{abs(det) / bound:.2e} > 1e-10")
        shapes.append(np.linalg.svd(d)[2][-1].conj())
    for i in range(4):
        for j in range(i):
            if abs(roots[i] - roots[j]) <= 1e-6 * abs(roots[i]):
                raise ConvergenceError(f"modes {MODE_LABELS[j]!r} and {MODE_LABELS[i]!r} "
                                       f"converged to the same root {roots[i]:.6g} rad/s")
    idx = label_shapes(v, np.array(shapes)) if relabel else range(4)
    return Modes(*(Mode(lbl, complex(roots[i]), _normalise(shapes[i]))
                   for lbl, i in zip(MODE_LABELS, idx)))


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
    return v.conventional(k, c, name=f"equivalent_{mode}")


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
        Relative eigenvalue residual to reach.

    Raises
    ------
    ConvergenceError
        When no positive (k_e, c_e) reproduces the target as the ``mode``
        eigenvalue of the conventional car.
    """
    if mode not in ("bounce", "roll"):
        raise ParameterError("mode", mode, "must be 'bounce' or 'roll'")
    if target is None:
        target = exact_modes(v)[mode].pole
    lam = complex(target)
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
        tried.append((k_e, c_e))
        if not (k_e > 0 and c_e >= 0):
            continue
        k_e, c_e, res, shape = _polish(v, mode, lam, k_e, c_e, tol)
        if res > tol or not _is_body_mode(v, shape, mode):
            continue
        if best is None or res < best[2]:
            best = (k_e, c_e, res)
    if best is None:
        raise ConvergenceError(
            f"no conventional car has a {mode} mode at {lam:.6g} rad/s with "
            f"k_e > 0, c_e >= 0 (candidates (k_e, c_e) = "
            + ", ".join(f"({k:.4g}, {c:.4g})" for k, c in tried) + ")")
    k_e, c_e, res = best
    car = _conventional(v, k_e, c_e, mode)
    modes = _modes_from_qep(car, mass_matrix(car), damping_matrix(car), stiffness_matrix(car),
                            force=(mode, lam))
    return Equivalent(mode, car, k_e, c_e, lam, modes, res)


_PARTNER = {"bounce": "hop_bounce", "roll": "hop_roll"}


def _is_body_mode(v: Vehicle, shape, mode: str) -> bool:
    """True when the shape is more ``mode`` (body) than its wheel-hop partner."""
    scores = _energy_scores(v, shape[None, :])[0]
    return scores[MODE_LABELS.index(mode)] > scores[MODE_LABELS.index(_PARTNER[mode])]


def _nearest_eigen(v, mode, k, c, lam):
    car = _conventional(v, k, c, mode)
    eig, shapes = _qep(mass_matrix(car), damping_matrix(car), stiffness_matrix(car))
    i = int(np.argmin(np.abs(eig - lam)))
    return eig[i], shapes[i]


def _polish(v, mode, lam, k_e, c_e, tol, max_iter=8):
    """Newton on (k_e, c_e) for the car's eigenvalue nearest to ``lam``.

    Returns (k_e, c_e, relative residual, eigenvector)."""
    p, shape = _nearest_eigen(v, mode, k_e, c_e, lam)
    res = abs(p - lam) / abs(lam)
    for _ in range(max_iter):
        if res <= tol * 1e-2:
            break
        hk, hc = 1e-6 * k_e, 1e-6 * max(c_e, 1.0)
        dk = (_nearest_eigen(v, mode, k_e + hk, c_e, lam)[0] - p) / hk
        dc = (_nearest_eigen(v, mode, k_e, c_e + hc, lam)[0] - p) / hc
        jac = np.array([[dk.real, dc.real], [dk.imag, dc.imag]])
        try:
            step = np.linalg.solve(jac, [lam.real - p.real, lam.imag - p.imag])
        except np.linalg.LinAlgError:
            break
        k_new, c_new = k_e + step[0], max(c_e + step[1], 0.0)
        if not k_new > 0:
            break
        p_new, shape_new = _nearest_eigen(v, mode, k_new, c_new, lam)
        res_new = abs(p_new - lam) / abs(lam)
        if res_new >= res:
            break
        k_e, c_e, p, res, shape = k_new, c_new, p_new, res_new, shape_new
    return k_e, c_e, res, shape


def equivalents(v: Vehicle, modes: Modes | None = None) -> dict:
    """Both equivalent cars: {"equivalent_bounce": Equivalent, "equivalent_roll": Equivalent}."""
    modes = exact_modes(v) if modes is None else modes
    return {f"equivalent_{m}": equivalent(v, m, modes[m].pole) for m in ("bounce", "roll")}


@dataclass(frozen=True)
class Fleet:
    """The three vehicles of the study: the HIS car and its two equivalents.

    Attributes
    ----------
    his : Vehicle
        The subject car (normally with hydraulics).
    modes : Modes
        Its exact modes.
    equivalent_bounce, equivalent_roll : Equivalent
    """

    his: Vehicle
    modes: Modes
    equivalent_bounce: Equivalent
    equivalent_roll: Equivalent

    @property
    def vehicles(self) -> dict:
        """{"his": .., "equivalent_bounce": .., "equivalent_roll": ..} as Vehicles."""
        return {"his": self.his, "equivalent_bounce": self.equivalent_bounce.vehicle,
                "equivalent_roll": self.equivalent_roll.vehicle}

    @property
    def all_modes(self) -> dict:
        """{vehicle name: Modes} of the three vehicles."""
        return {"his": self.modes, "equivalent_bounce": self.equivalent_bounce.modes,
                "equivalent_roll": self.equivalent_roll.modes}

    def resonances(self) -> dict:
        """{vehicle name: [f_n of each mode, Hz]}: breakpoints for quadrature."""
        return {n: [m.f_hz for m in mo] for n, mo in self.all_modes.items()}

    def as_dict(self) -> dict:
        """The JSON form of ``hisride modes --json``."""
        out = {"his": self.modes.as_dict()}
        for name in ("equivalent_bounce", "equivalent_roll"):
            eq = getattr(self, name)
            out[name] = {"k": eq.k, "c": eq.c, "modes": eq.modes.as_dict()}
        return out


def fleet(v: Vehicle, method: str = "exact", systems: dict | None = None) -> Fleet:
    """``v`` and its two equivalent conventional cars, with their modes.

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
    """
    if method == "exact":
        modes = exact_modes(v)
        eq = equivalents(v, modes)
    elif method == "ss":
        from dataclasses import replace
        systems = systems or {}
        modes = lti_modes(v, systems.get("his"))
        eq = {n: replace(e, modes=lti_modes(e.vehicle, systems.get(n)))
              for n, e in equivalents(v, modes).items()}
    else:
        raise ParameterError("method", method, "must be 'exact' or 'ss'")
    return Fleet(v, modes, eq["equivalent_bounce"], eq["equivalent_roll"])


def lti_modes(v: Vehicle, sys=None, branches: int | None = None,
              segments: int | None = None) -> Modes:
    """Modes of the LTI model from its poles (``control.poles`` / eig of A).

    The four structural modes are picked among the oscillatory poles by their
    eigenvectors: each pole scores, per label, the product of (a) the share
    of its kinetic energy that is in the car's masses rather than in the
    fluid's branch flows and (b) the label's kinetic-energy fraction of the
    mode shape (as in :func:`label_shapes`); a one-to-one assignment then
    picks the best pole per label.  All other poles are returned in
    ``extra``, labelled ``"hydraulic"``.

    Parameters
    ----------
    v : Vehicle
    sys : control.StateSpace, optional
        From :func:`hisride.lti`; built here with ``branches`` and ``segments``
        if omitted (a given ``sys`` must have been built with the same order).
    branches, segments : int, optional
        Pipe model order (defaults of :mod:`hisride.hydraulics.rational`).

    Raises
    ------
    ParameterError
        If ``sys`` was built with another pipe model order than
        ``branches``/``segments`` (its flow states would be misread).
    """
    from .hydraulics.rational import (DEFAULT_BRANCHES, DEFAULT_SEGMENTS, FLOW_UNIT,
                                      branch_inertances)
    from .statespace import lti
    branches = DEFAULT_BRANCHES if branches is None else branches
    segments = DEFAULT_SEGMENTS if segments is None else segments
    sys = lti(v, branches=branches, segments=segments) if sys is None else sys
    a = np.asarray(sys.A)
    lam, vec = np.linalg.eig(a)
    c = np.asarray(sys.C)
    out = sys.output_labels
    shapes = (c[[out.index(d) for d in DOFS]] @ vec).T
    rates = (c[[out.index(f"{d}dot" if d == "theta" else f"ydot{d[1:]}") for d in DOFS]]
             @ vec).T
    masses = np.diag(mass_matrix(v))
    kin_mech = np.sum(masses * np.abs(rates) ** 2, axis=1)
    kin_fluid = np.zeros(lam.size)
    if v.hydraulics is not None:
        inertance = branch_inertances(v.hydraulics, branches, segments)
        index = {label[len("his_"):]: i for i, label in enumerate(sys.state_labels)
                 if label.startswith("his_")}
        flows = {k for k in index if k.rsplit("_", 1)[-1].startswith("q")}
        if flows != set(inertance):
            raise ParameterError("sys", sys.name, f"has {len(flows)} fluid-flow states; the "
                                 f"pipe model with branches={branches}, segments={segments} "
                                 f"has {len(inertance)}: pass the order sys was built with")
        for key, lk in inertance.items():
            kin_fluid += lk * np.abs(FLOW_UNIT * vec[index[key]]) ** 2
    share = kin_mech / np.maximum(kin_mech + kin_fluid, np.finfo(float).tiny)
    osc = np.where(lam.imag > 1e-9 * np.abs(lam))[0]
    if osc.size < 4:
        raise ConvergenceError(f"the LTI model has {osc.size} oscillatory poles; "
                               "4 structural modes are needed")
    scores = share[osc, None] * _energy_scores(v, shapes[osc])
    rows, cols = linear_sum_assignment(-scores)
    picked = {MODE_LABELS[cl]: osc[r] for r, cl in zip(rows, cols)}
    structural = [Mode(lbl, complex(lam[picked[lbl]]), _normalise(shapes[picked[lbl]]))
                  for lbl in MODE_LABELS]
    used = set(picked.values())
    extra = tuple(Mode("hydraulic", complex(lam[i]), shapes[i])
                  for i in np.argsort(np.abs(lam))
                  if i not in used and lam[i].imag >= 0)
    return Modes(*structural, extra=extra)
