"""Roots: exact modes of det D(s) = 0, and modes of LTI models from their poles.

Exact modes of an HIS car are the roots of det D(s) = 0, D(s) the exact
(irrational) dynamic stiffness of :func:`hisride.vehicle.dynamic_stiffness`:

1. candidates: the oscillatory poles of the rational LTI model
   (:func:`hisride.statespace.assemble` at the default order), or, if no LTI
   model can be built, the frozen-stiffness iteration (the quadratic
   eigenproblem with K_his frozen at the current modal frequency, re-solved
   at the new frequency);
2. each candidate polished by Newton's method on det D(s), deflated by the
   roots already found, to machine precision;
3. the roots labelled by their modal participation
   (:mod:`hisride.modes.identify`), the same rule that labels LTI poles.

Conventional cars have no hydraulics: their modes are the eigenvalues of the
mechanical state-space block (an exact quadratic eigenproblem).
"""

from __future__ import annotations

import numpy as np

from ..errors import ConvergenceError, ModelError, ParameterError
from ..car.params import Car
from ..mechanics import DOFS, damping_matrix, mass_matrix, stiffness_matrix
from ..params import Vehicle
from ..vehicle import check_vehicle, dynamic_stiffness, his_matrix, road_forcing
from .identify import MODE_LABELS, Modes, assign, build_modes, frame, participation

__all__ = ["conventional_modes", "exact_modes", "lti_modes", "exact_residues", "lti_residues"]

#: Most candidate roots polished per car (the structural ones come first).
MAX_CANDIDATES = 12


_check_vehicle = check_vehicle


def lti_residues(sys, dofs=DOFS, inputs=("xi_l", "xi_r")):
    """Poles, residues of T and mode shapes of an LTI model from :func:`hisride.lti`
    (``dofs``, ``inputs``: the output and input names of T; a Car's are its
    :attr:`~hisride.car.Car.dofs` and ``xi_<corner>``).

    Returns
    -------
    poles : ndarray of complex, shape (n,)
    residues : ndarray of complex, shape (n, 4, 2)
        Residue of the road-height -> DOF transfer (rows ``DOFS``, columns
        ``xi_l, xi_r``) at each pole, C v_k w_k^H B with w_k^H v_k = 1.
    shapes : ndarray of complex, shape (n, 4)
        The eigenvectors seen in the DOF outputs.
    """
    a, b, c = (np.asarray(x) for x in (sys.A, sys.B, sys.C))
    try:
        rows = [sys.output_labels.index(d) for d in dofs]
        cols = [sys.input_labels.index(n) for n in inputs]
    except ValueError:
        raise ParameterError("sys", getattr(sys, "name", sys),
                             f"must have outputs {', '.join(dofs)} and inputs "
                             f"{', '.join(inputs)} (a system from hisride.lti)") from None
    lam, vec = np.linalg.eig(a)
    left = np.linalg.solve(vec, b[:, cols])           # rows: w_k^H B
    shapes = (c[rows] @ vec).T
    residues = shapes[:, :, None] * left[:, None, :]
    return lam, residues, shapes


def _dstiff_derivative(v: Vehicle, s: complex) -> np.ndarray:
    """D'(s) by a central difference (D is holomorphic in s)."""
    h = 1e-6 * abs(s)
    d = dynamic_stiffness(v, [s + h, s - h])
    return (d[0] - d[1]) / (2 * h)


def exact_residues(v: Vehicle, roots):
    """Residues of T = D^-1 F and mode shapes at exact roots of det D.

    R = v (u^T F(s)) / (u^T D'(s) v), v and u the right and left null vectors
    of D(s) (from its SVD).

    Returns
    -------
    residues : ndarray of complex, shape (n, 4, 2)
    shapes : ndarray of complex, shape (n, 4)
    """
    roots = np.atleast_1d(np.asarray(roots, dtype=complex))
    n_dof, n_in = road_forcing(v, [1.0]).shape[1:]
    res = np.empty((roots.size, n_dof, n_in), dtype=complex)
    shapes = np.empty((roots.size, n_dof), dtype=complex)
    for k, s in enumerate(roots):
        d = dynamic_stiffness(v, [s])[0]
        u_mat, _, vh = np.linalg.svd(d)
        right, left = vh[-1].conj(), u_mat[:, -1].conj()
        denom = left @ _dstiff_derivative(v, s) @ right
        res[k] = np.outer(right, left @ road_forcing(v, [s])[0]) / denom
        shapes[k] = right
    return res, shapes


