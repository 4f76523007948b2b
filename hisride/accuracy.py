"""How well the rational LTI model reproduces the exact impedance model.

For every entry of the displacement FRFs T (4x2) and the output FRFs H
(6x2) the error is normalised per entry::

    mag error   = max_band |T_lti - T_exact| / N
    phase error = max |angle(T_lti / T_exact)|  where |T_exact| > 10 % of N
                                                 and T_lti != 0
    N           = max(max_band |T_exact|, 0.1 % of max_ref |T_exact|)

with ``ref`` the band joined with the reference band 0-20 Hz
(:data:`REFERENCE_BAND_HZ`), and the model is accepted when the largest of
them is at most 1 % and 1 degree over 0-20 Hz (defaults, :data:`MAG_BOUND`,
:data:`PHASE_BOUND_DEG`).

The floor keeps an entry that vanishes in the band from being blown up: at
f -> 0 the accelerations go as f^2 and the cross-couplings of a rigid car
vanish, so over 0-1e-6 Hz their band maxima are round-off and a plain
relative error reports thousands of percent.  An entry below 0.1 % of its
0-20 Hz maximum throughout the band is measured against that 0.1 % instead.
Whenever the band contains 0-20 Hz the floor is below every band maximum and
the normalisation is the plain band maximum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import ParameterError
from .mechanics import DOFS
from .params import Vehicle
from .statespace import ROAD_INPUTS, assemble, lti, lti_frf
from .vehicle import OUTPUTS, check_band, outputs_from_frf
from .vehicle import frf as exact_frf

if TYPE_CHECKING:  # modes imports nothing of this module, but keep the load order one way
    from .modes import Modes

__all__ = ["Accuracy", "accuracy", "entry_errors", "mode_errors", "exact_reference",
           "MAG_BOUND", "PHASE_BOUND_DEG", "REFERENCE_BAND_HZ", "FLOOR_FRACTION"]

#: Largest accepted normalised magnitude error [-].
MAG_BOUND = 0.01
#: Largest accepted phase error [deg].
PHASE_BOUND_DEG = 1.0
#: Band [Hz] whose per-entry maximum sets the normalisation floor.
REFERENCE_BAND_HZ = (0.0, 20.0)
#: The floor as a fraction of the entry's maximum over band + reference band [-].
FLOOR_FRACTION = 1e-3


def entry_errors(approx: np.ndarray, exact: np.ndarray,
                 floor: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Normalised magnitude error and phase error [deg] per FRF entry.

    Parameters
    ----------
    approx, exact : ndarray, shape (n_freq, ...)
        FRFs on the same frequency grid (the band).
    floor : ndarray, shape (...), optional
        Smallest normaliser per entry (same units as the FRF): the
        normaliser is max(band max of |exact|, floor).  See the module
        docstring; :func:`exact_reference` computes it.

    Returns
    -------
    mag, phase : ndarray, shape (...)
    """
    peak = np.max(np.abs(exact), axis=0)
    scale = peak if floor is None else np.maximum(peak, floor)
    mag = np.max(np.abs(approx - exact), axis=0) / np.where(scale > 0, scale, 1.0)
    big = np.abs(exact) > 0.1 * scale
    # The largest |angle(approx / exact)| is found on tan(|angle| / 2) =
    # |Im z| / (|z| + Re z), z = approx conj(exact) (same angle, increasing
    # in it, no complex division or arctan per point), and the angle is
    # taken at that point only.
    z = np.where(big, approx * np.conj(exact), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        half = np.abs(z.imag) / (np.abs(z) + z.real)
    gap = np.isnan(half)            # 0 / 0: z = 0 (angle 0) or z < 0 (angle 180 deg)
    if gap.any():
        half = np.where(gap & ~np.isnan(z), np.where(z.real < 0, np.inf, 0.0), half)
    k = np.argmax(half, axis=0)[None]
    a_k = np.take_along_axis(approx, k, axis=0)[0]
    e_k = np.take_along_axis(exact, k, axis=0)[0]
    big_k = (np.abs(e_k) > 0.1 * scale) & (a_k != 0)     # a zero has no phase
    ratio = np.where(big_k, a_k / np.where(big_k, e_k, 1.0), 1.0)
    phase = np.abs(np.degrees(np.angle(ratio)))
    return mag, phase


def _band_grid(band_hz, n_freq: int) -> np.ndarray:
    lo, hi = check_band(band_hz, finite="for an FRF comparison")
    if isinstance(n_freq, bool) or not isinstance(n_freq, (int, np.integer)) or n_freq < 2:
        raise ParameterError("n_freq", n_freq, "must be an integer >= 2")
    return np.linspace(lo, hi, int(n_freq))


def exact_reference(v: Vehicle, band_hz=(0.0, 20.0), n_freq: int = 2001):
    """The exact FRFs on the comparison grid and the normalisation floors.

    Parameters
    ----------
    v : Vehicle
    band_hz : (float, float)
        Band [Hz], finite.
    n_freq : int
        Points of the uniform grid over the band (and over the reference band).

    Returns
    -------
    freqs_hz : ndarray, shape (n_freq,)
    t, h : ndarray of complex, shapes (n_freq, 4, 2), (n_freq, 6, 2)
        Exact :func:`hisride.frf` and :func:`hisride.output_frf` on the grid.
    floor_t, floor_h : ndarray, shapes (4, 2), (6, 2), or None
        :data:`FLOOR_FRACTION` of each entry's maximum over the reference
        band; None when the band contains the reference band (the floor
        cannot bind then).
    """
    f = _band_grid(band_hz, n_freq)
    t, h = _exact(v, f)
    ref_lo, ref_hi = REFERENCE_BAND_HZ
    if f[0] <= ref_lo and f[-1] >= ref_hi:
        return f, t, h, None, None
    t_ref, h_ref = _exact(v, np.linspace(ref_lo, ref_hi, int(n_freq)))
    floor_t = FLOOR_FRACTION * np.max(np.abs(t_ref), axis=0)
    floor_h = FLOOR_FRACTION * np.max(np.abs(h_ref), axis=0)
    return f, t, h, floor_t, floor_h


def _exact(v: Vehicle, f):
    """Exact T and H on ``f`` from one solve (H from T, as output_frf does)."""
    t = exact_frf(v, f)
    return t, outputs_from_frf(v, 2j * np.pi * f, t)


@dataclass(frozen=True)
class Accuracy:
    """Errors of the LTI model of one vehicle against the exact model.

    Attributes
    ----------
    band_hz : tuple of float
        The band [Hz].
    n_states : int
    mag_t, phase_t : ndarray, shape (4, 2)
        Per entry of T: normalised magnitude error [-], phase error [deg].
    mag_h, phase_h : ndarray, shape (6, 2)
        Per entry of H (rows :data:`hisride.vehicle.OUTPUTS`).
    """

    band_hz: tuple
    n_states: int
    mag_t: np.ndarray
    phase_t: np.ndarray
    mag_h: np.ndarray
    phase_h: np.ndarray

    @property
    def max_mag(self) -> float:
        """Largest normalised magnitude error over T and H [-]."""
        return float(max(self.mag_t.max(), self.mag_h.max()))

    @property
    def max_phase_deg(self) -> float:
        """Largest phase error over T and H [deg]."""
        return float(max(self.phase_t.max(), self.phase_h.max()))

    def within(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> bool:
        """True when both bounds hold."""
        return self.max_mag <= mag and self.max_phase_deg <= phase_deg

    def excess(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> float:
        """max(max_mag / mag, max_phase_deg / phase_deg): <= 1 when within the bounds."""
        return max(self.max_mag / mag, self.max_phase_deg / phase_deg)

    def worst(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> tuple:
        """The entry furthest outside (or least inside) the bounds.

        Returns
        -------
        (output, input, mag_err, phase_err_deg) : (str, str, float, float)
            ``output`` a DOF (:data:`hisride.mechanics.DOFS`) or an output
            (:data:`hisride.vehicle.OUTPUTS`), ``input`` ``"xi_l"`` or
            ``"xi_r"``.

        Examples
        --------
        >>> import hisride
        >>> out, inp, mag, phase = accuracy(hisride.typical(), n_freq=201, branches=0).worst()
        >>> out.startswith("tyre_force"), round(mag, 2)        # one lumped R-L per pipe
        (True, 0.2)
        """
        rows = [(name, self.mag_t[i], self.phase_t[i]) for i, name in enumerate(DOFS)] + \
               [(name, self.mag_h[i], self.phase_h[i]) for i, name in enumerate(OUTPUTS)]
        best = None
        for name, m_row, p_row in rows:
            for j in range(2):
                score = max(m_row[j] / mag, p_row[j] / phase_deg)
                if best is None or score > best[0]:
                    best = (score, name, ROAD_INPUTS[j], float(m_row[j]), float(p_row[j]))
        return best[1:]


def accuracy(v: Vehicle, band_hz=(0.0, 20.0), n_freq: int = 2001,
             branches: int | None = None, segments: int | None = None,
             sys=None) -> Accuracy:
    """Compare the LTI model of ``v`` with the exact model over ``band_hz``.

    Parameters
    ----------
    v : Vehicle
    band_hz : (float, float)
        Frequency band [Hz], 0 <= low < high, finite.
    n_freq : int
        Points of the uniform grid over the band (2001 resolves the
        resonance peaks of the canonical car to 0.01 Hz).
    branches, segments : int, optional
        LTI model order.  Both None (default): the model :func:`hisride.lti`
        sizes for this band (raises :class:`hisride.ModelError` when no
        order meets the bounds); otherwise the model of that order
        (:func:`hisride.statespace.assemble`; a missing one takes its
        default), built without a check or warning: this is the check.
    sys : control.StateSpace, optional
        A prebuilt :func:`hisride.lti` system (then branches/segments unused).

    Examples
    --------
    >>> import hisride
    >>> acc = accuracy(hisride.typical(), (0.0, 20.0))
    >>> acc.within(), acc.n_states
    (True, 34)
    """
    f, t_ex, h_ex, floor_t, floor_h = exact_reference(v, band_hz, n_freq)
    if sys is None:
        if branches is None and segments is None:
            sys = lti(v, band_hz=(f[0], f[-1]))
        else:
            from .hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS
            sys = assemble(v, DEFAULT_BRANCHES if branches is None else branches,
                           DEFAULT_SEGMENTS if segments is None else segments)
    t, h = lti_frf(v, f, sys)
    mag_t, phase_t = entry_errors(t, t_ex, floor_t)
    mag_h, phase_h = entry_errors(h, h_ex, floor_h)
    return Accuracy((float(f[0]), float(f[-1])), sys.nstates, mag_t, phase_t, mag_h, phase_h)


def mode_errors(approx: "Modes", exact: "Modes") -> dict:
    """{label: {"f_rel_err": .., "zeta_rel_err": ..}}: relative errors of f_n and zeta."""
    out = {}
    for label in (m.label for m in exact):     # the half-car's four, or any car's labels
        a, e = approx[label], exact[label]
        out[label] = {"f_rel_err": abs(a.f_hz - e.f_hz) / e.f_hz,
                      "zeta_rel_err": abs(a.zeta - e.zeta) / e.zeta if e.zeta > 0 else
                      abs(a.zeta - e.zeta)}
    return out
