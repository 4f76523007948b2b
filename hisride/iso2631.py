"""Frequency weightings of ISO 2631-1:1997, Annex A (as realised in ISO 8041).

Each weighting is the product of a band-limiting high-pass and low-pass
(2nd-order Butterworth at f1, f2), an acceleration-velocity transition and,
for Wk, an upward step (ISO 2631-1, Table A.2)::

    H_h(s) = s^2 / (s^2 + sqrt(2) w1 s + w1^2)
    H_l(s) = w2^2 / (s^2 + sqrt(2) w2 s + w2^2)
    H_t(s) = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)
    H_s(s) = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) * (w5/w6)^2

with w_i = 2 pi f_i.  Wk weights vertical whole-body acceleration (z axis,
seated), We rotational acceleration (roll, pitch, yaw of the seat), Wd
horizontal acceleration (x, y axes).  The weighted signal keeps the input's
units (m/s^2, rad/s^2).
"""

from __future__ import annotations

import functools
import math

import control
import numpy as np

from .errors import ParameterError
from .vehicle import check_freqs_hz

__all__ = ["WEIGHTINGS", "weighting", "weighting_block", "weighting_abs", "polynomials"]

#: ISO 2631-1:1997 Table A.2: f1, f2, f3, f4 [Hz], Q4, f5 [Hz], Q5, f6 [Hz], Q6.
WEIGHTINGS = {
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91),
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63),
    "We": dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, q4=0.63),
}


def _check(name: str) -> dict:
    if name not in WEIGHTINGS:
        raise ParameterError("weighting", name, f"must be one of {', '.join(WEIGHTINGS)}")
    return WEIGHTINGS[name]


def _sections(name: str) -> list:
    """The weighting's sections as transfer functions (Table A.2 of ISO 2631-1)."""
    p = _check(name)
    w = {k: 2 * math.pi * v for k, v in p.items() if k.startswith("f")}
    r2 = math.sqrt(2)
    out = [control.tf([1, 0, 0], [1, r2 * w["f1"], w["f1"] ** 2]),            # high-pass
           control.tf([w["f2"] ** 2], [1, r2 * w["f2"], w["f2"] ** 2]),        # low-pass
           control.tf([1 / w["f3"], 1], [1 / w["f4"] ** 2, 1 / (p["q4"] * w["f4"]), 1])]
    if "f5" in p:                                                              # upward step
        out.append(control.tf([1 / w["f5"] ** 2, 1 / (p["q5"] * w["f5"]), 1],
                              [1 / w["f6"] ** 2, 1 / (p["q6"] * w["f6"]), 1])
                   * (w["f5"] / w["f6"]) ** 2)
    return out


def weighting(name: str) -> control.TransferFunction:
    """The ISO 2631-1 weighting ``name`` ("Wk", "We" or "Wd") as an exact analog tf.

    Examples
    --------
    >>> import numpy as np
    >>> w = weighting("Wk")
    >>> round(float(abs(w(2j * np.pi * 1.0))), 3)   # ISO 2631-1 Table 3: 0.482 at 1 Hz
    0.482
    """
    out = 1
    for section in _sections(name):
        out = section * out
    return out


def weighting_block(name: str, inp: str, out: str) -> control.StateSpace:
    """The weighting as a named state-space block ``inp`` -> ``out``.

    The sections are realised one by one and cascaded, not expanded into one
    high-order polynomial, so the realisation stays well conditioned.
    """
    a, b, c, d = _cascade(name)
    return control.ss(a, b, c, d, inputs=[inp], outputs=[out], name=f"{name}_{inp}")


@functools.lru_cache(maxsize=None)
def _cascade(name: str):
    """(A, B, C, D) of the cascaded sections (computed once per weighting)."""
    a, b, c, d = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for section in _sections(name):
        sec = control.ss(section)
        sa, sb, sc, sd = (np.asarray(m) for m in (sec.A, sec.B, sec.C, sec.D))
        n, m = a.shape[0], sa.shape[0]
        # series: x = [x_prev, x_sec], the section fed by the previous output
        a = np.block([[a, np.zeros((n, m))], [sb @ c, sa]])
        b = np.vstack([b, sb @ d])
        c = np.hstack([sd @ c, sc])
        d = sd @ d
    for m in (a, b, c, d):
        m.setflags(write=False)  # cached: shared by every block built from it
    return a, b, c, d


@functools.lru_cache(maxsize=None)
def polynomials(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator coefficients of :func:`weighting` (highest
    power first, s in rad/s), computed once per weighting, read-only."""
    w = weighting(name)
    out = tuple(np.asarray(c[0][0], dtype=float) for c in (w.num, w.den))
    for m in out:
        m.setflags(write=False)
    return out


def weighting_abs(name: str, freqs_hz) -> np.ndarray:
    """|W(j 2 pi f)| of the weighting ``name`` at ``freqs_hz`` [Hz]."""
    f = check_freqs_hz(freqs_hz)
    num, den = polynomials(name)
    s = 2j * np.pi * f
    return np.abs(np.polyval(num, s) / np.polyval(den, s))
