"""Transfer matrices of the hydraulic elements (linearised impedance method).

Each element relates pressure p [Pa] and volume flow q [m^3/s] at its inlet
to those at its outlet, the flow counted positive in the direction of the
chain::

    [p_in ]       [p_out]          [a  b]
    [q_in ] = T · [q_out],     T = [c  d]

All functions are vectorised over the Laplace variable ``s`` [rad/s] (any
array shape); a matrix is returned as the tuple ``(a, b, c, d)`` of arrays of
that shape, which keeps the chain products cheap.  Every element here is
reciprocal, ``det T = a d - b c = 1``.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from ..params import Branch, Fluid, Pipe, Valve

__all__ = ["valve", "shunt", "pipe", "pipe_friction_factor", "branch_admittance",
           "multiply", "chain", "IDENTITY"]

Matrix = tuple  # (a, b, c, d)
IDENTITY = (1.0, 0.0, 0.0, 1.0)


def multiply(m1: Matrix, m2: Matrix) -> Matrix:
    """The product m1 @ m2 of two (stacked) 2x2 transfer matrices."""
    a1, b1, c1, d1 = m1
    a2, b2, c2, d2 = m2
    return (a1 * a2 + b1 * c2, a1 * b2 + b1 * d2,
            c1 * a2 + d1 * c2, c1 * b2 + d1 * d2)


def valve(resistance: float, s) -> Matrix:
    """Series linear resistance R [Pa s/m^3]: p_in = p_out + R q."""
    s = np.asarray(s, dtype=complex)
    one = np.ones_like(s)
    return (one, resistance * one, 0 * one, one)


def shunt(admittance) -> Matrix:
    """A shunt to ground of admittance Y [m^3/(Pa s)]: q_in = q_out + Y p."""
    y = np.asarray(admittance, dtype=complex)
    one = np.ones_like(y)
    return (one, 0 * one, y, one)


def pipe_friction_factor(pipe: Pipe, fluid: Fluid, s) -> np.ndarray:
    """The factor F(s) by which friction multiplies the pipe's inertance.

    The series impedance per unit length is Z_s = (s rho / A) F(s):

    * ``lossless``: F = 1;
    * ``linear``: F = 1 + R' A / (s rho), R' = 8 mu / (pi r0^4) per metre
      (steady Poiseuille flow);
    * ``dissipative``: F = -J0(z) / J2(z), z = j r0 sqrt(s / nu) (laminar
      flow with the exact frequency-dependent velocity profile, the model
      behind the seed paper's G(s)).  Its low-frequency limit is
      R' A/(s rho) + 4/3: the Poiseuille resistance plus 4/3 of the plug-flow
      inertance.

    The Bessel functions are exponentially scaled (``scipy.special.jve``); the
    scaling cancels in the ratio, so large arguments do not overflow.

    Parameters
    ----------
    pipe : Pipe
    fluid : Fluid
    s : array_like of complex
        Laplace variable [rad/s]; must be non-zero for the lossy models.

    Returns
    -------
    ndarray of complex, the shape of ``s``
    """
    s = np.asarray(s, dtype=complex)
    if pipe.friction == "lossless":
        return np.ones_like(s)
    if pipe.friction == "linear":
        resistance = 8 * fluid.dynamic_viscosity / (np.pi * pipe.radius ** 4)
        return 1 + resistance * pipe.area / (s * fluid.density)
    z = 1j * pipe.radius * np.sqrt(s / fluid.viscosity)
    return -special.jve(0, z) / special.jve(2, z)


def pipe(p: Pipe, fluid: Fluid, s, factor=None) -> Matrix:
    """Distributed pipe (transmission line) of length L.

    T = [[cosh G, Zc sinh G], [sinh G / Zc, cosh G]] with the propagation
    operator G = (s L / c) sqrt(F) and characteristic impedance
    Zc = (rho c / A) sqrt(F), F from :func:`pipe_friction_factor`.  At s = 0
    the exact limit [[1, R' L], [0, 1]] is used (a pure resistance).

    Parameters
    ----------
    p : Pipe
    fluid : Fluid
    s : array_like of complex
        Laplace variable [rad/s].
    factor : array_like, optional
        A precomputed :func:`pipe_friction_factor` for this pipe and ``s``.
    """
    s = np.asarray(s, dtype=complex)
    zero = s == 0
    s_safe = np.where(zero, 1.0, s)
    f = pipe_friction_factor(p, fluid, s_safe) if factor is None else np.asarray(factor)
    root = np.sqrt(f)
    c = fluid.wave_speed
    gamma = s_safe * p.length / c * root
    zc = fluid.density * c / p.area * root
    ch, sh = np.cosh(gamma), np.sinh(gamma)
    a, b, cc = ch, zc * sh, sh / zc
    if np.any(zero):
        r_total = 0.0 if p.friction == "lossless" else \
            8 * fluid.dynamic_viscosity * p.length / (np.pi * p.radius ** 4)
        a = np.where(zero, 1.0, a)
        b = np.where(zero, r_total, b)
        cc = np.where(zero, 0.0, cc)
    return (a, b, cc, a)


def _element(element, fluid: Fluid, s, cache: dict) -> Matrix:
    if isinstance(element, Valve):
        return valve(element.resistance, s)
    if isinstance(element, Pipe):
        key = (element.radius, element.friction)
        if key not in cache and element.friction != "lossless":
            s_safe = np.where(s == 0, 1.0, s)
            cache[key] = pipe_friction_factor(element, fluid, s_safe)
        return pipe(element, fluid, s, cache.get(key))
    if isinstance(element, Branch):
        return shunt(branch_admittance(element, fluid, s, cache))
    raise TypeError(f"not a hydraulic element: {element!r}")


def chain(elements, fluid: Fluid, s, cache: dict | None = None) -> Matrix:
    """The transfer matrix of a chain of elements, first element first.

    ``cache`` (a dict) shares the friction factors between pipes of equal bore
    and friction model, so a circuit with identical pipes evaluates its Bessel
    functions once.
    """
    s = np.asarray(s, dtype=complex)
    cache = {} if cache is None else cache
    total = tuple(np.full(s.shape, v, dtype=complex) for v in IDENTITY)
    for element in elements:
        total = multiply(total, _element(element, fluid, s, cache))
    return total


def branch_admittance(branch: Branch, fluid: Fluid, s, cache: dict | None = None):
    """Input admittance of a shunt branch ending in a gas accumulator [m^3/(Pa s)].

    With the branch's series chain T and the accumulator load
    Z_L = 1 / (s C_a): Y = (c + d s C_a) / (a + b s C_a).  For the canonical
    branch (one valve R_a) this is s C_a / (1 + s R_a C_a).
    """
    s = np.asarray(s, dtype=complex)
    a, b, c, d = chain(branch.elements, fluid, s, cache)
    sc = s * branch.accumulator.capacitance
    return (c + d * sc) / (a + b * sc)