def _label(v: Vehicle, poles, residues, shapes, extra_idx=None) -> Modes:
    scores = participation(v, poles, residues, shapes)
    labels = frame(v).labels if isinstance(v, Car) else None
    return build_modes(poles, shapes, assign(scores), extra_idx, labels)


def conventional_modes(v: Vehicle) -> Modes:
    """Exact modes of a car without hydraulics (eigenvalues of its mechanics).

    Overdamped modes are real pole pairs; every pole of the upper half-plane
    (real ones included) is a candidate.

    Raises
    ------
    ParameterError
        If ``v`` carries hydraulics (use :func:`exact_modes`).
    """
    from ..mechanics import mechanical_block
    _check_vehicle(v)
    if v.hydraulics is not None:
        raise ParameterError("vehicle.hydraulics", "present", "must be None for conventional_modes")
    lam, res, shapes = lti_residues(mechanical_block(v))
    keep = np.where(lam.imag >= -1e-9 * np.abs(lam))[0]
    return _label(v, lam[keep], res[keep], shapes[keep])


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
        with np.errstate(all="ignore"):   # a wandering iterate is caught just below
            val = g(np.array([s, s + h, s - h]))
        deriv = (val[1] - val[2]) / (2 * h)
        if deriv == 0 or not np.all(np.isfinite(val)) or not np.isfinite(deriv) \
                or abs(s) > 100 * abs(s0):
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
    w = omega if omega > 0 else 1e-3
    khs = his_matrix(v, [1j * w])[0]
    kh = his_matrix(v, [0.0])[0].real if omega <= 0 else khs.real
    return m, c + khs.imag / w, k + kh


def _qep_eigenvalues(m, c, k) -> np.ndarray:
    n = m.shape[0]
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
    lam = np.linalg.eigvals(a)
    return lam[lam.imag > 1e-9 * np.abs(lam)]


def frozen_starts(v: Vehicle) -> list:
    """Candidate roots from the frozen-stiffness iteration (four sweeps per root)."""
    starts = []
    for guess in _qep_eigenvalues(*_frozen_qep(v, 0.0)):
        for _ in range(4):
            lam = _qep_eigenvalues(*_frozen_qep(v, abs(guess)))
            guess = lam[np.argmin(np.abs(lam - guess))]
        starts.append(complex(guess))
    return starts


def _start_system(v: Vehicle):
    """The unchecked LTI model at the default order: its poles only start the search."""
    if isinstance(v, Car):
        from ..car.lti import car_lti
        from ..hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS
        return car_lti(v, DEFAULT_BRANCHES, DEFAULT_SEGMENTS)
    from ..statespace import assemble
    return assemble(v)


def _signals(v) -> tuple:
    """(DOF names, road-height input names) of T for a Vehicle or a Car."""
    if isinstance(v, Car):
        return v.dofs, tuple(f"xi_{c}" for c in v.corner_names)
    return DOFS, ("xi_l", "xi_r")


def lti_starts(v: Vehicle) -> tuple | None:
    """Candidate roots from the LTI model's poles, or None if it cannot be built.

    Returns
    -------
    (oscillatory, real) : two lists of complex
        The oscillatory poles, the structural ones first, then the hydraulic
        ones up to twice the highest structural frequency (the rest are the
        LTI model's fast poles); and the real poles in order of |s|.
    """
    try:
        lam, res, shapes = lti_residues(_start_system(v), *_signals(v))
    except (ConvergenceError, ModelError, ArithmeticError, np.linalg.LinAlgError):
        return None
    is_real = np.abs(lam.imag) <= 1e-9 * np.abs(lam)
    real = [complex(x) for x in sorted(lam[is_real], key=abs)]
    osc = np.where(lam.imag > 1e-9 * np.abs(lam))[0]
    lam, res, shapes = lam[osc], res[osc], shapes[osc]
    if osc.size < len(frame(v).labels):
        return [complex(x) for x in sorted(lam, key=abs)], real
    picked = assign(participation(v, lam, res, shapes))
    top = 2 * np.abs(lam[picked]).max()
    rest = [i for i in np.argsort(np.abs(lam)) if i not in set(picked) and abs(lam[i]) <= top]
    return [complex(lam[i]) for i in list(picked) + rest], real


