"""How well the rational LTI model reproduces the exact impedance model.

For every entry of the displacement FRFs T (4x2) and the output FRFs H
(6x2) the error is normalised per entry::

    mag error   = max_band |T_lti - T_exact| / max_band |T_exact|
    phase error = max |angle(T_lti / T_exact)|  where |T_exact| > 10 % of its band max

and the model is accepted when the largest of them is at most 1 % and
1 degree over 0-20 Hz (defaults).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS
from .modes import MODE_LABELS, Modes
from .params import Vehicle
from .statespace import lti, lti_frf
from .vehicle import check_band
from .vehicle import frf as exact_frf
from .vehicle import output_frf

__all__ = ["Accuracy", "accuracy", "entry_errors", "mode_errors", "MAG_BOUND", "PHASE_BOUND_DEG"]

MAG_BOUND = 0.01
PHASE_BOUND_DEG = 1.0


def entry_errors(approx: np.ndarray, exact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised magnitude error and phase error [deg] per FRF entry.

    Parameters
    ----------
    approx, exact : ndarray, shape (n_freq, ...)
        FRFs on the same frequency grid (the band).

    Returns
    -------
    mag, phase : ndarray, shape (...)
    """
    peak = np.max(np.abs(exact), axis=0)
    mag = np.max(np.abs(approx - exact), axis=0) / np.where(peak > 0, peak, 1.0)
    big = np.abs(exact) > 0.1 * peak
    ratio = np.where(big, approx / np.where(big, exact, 1.0), 1.0)
    phase = np.max(np.abs(np.degrees(np.angle(ratio))), axis=0)
    return mag, phase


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


def accuracy(v: Vehicle, band_hz=(0.0, 20.0), n_freq: int = 2001,
             branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
             sys=None) -> Accuracy:
    """Compare the LTI model of ``v`` with the exact model over ``band_hz``.

    Parameters
    ----------
    v : Vehicle
    band_hz : (float, float)
        Frequency band [Hz], 0 <= low < high.
    n_freq : int
        Points of the uniform grid over the band (2001 resolves the
        resonance peaks of the canonical car to 0.01 Hz).
    branches, segments : int
        LTI model order.
    sys : control.StateSpace, optional
        A prebuilt :func:`hisride.lti` system (then branches/segments unused).
    """
    lo, hi = check_band(band_hz)
    if not np.isfinite(hi):
        raise ParameterError("band_hz", band_hz, "must be finite for an FRF comparison")
    f = np.linspace(lo, hi, n_freq)
    sys = lti(v, branches=branches, segments=segments) if sys is None else sys
    t, h = lti_frf(v, f, sys)
    mag_t, phase_t = entry_errors(t, exact_frf(v, f))
    mag_h, phase_h = entry_errors(h, output_frf(v, f))
    return Accuracy((lo, hi), sys.nstates, mag_t, phase_t, mag_h, phase_h)


def mode_errors(approx: Modes, exact: Modes) -> dict:
    """{label: {"f_rel_err": .., "zeta_rel_err": ..}}: relative errors of f_n and zeta."""
    out = {}
    for label in MODE_LABELS:
        a, e = approx[label], exact[label]
        out[label] = {"f_rel_err": abs(a.f_hz - e.f_hz) / e.f_hz,
                      "zeta_rel_err": abs(a.zeta - e.zeta) / e.zeta}
    return out
