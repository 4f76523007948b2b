"""Exact FRFs of the half-cars: static limits, symmetry, reciprocity, outputs."""
import numpy as np
import pytest

import hisride
from hisride.vehicle import dynamic_stiffness, output_frf, OUTPUTS
from variants import asymmetric

F = np.linspace(0.0, 25.0, 501)


def test_quasi_static_common_and_opposite_inputs(car):
    t = hisride.frf(car, [0.0, 1e-6])
    b = car.body.half_spacing
    for k in range(2):
        np.testing.assert_allclose(t[k] @ [1, 1], [1, 1, 1, 0], atol=1e-6)
        np.testing.assert_allclose(t[k] @ [1, -1], [1, -1, 0, 1 / b], atol=1e-6)


def test_mirror_symmetry_of_the_canonical_car(car):
    assert car.is_symmetric
    t = hisride.frf(car, F)
    mirror = np.diag([1, 1, 1, -1])[[1, 0, 2, 3]]  # swap wheels, reverse theta
    np.testing.assert_allclose(t[:, :, 1], t[:, :, 0] @ mirror.T, rtol=1e-10, atol=1e-14)


def test_asymmetric_car_mirrors_onto_its_mirror_image(car):
    v = asymmetric(car)
    assert not v.is_symmetric
    t, tm = hisride.frf(v, F), hisride.frf(v.mirrored(), F)
    mirror = np.diag([1, 1, 1, -1])[[1, 0, 2, 3]]
    np.testing.assert_allclose(tm[:, :, ::-1], np.einsum("ij,njk->nik", mirror, t),
                               rtol=1e-10, atol=1e-14)
    # ... and really differs from the canonical car
    assert np.max(np.abs(t - hisride.frf(car, F))) > 1e-2


@pytest.mark.parametrize("variant", ["canonical", "asymmetric"])
def test_dynamic_stiffness_is_symmetric(car, variant):
    """Maxwell-Betti reciprocity: D(s) = D(s)^T, with or without symmetry."""
    v = car if variant == "canonical" else asymmetric(car)
    d = dynamic_stiffness(v, 2j * np.pi * F)
    np.testing.assert_allclose(d, np.swapaxes(d, 1, 2), rtol=1e-12, atol=1e-9)


def test_vectorised_frf_equals_pointwise_solve(car):
    t = hisride.frf(car, F)
    for k in (0, 37, 250, 500):
        s = 2j * np.pi * F[k]
        d = dynamic_stiffness(car, [s])[0]
        rhs = np.zeros((4, 2), complex)
        rhs[0, 0] = car.left.tyre_stiffness + s * car.left.tyre_damping
        rhs[1, 1] = car.right.tyre_stiffness + s * car.right.tyre_damping
        # entries near zero (static cross terms) need an absolute floor: |T| ~ 1
        np.testing.assert_allclose(t[k], np.linalg.solve(d, rhs), rtol=1e-12, atol=1e-14)


def test_output_frf_definitions(car):
    s = 2j * np.pi * F
    t = hisride.frf(car, F)
    h = output_frf(car, F)
    b = car.body.half_spacing
    np.testing.assert_allclose(h[:, 0], s[:, None] ** 2 * t[:, 2])
    np.testing.assert_allclose(h[:, 1], s[:, None] ** 2 * t[:, 3])
    kt = car.left.tyre_stiffness + s * car.left.tyre_damping
    np.testing.assert_allclose(h[:, 2, 0], kt * (1 - t[:, 0, 0]))
    np.testing.assert_allclose(h[:, 2, 1], -kt * t[:, 0, 1])
    np.testing.assert_allclose(h[:, 5], t[:, 2] - b * t[:, 3] - t[:, 1], atol=1e-14)
    paper = output_frf(car, F, paper=True)
    assert paper.shape == (F.size, 4, 2)
    np.testing.assert_allclose(paper, h[:, [0, 1, 2, 4]])
    assert OUTPUTS[4] == "deflection_left"


