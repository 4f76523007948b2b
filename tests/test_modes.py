"""Exact modes, labels and the equivalent conventional cars."""
import numpy as np
import pytest

import hisride
from hisride.modes import MODE_LABELS, conventional_modes, _newton_root, label_shapes, lti_modes
from hisride.vehicle import dynamic_stiffness
from variants import asymmetric, long_thin


def _det_ratio(v, s):
    d = dynamic_stiffness(v, [s])[0]
    return abs(np.linalg.det(d)) / np.prod(np.linalg.norm(d, axis=1))


@pytest.mark.parametrize("variant", ["canonical", "asymmetric", "long_thin"])
def test_exact_modes_are_roots_and_distinct(car, variant):
    v = {"canonical": car, "asymmetric": asymmetric(car), "long_thin": long_thin(car)}[variant]
    modes = hisride.exact_modes(v)
    poles = [m.pole for m in modes]
    for m in modes:
        assert _det_ratio(v, m.pole) < 1e-10
        assert m.pole.real < 0 and m.pole.imag > 0
        assert 0 < m.zeta < 1
    assert len({round(p.real, 6) + 1j * round(p.imag, 6) for p in poles}) == 4
    # A point between two modes is not a root: the ratio test can fail.
    assert _det_ratio(v, 0.5 * (poles[0] + poles[1])) > 1e-4


def test_canonical_mode_shapes_and_ordering(fleet):
    m = fleet.modes
    # Anti-oppositional HIS: roll much stiffer than bounce.
    assert m.roll.f_hz > 1.5 * m.bounce.f_hz
    assert abs(m.bounce.shape[3]) < 1e-8 and abs(m.roll.shape[2]) < 1e-8
    assert abs(m.hop_bounce.shape[0] - m.hop_bounce.shape[1]) < 1e-8
    assert abs(m.hop_roll.shape[0] + m.hop_roll.shape[1]) < 1e-8
    assert m.hop_bounce.f_hz > 5 and m.hop_roll.f_hz > 5


def test_newton_on_det_agrees_with_qep_for_a_conventional_car(car):
    conv = car.conventional(25e3, 1800.0)
    qep = sorted((m.pole for m in conventional_modes(conv)), key=lambda p: (p.imag, p.real))
    roots = []
    for p in qep:  # perturbed starts; deflation finds each root once
        roots.append(_newton_root(conv, p * (1.02 + 0.01j), found=roots))
    roots.sort(key=lambda p: (p.imag, p.real))
    np.testing.assert_allclose(roots, qep, rtol=1e-9)


def test_lti_style_starts_converge_to_the_same_roots(car, fleet):
    starts = {m.label: m.pole * (1 + 0.03 - 0.02j) for m in fleet.modes}
    again = hisride.exact_modes(car, starts=starts)
    for a, b in zip(again, fleet.modes):
        assert a.label == b.label
        assert abs(a.pole - b.pole) < 1e-9 * abs(b.pole)


def test_labels_never_repeat(car):
    rng = np.random.default_rng(1)
    shapes = rng.normal(size=(8, 4)) + 1j * rng.normal(size=(8, 4))
    idx = label_shapes(car, shapes)
    assert len(set(idx.tolist())) == 4


@pytest.mark.parametrize("mode", ["bounce", "roll"])
def test_equivalent_reproduces_the_targeted_eigenvalue(fleet, mode):
    eq = getattr(fleet, f"equivalent_{mode}")
    target = fleet.modes[mode].pole
    got = conventional_modes(eq.vehicle)[mode].pole
    assert abs(got - target) <= 1e-8 * abs(target)
    assert eq.residual <= 1e-8
    assert eq.k > 0 and eq.c > 0
    assert eq.vehicle.hydraulics is None
    assert eq.vehicle.left.spring_stiffness == eq.k == eq.vehicle.right.spring_stiffness


def test_equivalent_roll_car_is_much_stiffer(fleet):
    assert fleet.equivalent_roll.k > 2 * fleet.equivalent_bounce.k
    assert fleet.equivalent_roll.c > fleet.equivalent_bounce.c


def test_equivalent_of_a_conventional_car_recovers_its_struts(car):
    """A conventional car is its own equivalent: the fit must return its k, c."""
    conv = car.conventional(21e3, 1300.0)
    for mode in ("bounce", "roll"):
        eq = hisride.equivalent(conv, mode)
        assert eq.k == pytest.approx(21e3, rel=1e-8)
        assert eq.c == pytest.approx(1300.0, rel=1e-8)


def test_equivalent_raises_for_an_impossible_target(car):
    with pytest.raises(hisride.ConvergenceError, match="not an oscillatory"):
        hisride.equivalent(car, "bounce", target=-5.0 + 0j)
    # A bounce mode far above wheel hop cannot come from a positive spring.
    with pytest.raises(hisride.ConvergenceError, match="no conventional car"):
        hisride.equivalent(car, "bounce", target=-1.0 + 2 * np.pi * 40j)


def test_mode_dict_keys(fleet):
    d = fleet.modes.as_dict()
    assert list(d) == list(MODE_LABELS)
    assert set(d["roll"]) == {"f_hz", "zeta"}


@pytest.mark.parametrize("base,design", [
    ("two_accumulators", (0.8e-3, 1.5e8, 6e8)),   # two starts once met at a conjugate root
    ("two_accumulators", (4e-3, 6e8, 0.2e8)),     # Newton lands in the lower half-plane
    ("two_accumulators", (2e-3, 1.5e8, 6e8)),     # a real hydraulic root near the roll start
    ("canonical", (0.8e-3, 0.2e8, 6e8)),          # heavy damping: labels of the equivalent mix
])
def test_hard_designs_keep_modes_and_equivalents(car, base, design):
    """Strongly coupled, heavily damped designs from the design sweep: the exact
    roots stay the LTI model's structural poles and the equivalents still fit."""
    from variants import redesigned, two_accumulators
    v = redesigned(two_accumulators(car) if base == "two_accumulators" else car, *design)
    fl = hisride.fleet(v)
    ss = lti_modes(v)
    for label in ("bounce", "roll"):
        assert abs(ss[label].pole / fl.modes[label].pole - 1) < 0.005
        assert fl.modes[label].pole.imag > 0
    for eq in (fl.equivalent_bounce, fl.equivalent_roll):
        assert eq.residual <= 1e-8 and eq.k > 0 and eq.c >= 0
        assert abs(eq.modes[eq.mode].pole - eq.target) <= 1e-8 * abs(eq.target)