def _polish(v: Vehicle, starts, required: int, roots=None) -> list:
    """Newton from each start; the first ``required`` must succeed, the rest may fail.

    Real starts look for real roots (an overdamped mode); an oscillatory start
    that lands on a real root is deflated and searched again.  ``roots``: roots
    already found (deflated, and extended in place)."""
    roots = [] if roots is None else roots
    for n, s0 in enumerate(starts):
        if abs(complex(s0).imag) <= 1e-9 * abs(s0):
            try:
                r = _newton_root(v, complex(s0).real, found=roots)
                # a real start may still land on an oscillatory root: keep it as found
                roots.append(complex(r.real) if abs(r.imag) <= 1e-9 * abs(r) else r)
            except ConvergenceError:
                if n < required:
                    raise
            continue
        s0, rejected, root = complex(s0), [], None
        for _ in range(4):
            try:
                cand = _newton_root(v, s0, found=roots + rejected)
            except ConvergenceError:
                if n < required:
                    raise
                break
            # An oscillatory start that lands on a real root has found one of the
            # hydraulic relaxations: deflate it and search again.
            if abs(cand.imag) <= 1e-9 * abs(cand):
                rejected.append(cand)
                continue
            root = cand
            break
        if root is None:
            if n < required:
                raise ConvergenceError(f"the search from s0 = {s0:.6g} rad/s found only "
                                       "real (hydraulic) roots")
            continue
        roots.append(root)
    return roots


def _residual(v, s) -> float:
    """|det D(s)| over Hadamard's bound (the product of D's row norms)."""
    d = dynamic_stiffness(v, [s])[0]
    return float(abs(np.linalg.det(d)) / np.prod(np.linalg.norm(d, axis=1)))


def _check_roots(v: Vehicle, roots) -> None:
    for s in roots:
        r = _residual(v, s)
        if not r <= 1e-10:
            raise ConvergenceError(f"root s = {s:.6g} rad/s leaves |det D| / bound = "
                                   f"{r:.2e} > 1e-10")
    for i in range(len(roots)):
        for j in range(i):
            if abs(roots[i] - roots[j]) <= 1e-6 * abs(roots[i]):
                raise ConvergenceError(f"two searches converged to the same root "
                                       f"{roots[i]:.6g} rad/s")


def exact_modes(v: Vehicle, starts: dict | None = None) -> Modes:
    """Exact complex modes of a half-car (with or without HIS).

    Parameters
    ----------
    v : Vehicle
    starts : dict, optional
        {label: s0} starting guesses [rad/s]; each root keeps the label of its
        start.  By default every oscillatory pole of the LTI model (or, if no
        LTI model can be built, the frozen-stiffness iteration) is polished and
        the roots are labelled by modal participation
        (:mod:`hisride.modes.identify`); roots that carry no structural
        response are returned in ``extra`` as ``"hydraulic"`` modes.

    Returns
    -------
    Modes
        Poles with |det D(s)| below 1e-10 of Hadamard's bound.

    Raises
    ------
    ConvergenceError
        If an iteration fails, fewer than four oscillatory roots are found or
        two searches converge to the same root.
    """
    if not isinstance(v, Car):
        _check_vehicle(v)
    try:
        # Wandering iterates may overflow the pipe chains: every root returned
        # passes the |det D| check, so the floating-point flags are not needed.
        with np.errstate(all="ignore"):
            return _exact_modes(v, starts)
    except np.linalg.LinAlgError as err:
        raise ConvergenceError(f"the mode search of {v.name!r} failed in linear algebra "
                               f"({err})") from None


def _car_modes(car: Car):
    """Exact modes of a :class:`~hisride.car.Car`: roots of det D(s) polished
    from the poles of its LTI model (the frozen-stiffness iteration if none can
    be built); a conventional car's are the eigenvalues of its mechanics."""
    n_labels = len(frame(car).labels)
    if car.hydraulics is None:
        # the eigenvalues of the mechanics are exact; their eigenvectors separate
        # repeated modes (identical, decoupled axles), which a root search cannot
        from ..car.statespace import mechanical_block
        lam, res, shapes = lti_residues(mechanical_block(car), *_signals(car))
        keep = np.where(lam.imag >= -1e-9 * np.abs(lam))[0]
        return _label(car, lam[keep], res[keep], shapes[keep])
    else:
        starts = lti_starts(car)
        cands, real = (frozen_starts(car), []) if starts is None else starts
        roots = _polish(car, cands[:2 * MAX_CANDIDATES], required=0)
        if len(roots) < n_labels and real:
            # an overdamped structural mode is a real root: the real poles start it
            _polish(car, real[:MAX_CANDIDATES], required=0, roots=roots)
    # Starts beyond the structural ones are only candidates: a search that stalled
    # (next to a pole of the fluid's impedance) is dropped, not reported.
    roots = [r for r in roots if _residual(car, r) <= 1e-10]
    if len(roots) < n_labels:
        raise ConvergenceError(f"found {len(roots)} roots of det D(s); {n_labels} structural "
                               "modes are needed")
    _check_roots(car, roots)
    res, shapes = exact_residues(car, roots)
    return _label(car, np.array(roots), res, shapes)


