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


def test_static_outputs_vanish_and_tyre_force_balances(car):
    h = output_frf(car, [0.0])[0]
    np.testing.assert_allclose(h[[0, 1]], 0, atol=1e-12)
    # A static common lift: no tyre force change, no deflection.
    np.testing.assert_allclose(h @ [1, 1], 0, atol=1e-6)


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
