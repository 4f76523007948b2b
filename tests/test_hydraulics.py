"""Hydraulic elements and circuits: reciprocity, limits, resonances, passivity."""
import numpy as np
import pytest
from scipy.optimize import brentq

import hisride
from hisride.hydraulics import elements as el
from hisride.hydraulics import network as net

FLUID = hisride.Fluid(870.0, 3.0e-5, 1.5e9)
OMEGA = 2 * np.pi * np.logspace(-3, 3, 400)


@pytest.mark.parametrize("friction", ["dissipative", "linear", "lossless"])
@pytest.mark.parametrize("length,diameter", [(1.0, 0.025), (2.5, 0.010), (0.3, 0.004)])
def test_pipe_is_reciprocal(friction, length, diameter):
    a, b, c, d = el.pipe(hisride.Pipe(length, diameter, friction), FLUID, 1j * OMEGA)
    # det T = 1 is reciprocity; cosh^2 - sinh^2 loses digits only as |cosh|^2 grows.
    np.testing.assert_allclose(a * d - b * c, 1.0, atol=1e-9 * np.max(np.abs(a)) ** 2)
    # A uniform line is a one-parameter group in its length: T(L) = T(L/2) T(L/2)
    # (cosh/sinh addition theorems; the propagation operator must be linear in L and
    # the characteristic impedance independent of it).  The product of two
    # half-pipes loses digits as |cosh(G/2)|^2 grows: the same floor as above.
    half = el.pipe(hisride.Pipe(length / 2, diameter, friction), FLUID, 1j * OMEGA)
    two = el.multiply(half, half)
    for x, y in zip((a, b, c, d), two):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * np.max(np.abs(x)))


def test_dissipative_pipe_low_frequency_limit():
    """Z_s -> 128 mu L/(pi d^4) + s (4/3) rho L / A as omega -> 0."""
    p = hisride.Pipe(1.0, 0.025)
    w = 1e-4  # omega r0^2 / nu = 5e-4: the next term is that small relative
    s = 1j * w
    zs = s * FLUID.density / p.area * el.pipe_friction_factor(p, FLUID, s)
    r = 128 * FLUID.dynamic_viscosity * p.length / (np.pi * p.diameter ** 4)
    inertance = 4 / 3 * FLUID.density * p.length / p.area
    np.testing.assert_allclose(zs.real, r, rtol=1e-6)
    np.testing.assert_allclose(zs.imag / w, inertance, rtol=2e-3)
    # ... and the whole pipe's series term b = Zc sinh(Gamma) -> R + s I.
    b = el.pipe(p, FLUID, s)[1]
    np.testing.assert_allclose(b.real, r, rtol=1e-6)


def test_dissipative_pipe_high_frequency_tends_to_lossless():
    """Far above the viscous corner the boundary layer is thin and
    F = I0(x)/I2(x) = 1 + 2/x + 3/x^2 + O(x^-3), x = r0 sqrt(s/nu) (Hankel's
    expansion of I1/I0 = 1 - 1/(2x) - ...): friction fades as 1/|x|."""
    p = hisride.Pipe(1.0, 0.025)
    s = 1j * 2 * np.pi * np.array([1e3, 1e4, 1e5, 1e6])
    x = p.radius * np.sqrt(s / FLUID.viscosity)    # |x| = 180 ... 5700
    f = el.pipe_friction_factor(p, FLUID, s)
    # the neglected x^-3 term has a coefficient of order 10: 20 / |x|^3 bounds it
    assert np.all(np.abs(f - (1 + 2 / x + 3 / x ** 2)) <= 20 / np.abs(x) ** 3)
    assert np.all(np.abs(f - 1) > 1 / np.abs(x))   # ... and it is still there


def test_lossless_pipe_is_the_ideal_transmission_line():
    """T = [[cos kL, j Zc sin kL], [j sin kL / Zc, cos kL]], k = omega / c,
    Zc = rho c / A (no attenuation, real characteristic impedance)."""
    p = hisride.Pipe(2.0, 0.02, "lossless")
    w = 2 * np.pi * np.array([0.1, 7.0, 90.0, 400.0])   # kL from 1e-3 to 3.8 rad
    a, b, c, d = el.pipe(p, FLUID, 1j * w)
    kl = w * p.length / FLUID.wave_speed
    zc = FLUID.density * FLUID.wave_speed / (np.pi * 0.02 ** 2 / 4)
    np.testing.assert_allclose(a, np.cos(kl), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d, np.cos(kl), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b, 1j * zc * np.sin(kl), rtol=1e-12)
    np.testing.assert_allclose(c, 1j * np.sin(kl) / zc, rtol=1e-12)


