"""Which root is which mode: identification by modal participation.

A structural mode is the root that carries the corresponding response.  Near
a simple root s_k the displacement FRFs of eq. (5) behave as

    T(s) ~ R_k / (s - s_k),    R_k = v_k (u_k^T F(s_k)) / (u_k^T D'(s_k) v_k)

(v_k, u_k the right and left null vectors of D(s_k); for an LTI model
R_k = C v_k w_k^H B with w_k^H v_k = 1).  The resonant peak the mode puts
into a response is |R_k| / |Re s_k|.  hisride reads that peak in four
response coordinates, all in metres, each driven by the in-phase and the
anti-phase road input (the larger of the two):

* ``bounce``: body heave y;
* ``roll``: body roll as a displacement, b theta;
* ``hop_bounce``: the wheels in phase, (y_wl + y_wr) / 2;
* ``hop_roll``: the wheels in anti-phase, (y_wl - y_wr) / 2.

The fluid's inertia is counted in the wheel or body motion it rides with: a
wheel carrying the oil slug of a thin line is still a wheel-hop mode (the
first wave's kinetic-energy score, which counted only the car's masses,
gave that label to a fluid resonance at 160 Hz instead).

Each root scores, per label, ``share * strength``: the share of its
kinetic energy in that coordinate, the fluid's added mass included
(:func:`energy_shares`: what the mode moves), times its peak relative to the
largest peak any root puts in that coordinate (how much of that response it
carries); a root with under :data:`BODY_VISIBLE` of the largest body peak
cannot be a body mode.  A one-to-one assignment (Hungarian method)
maximises the product of the four scores, so no root carries two labels.  The same function
labels exact roots and LTI poles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import ConvergenceError

__all__ = ["MODE_LABELS", "Mode", "Modes", "CarModes", "Frame", "frame", "wheel_patterns",
           "axles_coupled", "peaks", "effective_mass", "energy_shares",
           "participation", "assign"]

MODE_LABELS = ("bounce", "roll", "hop_bounce", "hop_roll")
#: Smallest peak, relative to the largest, of a root that may carry a body label.
BODY_VISIBLE = 1e-2


@dataclass(frozen=True)
class Mode:
    """One mode of vibration.

    Attributes
    ----------
    label : str
        One of :data:`MODE_LABELS`, or ``"hydraulic"`` for a root that carries
        none of the structural responses (a mode of the fluid columns or, in an
        LTI model, a fast hydraulic pole).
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

    def __repr__(self) -> str:
        return (f"Mode({self.label!r}, f_n={self.f_hz:.4g} Hz, zeta={self.zeta:.3g}, "
                f"pole={self.pole:.6g})")


