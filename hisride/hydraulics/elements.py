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
    return laminar_factor(pipe.radius * np.sqrt(s / fluid.viscosity))


# Power series: I0(x) = sum y^k / (k!)^2, I2(x) = y sum y^k / (k! (k+2)!), y = x^2/4;
# I2 from its own series, not I0 - 2 I1/x, which cancels as x -> 0.
_K = np.arange(48)
_I0_SERIES = 1.0 / special.factorial(_K) ** 2
_I2_SERIES = 1.0 / (special.factorial(_K) * special.factorial(_K + 2))
# Hankel: I_n(x) ~ e^x / sqrt(2 pi x) sum a_k(n) x^-k, the signs inside a_k.


def _hankel(n: int, terms: int = 22) -> np.ndarray:
    mu = 4.0 * n * n
    a = [1.0]
    for k in range(1, terms):
        a.append(-a[-1] * (mu - (2 * k - 1) ** 2) / (k * 8.0))
    return np.array(a)


_HANKEL0, _HANKEL1 = _hankel(0), _hankel(1)


def _horner(coef: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.full_like(y, coef[-1])
    for c in coef[-2::-1]:
        out = out * y + c
    return out


def laminar_factor(x) -> np.ndarray:
    """F = -J0(j x) / J2(j x) = I0(x) / I2(x), x = r0 sqrt(s / nu).

    The friction factor of laminar pipe flow (see :func:`pipe_friction_factor`).
    Evaluated by the power series for |x| <= 20 (where it does not cancel),
    by Hankel's asymptotic series where Re x >= 15 (its neglected term is
    ~exp(-2 Re x) < 1e-13),
    and by ``scipy.special.ive`` elsewhere; all three agree with ``ive`` to
    about 1e-12 (tests/test_hydraulics.py).  This is 10-20 times faster than
    complex Bessel calls on a frequency grid.
    """
    x = np.asarray(x, dtype=complex)
    out = np.empty_like(x)
    mag = np.abs(x)
    # The series cancels by about exp(|x| - |Re x|): keep that below e^10.
    small = (mag <= 20.0) & (mag - np.abs(x.real) <= 10.0)
    large = ~small & (x.real >= 15.0)
    rest = ~small & ~large
    if np.any(small):
        xs = x[small]
        y = xs * xs / 4
        out[small] = _horner(_I0_SERIES, y) / (y * _horner(_I2_SERIES, y))
    if np.any(large):
        inv = 1.0 / x[large]
        ratio = _horner(_HANKEL1, inv) / _horner(_HANKEL0, inv)  # I1 / I0
        out[large] = 1.0 / (1.0 - 2.0 * inv * ratio)
    if np.any(rest):
        xr = x[rest]
        out[rest] = special.ive(0, xr) / special.ive(2, xr)
    return out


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
    grow = np.exp(gamma)  # one exp for both cosh and sinh
    decay = 1.0 / grow
    ch, sh = 0.5 * (grow + decay), 0.5 * (grow - decay)
    a, b, cc = ch, zc * sh, sh / zc
    if np.any(zero):
        r_total = 0.0 if p.friction == "lossless" else \
            8 * fluid.dynamic_viscosity * p.length / (np.pi * p.radius ** 4)
        a = np.where(zero, 1.0, a)
        b = np.where(zero, r_total, b)
        cc = np.where(zero, 0.0, cc)
    return (a, b, cc, a)


def _times_element(total: Matrix, element, fluid: Fluid, s, cache: dict) -> Matrix:
    """total @ T(element); valves and shunts are written out (two trivial entries)."""
    a, b, c, d = total
    if isinstance(element, Valve):          # @ [[1, R], [0, 1]]
        r = element.resistance
        return (a, a * r + b, c, c * r + d)
    if isinstance(element, Branch):         # @ [[1, 0], [Y, 1]]
        y = branch_admittance(element, fluid, s, cache)
        return (a + b * y, b, c + d * y, d)
    if isinstance(element, Pipe):
        if element not in cache:
            key = ("friction", element.radius, element.friction)
            if key not in cache and element.friction != "lossless":
                cache[key] = pipe_friction_factor(element, fluid, np.where(s == 0, 1.0, s))
            cache[element] = pipe(element, fluid, s, cache.get(key))
        return multiply(total, cache[element])
    raise TypeError(f"not a hydraulic element: {element!r}")


def chain(elements, fluid: Fluid, s, cache: dict | None = None) -> Matrix:
    """The transfer matrix of a chain of elements, first element first.

    ``cache`` (a dict, valid for one ``s`` and ``fluid``) shares the results
    between equal pipes and equal chains (elements are frozen, hashable
    dataclasses), so the two identical circuits of a symmetric car, and their
    identical pipes, are evaluated once.
    """
    s = np.asarray(s, dtype=complex)
    cache = {} if cache is None else cache
    key = ("chain", tuple(elements))
    if key in cache:
        return cache[key]
    total = tuple(np.full(s.shape, v, dtype=complex) for v in IDENTITY)
    for element in elements:
        total = _times_element(total, element, fluid, s, cache)
    cache[key] = total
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
