"""Exact modes, labels and the equivalent conventional cars."""
import dataclasses

import numpy as np
import pytest

import hisride
from hisride.modes import MODE_LABELS, conventional_modes, lti_modes
from hisride.modes import roots as roots_mod
from hisride.modes.roots import _newton_root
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


# --- identification by modal participation (issue 8) -------------------------

def _pipes(car, length, diameter):
    hyd = car.hydraulics.map_elements(
        lambda e: dataclasses.replace(e, length=length, diameter=diameter)
        if isinstance(e, hisride.Pipe) else e)
    return dataclasses.replace(car, hydraulics=hyd)


def test_long_thin_lines_hop_modes_are_the_wheel_resonances(car):
    """Both pipes 2.5 m x 10 mm: the wheels carry the oil slugs and hop near
    4.7 / 5.0 Hz; the 160 Hz fluid resonances are hydraulic modes."""
    v = long_thin(car)
    for modes in (hisride.exact_modes(v), lti_modes(v)):
        assert modes.hop_bounce.f_hz == pytest.approx(4.72, abs=0.03)
        assert modes.hop_roll.f_hz == pytest.approx(4.96, abs=0.03)
        assert modes.hop_bounce.zeta == pytest.approx(0.12, abs=0.01)
        assert modes.hop_roll.zeta == pytest.approx(0.15, abs=0.01)
    fluid = [m for m in lti_modes(v).hydraulic if 150 < m.f_hz < 170]
    assert len(fluid) == 2
    for m in fluid:   # the exact fluid resonances, unlabelled, sit at 162 / 165 Hz
        root = _newton_root(v, m.pole)
        assert 160 < abs(root) / (2 * np.pi) < 167


def test_labels_follow_the_roots_continuously_to_long_thin_lines(car):
    """From 1 m x 25 mm to 2.5 m x 10 mm in 20 steps no label may jump: each
    labelled root moves less than 15 % of |s| per step (the roots themselves
    move at most ~8 %), and the hop roots end near 4.7 / 5.0 Hz."""
    path = [(1.0 + 1.5 * t, 0.025 * (0.4 ** t)) for t in np.linspace(0, 1, 21)]
    prev = None
    for length, diameter in path:
        modes = hisride.exact_modes(_pipes(car, length, diameter))
        if prev is not None:
            for a, b in zip(modes, prev):
                assert abs(a.pole - b.pole) < 0.15 * abs(b.pole), (a.label, length, diameter)
        prev = modes
    assert prev.hop_bounce.f_hz == pytest.approx(4.72, abs=0.03)
    assert prev.hop_roll.f_hz == pytest.approx(4.96, abs=0.03)


@pytest.mark.parametrize("variant", ["canonical", "asymmetric", "long_thin"])
def test_exact_residues_are_the_limit_of_the_frf(car, variant):
    """R_k = lim (s - s_k) T(s): checked at s_k (1 + 1e-6) against the exact T."""
    from hisride.modes import exact_residues
    from hisride.vehicle import dynamic_stiffness, road_forcing
    v = {"canonical": car, "asymmetric": asymmetric(car), "long_thin": long_thin(car)}[variant]
    for m in hisride.exact_modes(v):
        s = m.pole * (1 + 1e-6)
        t = np.linalg.solve(dynamic_stiffness(v, [s])[0], road_forcing(v, [s])[0])
        res, _ = exact_residues(v, [m.pole])
        np.testing.assert_allclose(res[0], (s - m.pole) * t, rtol=1e-4,
                                   atol=1e-4 * np.abs(res[0]).max())


@pytest.mark.parametrize("variant", ["canonical", "asymmetric", "long_thin"])
def test_exact_and_lti_identification_agree(car, variant):
    v = {"canonical": car, "asymmetric": asymmetric(car), "long_thin": long_thin(car)}[variant]
    exact, ss = hisride.exact_modes(v), lti_modes(v)
    for a, b in zip(exact, ss):
        assert abs(a.pole / b.pole - 1) < 0.01, a.label


def test_fallback_starts_find_the_same_modes(car, fleet, monkeypatch):
    """With no LTI model the frozen-stiffness iteration supplies the starts."""
    monkeypatch.setattr(roots_mod, "lti_starts", lambda v: None)
    again = hisride.exact_modes(car)
    for a, b in zip(again, fleet.modes):
        assert a.label == b.label
        assert abs(a.pole - b.pole) < 1e-9 * abs(b.pole)


def test_a_non_root_is_refused(car, monkeypatch):
    """The |det D| check: a 'root' 1 % off is not accepted."""
    real = roots_mod._newton_root
    monkeypatch.setattr(roots_mod, "_newton_root",
                        lambda v, s0, found=(), **kw: real(v, s0, found, **kw) * 1.01)
    with pytest.raises(hisride.ConvergenceError, match="det D"):
        hisride.exact_modes(car)


def test_two_searches_on_one_root_are_refused(car, fleet, monkeypatch):
    root = fleet.modes.roll.pole
    monkeypatch.setattr(roots_mod, "_newton_root", lambda v, s0, found=(), **kw: root)
    with pytest.raises(hisride.ConvergenceError, match="same root"):
        hisride.exact_modes(car)


def test_assignment_needs_four_candidates():
    from hisride.modes import assign
    with pytest.raises(hisride.ConvergenceError, match="at least 4"):
        assign(np.ones((3, 4)))


def test_body_labels_need_a_visible_body_response():
    """A root with under 1 % of the largest body peak never takes a body label,
    even when its energy is all in the body."""
    from hisride.modes.identify import BODY_VISIBLE
    assert BODY_VISIBLE == 1e-2
    car = hisride.typical()
    poles = np.array([-1 + 7j, -1 + 60j, -2 + 13j, -2 + 14j, -1 + 900j])
    res = np.zeros((5, 4, 2), complex)
    res[0, 2], res[1, 3], res[2, 0:2, 0], res[3, 0, 0], res[3, 1, 0] = 1, 1, 1, 1, -1
    res[4, 2] = 1e-3                          # body-only, but faint
    shapes = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 0, 0], [1, -1, 0, 0], [0, 0, 1, 0]],
                      complex)
    from hisride.modes import assign, participation
    picked = assign(participation(car, poles, res, shapes))
    assert list(picked) == [0, 1, 2, 3]


def test_missing_equivalent_keeps_the_his_results():
    """A locked-suspension car (seed 1 of the plausible population): its bounce
    mode (body on the tyres, 3.9 Hz) has no conventional twin; the fleet keeps
    the HIS car and the roll equivalent and says why."""
    from plausible import plausible_car
    fl = hisride.fleet(plausible_car(np.random.default_rng(1)))
    assert fl.equivalent_bounce is None and fl.equivalent_roll is not None
    assert "bounce mode at 3.877 Hz" in fl.errors["equivalent_bounce"]
    assert list(fl.vehicles) == ["his", "equivalent_roll"]
    d = fl.as_dict()
    assert d["equivalent_bounce"] is None
    assert d["equivalent_bounce_error"] == fl.errors["equivalent_bounce"]
    assert len(fl.warnings) == 1 and "\n" not in fl.warnings[0]
    with pytest.raises(hisride.ConvergenceError):
        hisride.modes.equivalents(fl.his, fl.modes)


def test_mode_repr_shows_frequency_and_damping(fleet):
    text = repr(fleet.modes.roll)
    assert text.startswith("Mode('roll', f_n=2.055 Hz, zeta=0.24")