def _exact_modes(v: Vehicle, starts) -> Modes:
    if isinstance(v, Car):
        if starts is not None:
            raise ParameterError("starts", starts, "is for half-cars only")
        return _car_modes(v)
    if v.hydraulics is None:
        return conventional_modes(v)
    if starts is not None:
        missing = [lbl for lbl in MODE_LABELS if lbl not in starts]
        if missing:
            raise ParameterError("starts", starts, f"must give a start for {', '.join(missing)}")
        roots = _polish(v, [starts[lbl] for lbl in MODE_LABELS], required=4)
        _check_roots(v, roots)
        _, shapes = exact_residues(v, roots)
        return build_modes(roots, shapes, range(4))
    starts = lti_starts(v)
    cands, real = (frozen_starts(v), []) if starts is None else starts
    # Any start may fail (a nearly real LTI pole can land on a hydraulic
    # relaxation); the labels are given to the roots that were found.
    roots = _polish(v, cands[:MAX_CANDIDATES], required=0)
    if len(roots) < 4 and real:
        # Fewer than four oscillatory roots: a structural mode is overdamped,
        # a real root; the LTI model's real poles are the starts.
        _polish(v, real[:MAX_CANDIDATES], required=0, roots=roots)
    if len(roots) < 4:
        raise ConvergenceError(f"found {len(roots)} roots of det D(s); "
                               "4 structural modes are needed")
    _check_roots(v, roots)
    res, shapes = exact_residues(v, roots)
    return _label(v, np.array(roots), res, shapes)


def lti_modes(v: Vehicle, sys=None, branches: int | None = None,
              segments: int | None = None) -> Modes:
    """Modes of an LTI model from its poles (eig of A), labelled like exact roots.

    Every oscillatory pole is a candidate; the four structural modes are
    picked by modal participation (:mod:`hisride.modes.identify`) and every
    other pole of the upper half-plane is returned in ``extra`` as
    ``"hydraulic"``.

    Parameters
    ----------
    v : Vehicle
    sys : control.StateSpace, optional
        From :func:`hisride.lti`; built here (``branches``, ``segments``,
        default: the self-sized order) if omitted.
    branches, segments : int, optional
        Pipe model order when ``sys`` is built here.
    """
    from ..statespace import lti
    if isinstance(v, Car):
        from ..car.lti import car_lti
        sys = car_lti(v, branches, segments) if sys is None else sys
        lam, res, shapes = lti_residues(sys, *_signals(v))
        keep = lam.imag >= -1e-9 * np.abs(lam)
        osc = np.where(lam.imag > 1e-9 * np.abs(lam))[0]
        if osc.size < len(frame(v).labels):
            osc = np.where(keep)[0]
        picked = osc[assign(participation(v, lam[osc], res[osc], shapes[osc]))]
        return build_modes(lam, shapes, picked, extra_idx=np.where(lam.imag >= 0)[0],
                           labels=frame(v).labels)
    _check_vehicle(v)
    if sys is None:
        order = {k: n for k, n in (("branches", branches), ("segments", segments))
                 if n is not None}
        sys = lti(v, **order)
    lam, res, shapes = lti_residues(sys)
    if v.hydraulics is None:
        keep = np.where(lam.imag >= -1e-9 * np.abs(lam))[0]
        return _label(v, lam[keep], res[keep], shapes[keep])
    osc = np.where(lam.imag > 1e-9 * np.abs(lam))[0]
    if osc.size < 4:   # an overdamped structural mode: the real poles are candidates
        osc = np.where(lam.imag >= -1e-9 * np.abs(lam))[0]
    picked = osc[assign(participation(v, lam[osc], res[osc], shapes[osc]))]
    upper = np.where(lam.imag >= 0)[0]
    return build_modes(lam, shapes, picked, extra_idx=upper)