@pytest.mark.parametrize("friction", ["dissipative", "linear", "lossless"])
def test_pipe_at_s_zero_is_the_poiseuille_resistance(friction):
    """At s = 0 a pipe is a pure series resistance, 128 mu L / (pi d^4) (zero for
    the lossless model), with no shunt flow: T = [[1, R], [0, 1]] exactly.  Just
    above s = 0 the shunt term is the line's compressibility, c ~ s pi d^2 L / (4 beta),
    and the series term tends continuously to R."""
    length, diameter = 1.3, 0.012
    p = hisride.Pipe(length, diameter, friction)
    r = 0.0 if friction == "lossless" else \
        128 * FLUID.dynamic_viscosity * length / (np.pi * diameter ** 4)
    a, b, c, d = el.pipe(p, FLUID, np.array([0.0]))
    assert (a[0], b[0], c[0], d[0]) == pytest.approx((1.0, r, 0.0, 1.0), rel=1e-12, abs=1e-300)
    # s = 1e-6 rad/s: the next terms are s L/c-small (1e-9) and, for the series
    # term, s I / R ~ 1e-6 (I the inertance): rtol 1e-5 for b, 1e-8 for c/s.
    s = np.array([1e-6j])
    a, b, c, d = el.pipe(p, FLUID, s)
    cap = np.pi * diameter ** 2 * length / (4 * FLUID.bulk_modulus)
    np.testing.assert_allclose((c / s).real, cap, rtol=1e-8)
    if friction == "lossless":   # s I, no resistance
        np.testing.assert_allclose(b, s * FLUID.density * length / p.area, rtol=1e-8)
    else:
        np.testing.assert_allclose(b.real, r, rtol=1e-5)


def test_linear_friction_pipe_is_poiseuille_resistance_plus_plug_inertance():
    """The ``linear`` model alone: series impedance Zc sinh G = Z L (1 + G^2/6 + ...)
    with Z L = R + s rho L / A, R = 128 mu L / (pi d^4) (steady Poiseuille, no
    4/3 correction), and shunt sinh G / Zc = s A L / beta (1 + G^2/6 + ...).  Over
    1e-3 ... 1 rad/s, |G|^2 / 6 <= 1e-6: rtol 1.5 |G|^2 / 6 (the G^4 terms are 1e-12)."""
    length, diameter = 2.0, 0.02
    p = hisride.Pipe(length, diameter, "linear")
    w = np.logspace(-3, 0, 7)
    s = 1j * w
    a, b, c, d = el.pipe(p, FLUID, s)
    area = np.pi * diameter ** 2 / 4
    r = 128 * FLUID.dynamic_viscosity * length / (np.pi * diameter ** 4)
    gamma2 = (s * length / FLUID.wave_speed) ** 2 * (1 + r / length * area / (s * FLUID.density))
    tol = 1.5 * np.abs(gamma2) / 6
    assert np.max(tol) < 2e-6
    np.testing.assert_array_less(np.abs(b / (r + s * FLUID.density * length / area) - 1), tol)
    np.testing.assert_array_less(np.abs(c / (s * area * length / FLUID.bulk_modulus) - 1), tol)
    np.testing.assert_array_less(np.abs(a - 1), 1.5 * np.abs(gamma2) / 2)   # cosh G - 1 = G^2/2
    # unlike the dissipative model, whose low-frequency inertance is 4/3 rho L / A
    q = el.pipe(hisride.Pipe(length, diameter), FLUID, s[:1])[1]
    assert (q.imag / w[0]) / (b[0].imag / w[0]) == pytest.approx(4 / 3, rel=1e-3)


def test_bessel_factor_does_not_overflow():
    p = hisride.Pipe(1.0, 0.05)
    f = el.pipe_friction_factor(p, FLUID, 1j * 2 * np.pi * np.array([1e6, 1e8]))
    assert np.all(np.isfinite(f))


def test_lossless_quarter_wave_resonance():
    """A lossless pipe closed at one end, held at constant pressure at the other:
    first resonance at c / (4 L)."""
    p = hisride.Pipe(2.0, 0.02, "lossless")

    def a_entry(f):  # p_in = a p_out with q_out = 0; p_in = 0 needs a = 0
        return el.pipe(p, FLUID, 2j * np.pi * f)[0].real

    f0 = FLUID.wave_speed / (4 * p.length)
    root = brentq(a_entry, 0.5 * f0, 1.5 * f0, xtol=1e-12)
    assert root == pytest.approx(f0, rel=1e-10)