@dataclass(frozen=True)
class Modes:
    """The four structural modes of a half-car, plus the other roots found.

    Attributes
    ----------
    bounce, roll, hop_bounce, hop_roll : Mode
    extra : tuple of Mode
        Roots that are not structural modes, labelled ``"hydraulic"``,
        in order of |s|.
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

    @property
    def hydraulic(self) -> tuple:
        """The oscillatory non-structural roots (``extra`` with Im s > 0)."""
        return tuple(m for m in self.extra if m.pole.imag > 1e-9 * abs(m.pole))

    def as_dict(self) -> dict:
        """{label: {"f_hz": .., "zeta": ..}} for the four structural modes."""
        return {m.label: m.as_dict() for m in self}


@dataclass(frozen=True)
class CarModes:
    """The structural modes of any car, by label, plus the other roots found.

    Labels: the body's ``bounce``, ``roll``, ``pitch`` (those it has), then the
    wheel modes of :func:`wheel_patterns`; ``modes["roll"]`` or ``modes.roll``.

    Attributes
    ----------
    modes : tuple of Mode
        One per label, body first.
    extra : tuple of Mode
        Roots that are not structural modes (``"hydraulic"``), by |s|.
    """

    modes: tuple
    extra: tuple = ()

    @property
    def labels(self) -> tuple:
        return tuple(m.label for m in self.modes)

    def __getitem__(self, label: str) -> Mode:
        for m in self.modes:
            if m.label == label:
                return m
        raise KeyError(label)

    def __getattr__(self, label: str) -> Mode:
        if label.startswith("_") or label in ("modes", "extra"):
            raise AttributeError(label)
        try:
            return self[label]
        except KeyError:
            raise AttributeError(label) from None

    def __iter__(self):
        return iter(self.modes)

    @property
    def hydraulic(self) -> tuple:
        """The oscillatory non-structural roots."""
        return tuple(m for m in self.extra if m.pole.imag > 1e-9 * abs(m.pole))

    def as_dict(self) -> dict:
        """{label: {"f_hz": .., "zeta": ..}} for the structural modes."""
        return {m.label: m.as_dict() for m in self.modes}


def normalise(shape) -> np.ndarray:
    """``shape`` scaled so that its largest entry is 1."""
    shape = np.asarray(shape, dtype=complex)
    return shape / shape[np.argmax(np.abs(shape))]


@dataclass(frozen=True)
class Frame:
    """The label coordinates of a car: q = P Y [m], one label per coordinate.

    Attributes
    ----------
    labels : tuple of str
        One per row of ``coords``; the first ``n_body`` are body labels.
    coords : ndarray, shape (n_dofs, n_dofs)
        P, invertible: body heave, roll and pitch as displacements (roll times
        half the track, pitch times half the wheelbase), then wheel patterns
        (mean of the wheels' heights weighted by +-1).
    roads : ndarray, shape (n_corners, n_patterns)
        Road patterns whose larger response reads a peak.
    n_body : int
    """

    labels: tuple
    coords: np.ndarray = field(repr=False)
    roads: np.ndarray = field(repr=False)
    n_body: int = 2


def _half_car_frame(b: float) -> Frame:
    p = np.array([[0.0, 0.0, 1.0, 0.0],
                  [0.0, 0.0, 0.0, b],
                  [0.5, 0.5, 0.0, 0.0],
                  [0.5, -0.5, 0.0, 0.0]])
    return Frame(MODE_LABELS, p, np.array([[1.0, 1.0], [1.0, -1.0]]), 2)


def axles_coupled(car) -> bool:
    """True when a bar or a hydraulic circuit joins corners of different axles
    (different x)."""
    x = {c.name: c.x for c in car.corners}
    groups = [bar.corners for bar in car.anti_roll_bars]
    if car.hydraulics is not None:
        groups += [[p.split(".")[0] for p in net.ports] for net in car.hydraulics.circuits]
    return any(len({x[c] for c in g}) > 1 for g in groups)


def wheel_patterns(car) -> tuple[tuple, np.ndarray]:
    """Labels and +-1 patterns (n_corners, n_corners) of the wheel modes of a car.

    Four corners on two axles and two sides: ``hop_bounce`` (all in phase),
    ``hop_pitch`` (front against rear), ``hop_roll`` (left against right),
    ``hop_warp`` (one diagonal against the other); where no bar or circuit
    joins the axles, by axle instead: ``hop_front``, ``tramp_front``,
    ``hop_rear``, ``tramp_rear``.  Two corners side by side: ``hop_bounce``,
    ``hop_roll`` (the half-car); front and rear: ``hop_front``, ``hop_rear``.
    Any other layout: ``hop_<corner>`` per corner.
    """
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    n = x.size
    sx, sy = np.sign(x - x.mean()), np.sign(y - y.mean())
    if n == 4 and np.all(sx != 0) and np.all(sy != 0) and sx.sum() == 0 and sy.sum() == 0 \
            and (sx * sy).sum() == 0:
        if axles_coupled(car):
            return (("hop_bounce", "hop_pitch", "hop_roll", "hop_warp"),
                    np.column_stack([np.ones(4), sx, sy, sx * sy]))
        front, rear = (sx > 0).astype(float), (sx < 0).astype(float)
        return (("hop_front", "tramp_front", "hop_rear", "tramp_rear"),
                np.column_stack([front, front * sy, rear, rear * sy]))
    if n == 2 and car.has_roll and not car.has_pitch:
        return ("hop_bounce", "hop_roll"), np.column_stack([np.ones(2), sy])
    if n == 2 and car.has_pitch and not car.has_roll:
        return ("hop_front", "hop_rear"), np.column_stack([sx > 0, sx < 0]).astype(float)
    return tuple(f"hop_{c.name}" for c in car.corners), np.eye(n)


def frame(v) -> Frame:
    """The :class:`Frame` of a half-car :class:`~hisride.Vehicle` (the four
    first-wave labels) or of a :class:`~hisride.car.Car`."""
    from ..car.params import Car
    if not isinstance(v, Car):
        b = v if isinstance(v, (int, float)) else v.body.half_spacing
        return _half_car_frame(float(b))
    n = len(v.corners)
    labels, pats = wheel_patterns(v)
    x = np.array([c.x for c in v.corners])
    y = np.array([c.y for c in v.corners])
    body_labels, rows = [], []
    scale = {"z": 1.0, "theta": (y.max() - y.min()) / 2, "phi": (x.max() - x.min()) / 2}
    names = {"z": "bounce", "theta": "roll", "phi": "pitch"}
    nd = n + len(v.body_dofs)
    for i, dof in enumerate(v.body_dofs):
        row = np.zeros(nd)
        row[n + i] = scale[dof]
        rows.append(row)
        body_labels.append(names[dof])
    for k in range(pats.shape[1]):
        row = np.zeros(nd)
        row[:n] = pats[:, k] / np.abs(pats[:, k]).sum()
        rows.append(row)
    return Frame(tuple(body_labels) + tuple(labels), np.array(rows), pats, len(body_labels))


def peaks(v, poles, residues) -> np.ndarray:
    """Resonant peaks |R| / |Re s| of each root in the label coordinates [m/m].

    Parameters
    ----------
    v : Vehicle, Car or float
        The car (a float: the half-car's b [m], to express roll as a displacement).
    poles : array_like of complex, shape (n,)
    residues : array_like of complex, shape (n, n_dofs, n_corners)
        Residues of T (rows Y, columns road heights) at the poles.

    Returns
    -------
    ndarray, shape (n, n_labels)
    """
    fr = frame(v)
    poles = np.asarray(poles, dtype=complex)
    res = np.asarray(residues, dtype=complex)
    coords = np.einsum("ai,nij,jb->nab", fr.coords, res, fr.roads)
    # An undamped root would give an infinite peak: floor the damping at 1e-3.
    sigma = np.maximum(np.abs(poles.real), 1e-3 * np.abs(poles))
    return np.abs(coords).max(axis=2) / sigma[:, None]


def effective_mass(v, s) -> np.ndarray:
    """M + K_his''(s) / 2: the car's masses plus the fluid's added mass at s [kg, kg m^2].

    For a stiffness s^2 M_f + s C_f + K_f the second term is exactly M_f; for
    the exact (irrational) K_his it is the inertia the fluid columns add at
    that frequency.  K_his'' is taken from four points on a circle around s,
    (K(s+h) + K(s-h) - K(s+jh) - K(s-jh)) / (2 h^2), exact to O(h^4) for a
    holomorphic K.

    Returns
    -------
    ndarray, shape (n, 4, 4), complex
    """
    from ..mechanics import mass_matrix
    from ..vehicle import his_matrix
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    m = mass_matrix(v)
    n = m.shape[0]
    out = np.broadcast_to(m, (s.size, n, n)).astype(complex)
    if v.hydraulics is None:
        return out
    h = 1e-2 * np.abs(s)
    pts = np.concatenate([s + h, s - h, s + 1j * h, s - 1j * h])
    k = his_matrix(v, pts).reshape(4, s.size, n, n)
    return out + (k[0] + k[1] - k[2] - k[3]) / (4 * h[:, None, None] ** 2)


def energy_shares(v, poles, shapes) -> np.ndarray:
    """Kinetic-energy share (n, 4) of each label coordinate, fluid included.

    In the label coordinates q = P Y (heave, b theta, wheels in phase, wheels
    in anti-phase) the car's masses are diagonal, M_q = P^-T M P^-1, and the
    fluid's added mass Re(M_eff - M), transformed alike, is a sum of rank-one
    terms mu_k w_k w_k^T (its eigen-decomposition).  The car's masses give
    coordinate i the energy M_q[i, i] |q_i|^2; each fluid term's energy
    mu_k |w_k . q|^2 is shared among the coordinates in proportion to
    |w_ki q_i|^2, their part in moving it.  So the oil slug a wheel pumps
    through a thin line counts as wheel motion, and a fluid that does not
    move (body and wheel moving together) counts nowhere.
    """
    p = frame(v).coords
    p_inv = np.linalg.inv(p)
    q = np.asarray(shapes, dtype=complex) @ p.T
    m_eff = effective_mass(v, poles).real
    from ..mechanics import mass_matrix
    m_car = p_inv.T @ mass_matrix(v) @ p_inv
    parts = np.diag(m_car)[None, :] * np.abs(q) ** 2
    m_fluid = np.einsum("ji,njk,kl->nil", p_inv, m_eff - mass_matrix(v), p_inv)
    mu, w = np.linalg.eigh(0.5 * (m_fluid + np.swapaxes(m_fluid, 1, 2)))
    mu = np.maximum(mu, 0.0)                                   # (n, k)
    wq = w * q[:, :, None]                                     # (n, i, k): w_ki q_i
    energy_k = mu * np.abs(wq.sum(axis=1)) ** 2                # (n, k)
    split = np.abs(wq) ** 2 / np.maximum((np.abs(wq) ** 2).sum(axis=1, keepdims=True),
                                         np.finfo(float).tiny)
    parts = parts + np.einsum("nik,nk->ni", split, energy_k)
    return parts / np.maximum(parts.sum(axis=1, keepdims=True), np.finfo(float).tiny)


def participation(v, poles, residues, shapes) -> np.ndarray:
    """Score (n, 4) of each root for each label: share times strength (module docstring)."""
    fr = frame(v)
    amp = peaks(v, poles, residues)
    strength = amp / np.maximum(amp.max(axis=0, keepdims=True), np.finfo(float).tiny)
    scores = energy_shares(v, poles, shapes) * strength
    # A body mode is seen in the body's response: a root with under 1 % of the
    # largest body peak cannot be one.  (A hop mode can be faint: a wheel
    # locked to the body by the fluid hops on the oil's compressibility.)
    nb = fr.n_body
    scores[:, :nb] = np.where(strength[:, :nb] >= BODY_VISIBLE, scores[:, :nb], 0.0)
    return scores


def assign(scores) -> np.ndarray:
    """Index of the root for each label (column of ``scores``), one-to-one.

    Raises
    ------
    ConvergenceError
        With fewer candidate roots than labels.
    """
    scores = np.asarray(scores, dtype=float)
    n_labels = scores.shape[1]
    if scores.shape[0] < n_labels:
        raise ConvergenceError(f"need at least {n_labels} candidate roots to label the "
                               f"structural modes, found {scores.shape[0]}")
    # Maximise the product of the scores (the sum of their logs), not their sum:
    # a weak but unambiguous root (a wheel locked to the body by the fluid,
    # hopping on the oil's compressibility at hundreds of Hz) then still beats
    # giving a body label to a root that does not move the body.
    rows, cols = linear_sum_assignment(-np.log(np.maximum(scores, 1e-300)))
    out = np.empty(n_labels, dtype=int)
    out[cols] = rows
    return out


def build_modes(poles, shapes, picked, extra_idx=None, labels=None):
    """A :class:`Modes` (``labels`` None: the half-car's four) or a
    :class:`CarModes` from candidate roots and the picked index of each label."""
    poles = np.asarray(poles, dtype=complex)
    structural = [Mode(lbl, complex(poles[i]), normalise(shapes[i]))
                  for lbl, i in zip(MODE_LABELS if labels is None else labels, picked)]
    used = set(int(i) for i in picked)
    rest = range(poles.size) if extra_idx is None else extra_idx
    rest = sorted((i for i in rest if i not in used), key=lambda i: abs(poles[i]))
    extra = tuple(Mode("hydraulic", complex(poles[i]), normalise(shapes[i])) for i in rest)
    if labels is not None:
        return CarModes(tuple(structural), extra)
    return Modes(*structural, extra=extra)