def test_static_road_moves_the_car_rigidly(car):
    """A static lift or tilt of the road: no tyre force change, no deflection
    (h @ [1, 1] and h @ [1, -1]); the body accelerations go as s^2 times the
    static body motion, 1/2 m/m bounce and +-1/(2b) rad/m roll per tyre, at
    f = 1e-3 Hz to (f / f_bounce)^2 ~ 1e-6 (rtol 1e-4)."""
    h = output_frf(car, [0.0])[0]
    for road in ([1, 1], [1, -1]):
        np.testing.assert_allclose(h[2:] @ road, 0, atol=1e-6)
    f = 1e-3
    h = output_frf(car, [f])[0]
    s2 = (2j * np.pi * f) ** 2
    b = car.body.half_spacing
    np.testing.assert_allclose(h[0] / s2, [0.5, 0.5], rtol=1e-4)
    np.testing.assert_allclose(h[1] / s2, [0.5 / b, -0.5 / b], rtol=1e-4)


@pytest.mark.parametrize("variant", ["canonical", "asymmetric"])
def test_tyre_forces_carry_the_inertia_of_the_whole_car(car, variant):
    """Newton for the whole car, at every frequency: the dynamic tyre forces are
    the only external forces (the struts, springs, dampers and the HIS are
    internal), so F_l + F_r = s^2 (m_ul y_wl + m_ur y_wr + m_s y); and, with
    the wheels moving vertically under struts at +-b, the body's moment
    I s^2 theta = b (F_strut_l - F_strut_r) gives
    F_l - F_r = s^2 (m_ul y_wl - m_ur y_wr + I theta / b).  Exact identities:
    rtol 1e-9 of the largest tyre force."""
    v = car if variant == "canonical" else asymmetric(car)
    s = 2j * np.pi * F
    t, h = hisride.frf(v, F), output_frf(v, F)
    ml, mr, ms, inertia = (v.left.unsprung_mass, v.right.unsprung_mass, v.body.mass,
                           v.body.roll_inertia)
    s2 = s[:, None] ** 2
    total = s2 * (ml * t[:, 0] + mr * t[:, 1] + ms * t[:, 2])
    moment = s2 * (ml * t[:, 0] - mr * t[:, 1] + inertia * t[:, 3] / v.body.half_spacing)
    scale = np.abs(h[:, 2:4]).max()
    np.testing.assert_allclose(h[:, 2] + h[:, 3], total, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(h[:, 2] - h[:, 3], moment, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("his", [True, False])
def test_static_roll_moment_and_lift_force_on_the_body(car, his):
    """A static moment M (or vertical force P) on the body of the symmetric car:
    in roll each side is the strut (spring k_s plus the HIS, whose two
    circuits stiffen a strut by (A_p + A_a)^2 / C in roll and A_rod^2 / C in
    bounce, C the circuit's total capacitance) in series with the tyre k_t,
    at lever arm b:  theta = M (1/(k_s + k_h) + 1/k_t) / (2 b^2),  y_w = +-M / (2 b k_t);
    in bounce  y = P (1/(k_s + k_hb) + 1/k_t) / 2,  y_w = P / (2 k_t).
    Closed forms of D(0) Y = load: rtol 1e-10."""
    v = car if his else car.conventional(20e3, 1500.0)
    d0 = dynamic_stiffness(v, [0.0])[0].real
    b, ks, kt = v.body.half_spacing, v.left.spring_stiffness, v.left.tyre_stiffness
    if his:
        h = v.hydraulics
        cyl, beta = h.cylinder_left, h.fluid.bulk_modulus
        # C of circuit A (left lower - right upper): gas, oil in both pipes and chambers
        elements = h.circuits[0].elements
        cap = sum(e.accumulator.capacitance for e in elements if isinstance(e, hisride.Branch)) \
            + sum(e.volume for e in elements if isinstance(e, hisride.Pipe)) / beta \
            + (cyl.volume("lower") + h.cylinder_right.volume("upper")) / beta
        k_roll, k_bounce = (cyl.area_lower + cyl.area_upper) ** 2 / cap, cyl.area_rod ** 2 / cap
    else:
        k_roll = k_bounce = 0.0
    moment, force = 800.0, 1500.0
    y = np.linalg.solve(d0, [0, 0, 0, moment])
    theta = moment * (1 / (ks + k_roll) + 1 / kt) / (2 * b ** 2)
    wheel = moment / (2 * b * kt)
    np.testing.assert_allclose(y, [wheel, -wheel, 0, theta], rtol=1e-10, atol=1e-12 * theta)
    y = np.linalg.solve(d0, [0, 0, force, 0])
    lift = force * (1 / (ks + k_bounce) + 1 / kt) / 2
    np.testing.assert_allclose(y, [force / (2 * kt), force / (2 * kt), lift, 0],
                               rtol=1e-10, atol=1e-12 * lift)
    if his:  # the HIS matters here: it nearly triples the strut's roll stiffness
        assert k_roll > 1.5 * ks and k_bounce < 0.1 * ks


def test_high_frequency_wheel_decoupling(car):
    """Far above wheel hop, the tyre force tends to the road force k_t + s c_t."""
    f = np.array([2000.0])
    h = output_frf(car, f)[0]
    s = 2j * np.pi * f[0]
    assert abs(h[2, 0] / (car.left.tyre_stiffness + s * car.left.tyre_damping) - 1) < 0.02


def test_conventional_car_matches_direct_formula(car):
    conv = car.conventional(20e3, 1500.0)
    f = np.array([0.7, 3.0])
    t = hisride.frf(conv, f)
    from hisride.mechanics import mass_matrix, damping_matrix, stiffness_matrix
    for k, fk in enumerate(f):
        s = 2j * np.pi * fk
        d = s ** 2 * mass_matrix(conv) + s * damping_matrix(conv) + stiffness_matrix(conv)
        # strut spring 20 kN/m: the body-wheel coupling term of K
        assert stiffness_matrix(conv)[0, 2] == pytest.approx(-20e3)
        rhs = np.zeros((4, 2), complex)
        rhs[0, 0] = rhs[1, 1] = 150e3 + 100 * s
        np.testing.assert_allclose(t[k], np.linalg.solve(d, rhs), rtol=1e-12)


@pytest.mark.parametrize("bad", [[-1.0], [np.nan], [], [[1.0, 2.0]], "abc"])
def test_bad_frequencies_raise(car, bad):
    with pytest.raises(hisride.ParameterError, match="freqs_hz"):
        hisride.frf(car, bad)


def test_unknown_method_raises(car):
    with pytest.raises(hisride.ParameterError, match="method"):
        hisride.frf(car, [1.0], method="magic")


def test_symmetry_needs_the_mirrored_orientation_of_each_chain(car):
    """Circuit B reversed end to end is not the mirror of circuit A when the
    two pipes differ: the fast symmetric path must not be taken."""
    import dataclasses
    h = car.hydraulics
    a, b = h.circuits
    els = list(a.elements)
    els[1] = dataclasses.replace(els[1], length=2.0)          # A: 2 m pipe at left.lower
    a2 = dataclasses.replace(a, elements=tuple(els))
    b_mirror = dataclasses.replace(b, elements=tuple(els))    # the true mirror of A
    b_reversed = dataclasses.replace(b, elements=tuple(els[::-1]))
    sym = dataclasses.replace(car, hydraulics=dataclasses.replace(h, circuits=(a2, b_mirror)))
    asym = dataclasses.replace(car, hydraulics=dataclasses.replace(h, circuits=(a2, b_reversed)))
    assert sym.is_symmetric and not asym.is_symmetric
    for v in (sym, asym):
        s = 2j * np.pi * F
        general = np.linalg.solve(dynamic_stiffness(v, s), hisride.vehicle.road_forcing(v, s))
        np.testing.assert_allclose(hisride.frf(v, F), general, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("symmetric", [True, False])
def test_singular_dynamic_stiffness_raises_instead_of_returning_inf(car, monkeypatch, symmetric):
    import hisride.vehicle as vm
    from variants import asymmetric
    v = car if symmetric else asymmetric(car)
    real = vm._stiffness_terms

    def singular(veh, s):
        basis, mats = real(veh, s)
        return basis * 0, mats

    monkeypatch.setattr(vm, "_stiffness_terms", singular)
    with pytest.raises(hisride.ModelError, match="singular at f = 1 Hz"):
        hisride.frf(v, [1.0, 2.0])