def test_canonical_branch_admittance():
    car = hisride.typical()
    branch = car.hydraulics.circuits[0].elements[2]
    s = 1j * OMEGA
    ca, ra = branch.accumulator.capacitance, branch.elements[0].resistance
    np.testing.assert_allclose(el.branch_admittance(branch, FLUID, s),
                               s * ca / (1 + s * ra * ca), rtol=1e-12)


def test_volume_stiffness_static_limit_is_continuous():
    car = hisride.typical()
    h = car.hydraulics
    c = h.circuits[0]
    kv = net.volume_stiffness(c, h, np.array([0.0, 1e-7j]))
    np.testing.assert_allclose(kv[1], kv[0], rtol=1e-6)
    np.testing.assert_allclose(kv[0], 1 / net.total_capacitance(c, h))


@pytest.mark.parametrize("variant", ["canonical", "asymmetric"])
def test_his_dissipates_energy_at_every_frequency(variant):
    from variants import asymmetric
    car = hisride.typical() if variant == "canonical" else asymmetric(hisride.typical())
    s = 1j * OMEGA
    damping = net.his_stiffness(car.hydraulics, car.body.half_spacing, s) / s[:, None, None]
    herm = 0.5 * (damping + np.conj(np.swapaxes(damping, 1, 2)))
    eig = np.linalg.eigvalsh(herm)
    assert np.all(eig >= -1e-9 * np.abs(eig).max(axis=1, keepdims=True))
    # The port impedances are positive-real too.
    for c in car.hydraulics.circuits:
        z = net.port_impedance(c, car.hydraulics, s)
        zh = 0.5 * (z + np.conj(np.swapaxes(z, 1, 2)))
        e = np.linalg.eigvalsh(zh)
        assert np.all(e >= -1e-9 * np.abs(e).max(axis=1, keepdims=True))


def test_added_static_stiffness_closed_forms(car):
    h = car.hydraulics
    cyl, b = h.cylinder_left, car.body.half_spacing
    cap = net.total_capacitance(h.circuits[0], h)
    k0 = net.his_stiffness(h, b, [0.0])[0]
    assert k0[3, 3].real == pytest.approx(2 * b ** 2 * (cyl.area_lower + cyl.area_upper) ** 2 / cap,
                                          rel=1e-12)
    assert k0[2, 2].real == pytest.approx(2 * cyl.area_rod ** 2 / cap, rel=1e-12)
    # Anti-oppositional: bounce and roll stay uncoupled.
    assert abs(k0[2, 3]) < 1e-9 * abs(k0[3, 3])
    # C counts the accumulator, the pipes and the chambers.
    acc = h.circuits[0].elements[2].accumulator.capacitance
    pipes = 2 * np.pi * 0.025 ** 2 / 4 * 1.0 / 1.5e9
    chambers = (2.0e-4 + 1.5e-4) / 1.5e9
    assert cap == pytest.approx(acc + pipes + chambers, rel=1e-12)


@pytest.mark.parametrize("angle", [0.0, 0.3, np.pi / 4, 1.1, 1.45])
def test_fast_laminar_factor_matches_scipy_bessel(angle):
    """Series / Hankel evaluation vs scipy's exponentially scaled Bessel functions."""
    from scipy import special
    x = np.logspace(-6, 5, 4001) * np.exp(1j * angle)
    ref = special.ive(0, x) / special.ive(2, x)
    np.testing.assert_allclose(el.laminar_factor(x), ref, rtol=1e-11)
    # z = j x: the textbook form -J0(z) / J2(z)
    z = 1j * x[::50]
    np.testing.assert_allclose(el.laminar_factor(x[::50]),
                               -special.jve(0, z) / special.jve(2, z), rtol=1e-11)


def test_chain_of_every_element_is_reciprocal_and_matches_explicit_product():
    car = hisride.typical()
    c = car.hydraulics.circuits[0]
    s = 1j * OMEGA
    a, b, cc, d = el.chain(c.elements, FLUID, s)
    np.testing.assert_allclose(a * d - b * cc, 1.0, rtol=1e-8)
    # explicit product of the element matrices
    total = tuple(np.full(s.shape, v, complex) for v in el.IDENTITY)
    for e in c.elements:
        if isinstance(e, hisride.Valve):
            m = el.valve(e.resistance, s)
        elif isinstance(e, hisride.Pipe):
            m = el.pipe(e, FLUID, s)
        else:
            m = el.shunt(el.branch_admittance(e, FLUID, s))
        total = el.multiply(total, m)
    for x, y in zip((a, b, cc, d), total):
        np.testing.assert_allclose(x, y, rtol=1e-12)
