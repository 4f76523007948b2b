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

__all__ = ["MODE_LABELS", "Mode", "Modes", "peaks", "effective_mass", "energy_shares",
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


def normalise(shape) -> np.ndarray:
    """``shape`` scaled so that its largest entry is 1."""
    shape = np.asarray(shape, dtype=complex)
    return shape / shape[np.argmax(np.abs(shape))]


def _coordinates(half_spacing: float) -> np.ndarray:
    """Rows: heave y, roll b theta, wheels in phase, wheels in anti-phase, from Y [m]."""
    b = half_spacing
    return np.array([[0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, b],
                     [0.5, 0.5, 0.0, 0.0],
                     [0.5, -0.5, 0.0, 0.0]])


# Road inputs [xi_l, xi_r] for unit in-phase and unit anti-phase road heights.
_ROAD_PAIRS = np.array([[1.0, 1.0], [1.0, -1.0]])


def peaks(half_spacing: float, poles, residues) -> np.ndarray:
    """Resonant peaks |R| / |Re s| of each root in the four label coordinates [m/m].

    Parameters
    ----------
    half_spacing : float
        b [m], to express roll as a displacement.
    poles : array_like of complex, shape (n,)
    residues : array_like of complex, shape (n, 4, 2)
        Residues of T (rows Y, columns road heights xi_l, xi_r) at the poles.

    Returns
    -------
    ndarray, shape (n, 4)
    """
    poles = np.asarray(poles, dtype=complex)
    res = np.asarray(residues, dtype=complex)
    coords = np.einsum("ai,nij,jb->nab", _coordinates(half_spacing), res, _ROAD_PAIRS)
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
    from ..hydraulics.network import his_stiffness
    from ..mechanics import mass_matrix
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    out = np.broadcast_to(mass_matrix(v), (s.size, 4, 4)).astype(complex)
    if v.hydraulics is None:
        return out
    h = 1e-2 * np.abs(s)
    pts = np.concatenate([s + h, s - h, s + 1j * h, s - 1j * h])
    k = his_stiffness(v.hydraulics, v.body.half_spacing, pts).reshape(4, s.size, 4, 4)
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
    p = _coordinates(v.body.half_spacing)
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
    amp = peaks(v.body.half_spacing, poles, residues)
    strength = amp / np.maximum(amp.max(axis=0, keepdims=True), np.finfo(float).tiny)
    scores = energy_shares(v, poles, shapes) * strength
    # A body mode is seen in the body's response: a root with under 1 % of the
    # largest body peak cannot be one.  (A hop mode can be faint: a wheel
    # locked to the body by the fluid hops on the oil's compressibility.)
    scores[:, :2] = np.where(strength[:, :2] >= BODY_VISIBLE, scores[:, :2], 0.0)
    return scores


def assign(scores) -> np.ndarray:
    """Index of the root for each label of :data:`MODE_LABELS` (one-to-one).

    Raises
    ------
    ConvergenceError
        With fewer than four candidate roots.
    """
    scores = np.asarray(scores, dtype=float)
    if scores.shape[0] < 4:
        raise ConvergenceError(f"need at least 4 candidate roots to label the structural "
                               f"modes, found {scores.shape[0]}")
    # Maximise the product of the scores (the sum of their logs), not their sum:
    # a weak but unambiguous root (a wheel locked to the body by the fluid,
    # hopping on the oil's compressibility at hundreds of Hz) then still beats
    # giving a body label to a root that does not move the body.
    rows, cols = linear_sum_assignment(-np.log(np.maximum(scores, 1e-300)))
    out = np.empty(4, dtype=int)
    out[cols] = rows
    return out


def build_modes(poles, shapes, picked, extra_idx=None) -> Modes:
    """A :class:`Modes` from candidate roots and the picked index of each label."""
    poles = np.asarray(poles, dtype=complex)
    structural = [Mode(lbl, complex(poles[i]), normalise(shapes[i]))
                  for lbl, i in zip(MODE_LABELS, picked)]
    used = set(int(i) for i in picked)
    rest = range(poles.size) if extra_idx is None else extra_idx
    rest = sorted((i for i in rest if i not in used), key=lambda i: abs(poles[i]))
    extra = tuple(Mode("hydraulic", complex(poles[i]), normalise(shapes[i])) for i in rest)
    return Modes(*structural, extra=extra)
