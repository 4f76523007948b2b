"""The general car (corners, bars, hydraulic networks): tests from physics.

Tolerances: 1e-12 relative where two routes do the same arithmetic in a
different order (the two-corner case against the first-wave half-car model,
graph against chain); 1e-9 on static limits solved through D(0); looser
ones are stated where they are used."""
from dataclasses import replace

import numpy as np
import pytest

import hisride
from hisride.car import from_vehicle
from hisride.car import mechanics as mech
from hisride.car.io import PRESETS, car_to_toml, from_toml, preset
from hisride.car.model import dynamic_stiffness, frf, output_frf, output_names, road_forcing
from hisride.car.params import AntiRollBar, Car, CarBody, CarCorner
from hisride.car.stiffness import dynamic_stiffness_table, stiffness, warp_pattern
from hisride.errors import ParameterError
from hisride.modes.roots import exact_modes
from hisride.vehicle import dynamic_stiffness as half_dynamic_stiffness
from hisride.vehicle import his_matrix, output_frf as half_output_frf

from plausible import plausible_cars

FREQS = np.linspace(0.0, 30.0, 301)


@pytest.fixture(scope="module")
def roll_his():
    return preset("full_car_roll_his")


@pytest.fixture(scope="module")
def arb_car():
    return preset("full_car_conventional")


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


# --- the half-car is the two-corner case -------------------------------------------

@pytest.mark.parametrize("k", range(3))
def test_two_corner_case_reproduces_the_half_car(k):
    v = hisride.typical() if k == 0 else plausible_cars(3, seed=11)[k]
    car = from_vehicle(v)
    assert car.dofs == ("z_left", "z_right", "z", "theta")
    s = 2j * np.pi * FREQS
    assert _rel(dynamic_stiffness(car, s), half_dynamic_stiffness(v, s)) < 1e-12
    # outputs: bounce, roll, tyre forces, deflections in the same order as the half-car's
    assert output_names(car) == ("bounce_acc", "roll_acc", "tyre_force_left",
                                 "tyre_force_right", "deflection_left", "deflection_right")
    assert _rel(output_frf(car, FREQS), half_output_frf(v, FREQS)) < 1e-12


def test_two_corner_modes_are_the_first_wave_modes():
    v = hisride.typical()
    half, car = hisride.exact_modes(v), exact_modes(from_vehicle(v))
    assert car.labels == ("bounce", "roll", "hop_bounce", "hop_roll")
    for m in half:
        assert abs(car[m.label].pole - m.pole) <= 1e-9 * abs(m.pole), m.label


# --- static limits ---------------------------------------------------------------

@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_conventional",
                                  "full_car_hydragas"])
def test_rigid_road_motions_move_the_car_rigidly(name):
    car = preset(name)
    t0 = frf(car, [0.0])[0].real
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    n = len(car.corners)
    # a common lift, a roll of the road by alpha, a pitch by beta: no strut strains,
    # so the car follows exactly (wheels by the road's height, body by its angle)
    for xi, expect_body in ((np.ones(n), [1.0, 0.0, 0.0]),
                            (y * 0.01, [0.0, 0.01, 0.0]),
                            (-x * 0.02, [0.0, 0.0, 0.02])):
        resp = t0 @ xi
        np.testing.assert_allclose(resp[:n], xi, atol=1e-9)
        np.testing.assert_allclose(resp[n:], expect_body, atol=1e-9)


def test_static_force_closed_forms_of_a_symmetric_conventional_car():
    car = preset("full_car_roll_his").without_hydraulics()
    kc = np.array([c.spring_stiffness * c.tyre_stiffness / (c.spring_stiffness + c.tyre_stiffness)
                   for c in car.corners])
    y = np.array([c.y for c in car.corners])
    k = stiffness(car)
    # laterally symmetric: roll decouples from heave and pitch; the body's roll rate is
    # the corners' series rates times y^2, warp the four series rates (body still)
    assert k["roll"] == pytest.approx(float(kc @ y ** 2), rel=1e-12)
    assert k["warp"] == pytest.approx(float(kc.sum()), rel=1e-12)
    # heave at the CG with pitch free: the Schur complement of the pitch row
    x = np.array([c.x for c in car.corners])
    kzz, kzp, kpp = kc.sum(), -(kc @ x), kc @ x ** 2
    assert k["bounce"] == pytest.approx(kzz - kzp ** 2 / kpp, rel=1e-12)
    assert k["pitch"] == pytest.approx(kpp - kzp ** 2 / kzz, rel=1e-12)


def test_the_his_stiffens_roll_and_leaves_pitch_and_warp(roll_his, arb_car):
    his, bare, arb = stiffness(roll_his), stiffness(roll_his.without_hydraulics()), \
        stiffness(arb_car)
    added = {k: his[k] - bare[k] for k in his}
    # Statically the crossed circuits draw no net volume in pitch or warp (equal
    # cylinders: the lower and upper chambers of a circuit cancel), so the HIS adds
    # nothing there; roll draws from both ends of each circuit.
    assert added["roll"] > 1.3 * bare["roll"]
    assert abs(added["pitch"]) <= 1e-9 * bare["pitch"]
    assert abs(added["warp"]) <= 1e-9 * bare["warp"]
    # the bar car has the same roll but resists warp as well
    assert arb["roll"] == pytest.approx(his["roll"], rel=1e-5)
    assert arb["warp"] > 2 * his["warp"]


def test_his_strut_stiffness_per_unit_pattern(roll_his):
    # The HIS's static stiffness in strut space, on unit strut-extension patterns
    # (same units for every pattern): warp and pitch are a few percent of roll at most.
    from hisride.modes.car_fleet import strut_stiffness
    ks = strut_stiffness(roll_his)
    # it is the strut-space form of K_his(0): L^T K_s L gives K_his(0) back
    rows = mech.strut_rows(roll_his)
    np.testing.assert_allclose(rows.T @ ks @ rows, his_matrix(roll_his, [0.0])[0].real,
                               rtol=1e-10, atol=1e-10 * np.abs(ks).max())
    x = np.array([c.x for c in roll_his.corners])
    y = np.array([c.y for c in roll_his.corners])
    pats = {"bounce": np.ones(4), "pitch": np.sign(x), "roll": np.sign(y),
            "warp": np.sign(x) * np.sign(y)}
    k = {n: p @ ks @ p / 4 for n, p in pats.items()}
    assert k["warp"] <= 0.03 * k["roll"] and abs(k["pitch"]) <= 0.03 * k["roll"]
    assert 0 < k["bounce"] < 0.2 * k["roll"]   # the rod area only


def test_conventional_preset_bars_give_the_his_static_roll_stiffness(roll_his, arb_car):
    # wheels held: the body's roll entry of D(0)
    i = roll_his.dofs.index("theta")
    d_his = dynamic_stiffness(roll_his, [0.0])[0].real
    d_arb = dynamic_stiffness(arb_car, [0.0])[0].real
    assert d_arb[i, i] == pytest.approx(d_his[i, i], rel=1e-6)   # bar rates rounded to 0.1 N/m


# --- reciprocity, passivity, symmetry, limits ------------------------------------

@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_hydragas"])
def test_reciprocal_and_passive(name):
    car = preset(name)
    w = 2 * np.pi * np.linspace(0.05, 40, 200)
    s = 1j * w
    d = dynamic_stiffness(car, s)
    assert np.abs(d - np.swapaxes(d, 1, 2)).max() <= 1e-10 * np.abs(d).max()
    # road-side impedance (force per road velocity) of a passive car has a positive
    # semi-definite Hermitian part: it can only absorb power from the road
    n = len(car.corners)
    f = road_forcing(car, s)
    comp = np.linalg.inv(d)
    sm = f[:, :n] - np.einsum("nji,njk,nkl->nil", f, comp, f)
    z = sm / s[:, None, None]
    herm = 0.5 * (z + np.conj(np.swapaxes(z, 1, 2)))
    lam = np.linalg.eigvalsh(herm)
    assert lam.min() >= -1e-9 * np.abs(lam).max()


def _mirror(car: Car) -> Car:
    flip = {"fl": "fr", "fr": "fl", "rl": "rr", "rr": "rl"}
    return replace(car, corners=tuple(replace(c, name=flip[c.name], y=-c.y)
                                      for c in car.corners))


def test_mirror_symmetry(arb_car):
    car = replace(arb_car, corners=tuple(replace(c, unsprung_mass=40.0 + 5 * i)
                                         for i, c in enumerate(arb_car.corners)))
    mir = _mirror(car)
    # corner i of the mirror image is corner i of the car, reflected: the same
    # wheel and body heave/pitch responses, the roll reversed
    t, tm = frf(car, FREQS[1:]), frf(mir, FREQS[1:])
    np.testing.assert_allclose(tm[:, :5], t[:, :5], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(tm[:, 5], -t[:, 5], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(tm[:, 6], t[:, 6], rtol=1e-10, atol=1e-14)
    # and the asymmetric car is not its own mirror image under the names
    names = [c.name for c in mir.corners]
    assert names == ["fr", "fl", "rr", "rl"]
    assert _rel(tm[:, 0], t[:, 1][:, [1, 0, 3, 2]]) > 1e-3


def test_his_free_limit_is_the_conventional_car(roll_his):
    # cylinders of vanishing area: K_his ~ A^2 -> 0
    tiny = replace(roll_his.hydraulics.cylinders[0][1], bore=2e-4, rod=1e-4)
    h = replace(roll_his.hydraulics, cylinders=tuple((n, tiny) for n, _ in
                                                     roll_his.hydraulics.cylinders))
    weak = replace(roll_his, hydraulics=h)
    a, b = output_frf(weak, FREQS), output_frf(roll_his.without_hydraulics(), FREQS)
    assert _rel(a, b) < 1e-6


def test_dynamic_stiffness_table_starts_at_the_static_one(roll_his):
    dyn = dynamic_stiffness_table(roll_his, [0.0, 1.0, 5.0])
    stat = stiffness(roll_his)
    for k in stat:
        assert dyn[k][0] == pytest.approx(stat[k], rel=1e-12)
    # the valves resist warp and pitch dynamically although the HIS adds no static warp
    assert dyn["warp"][2] > dyn["warp"][0]


# --- modes ------------------------------------------------------------------------

def test_full_car_modes(roll_his, arb_car):
    his = exact_modes(roll_his)
    assert his.labels == ("bounce", "roll", "pitch", "hop_bounce", "hop_pitch", "hop_roll",
                          "hop_warp")
    bare = exact_modes(roll_his.without_hydraulics())
    # no circuit or bar joins the axles of the bare car: wheel modes by axle
    assert bare.labels[3:] == ("hop_front", "tramp_front", "hop_rear", "tramp_rear")
    assert his.roll.f_hz > 1.5 * bare.roll.f_hz
    assert abs(his.pitch.f_hz - bare.pitch.f_hz) < 0.05 * bare.pitch.f_hz
    assert abs(his.bounce.f_hz - bare.bounce.f_hz) < 0.05 * bare.bounce.f_hz
    arb = exact_modes(arb_car)
    # same roll stiffness: nearly the same roll frequency (the HIS's dynamic part differs)
    assert arb.roll.f_hz == pytest.approx(his.roll.f_hz, rel=0.15)
    # the roll mode moves the body in roll, the bounce mode in heave
    i = roll_his.dofs.index("theta")
    assert abs(his.roll.shape[i]) == pytest.approx(1.0)


def test_conventional_car_modes_are_the_qep_of_its_matrices(arb_car):
    modes = exact_modes(arb_car)
    m, c, k = (f(arb_car) for f in (mech.mass_matrix, mech.damping_matrix,
                                    mech.stiffness_matrix))
    for mode in modes:
        d = mode.pole ** 2 * m + mode.pole * c + k
        assert abs(np.linalg.det(d)) <= 1e-10 * np.prod(np.linalg.norm(d, axis=1))


def test_pitch_plane_half_car():
    corners = (CarCorner("front", 1.2, 0.0, 40.0, 2e5, 0.0, 2e4, 1500.0),
               CarCorner("rear", -1.4, 0.0, 40.0, 2e5, 0.0, 2e4, 1500.0))
    car = Car("pitch", CarBody(700.0, pitch_inertia=1100.0), corners)
    assert car.dofs == ("z_front", "z_rear", "z", "phi")
    assert exact_modes(car).labels == ("bounce", "pitch", "hop_front", "hop_rear")
    assert sorted(stiffness(car)) == ["bounce", "pitch"]
    assert warp_pattern(car) is None


# --- files, presets and errors ----------------------------------------------------

@pytest.mark.parametrize("name", [p for p in PRESETS if p != "typical"])
def test_presets_round_trip(name):
    car = preset(name)
    assert isinstance(car, Car)
    assert from_toml(car_to_toml(car)) == car
    assert from_toml(car_to_toml(car, comments=False)) == car


def test_the_issue_corner_form_loads():
    text = """
name = "eom_full_car"
[body]
mass = 1730.0
roll_inertia = 818.0
pitch_inertia = 3267.0
""" + "".join(f"""
[[corners]]
name = "{n}"
x = {x}
y = {y}
unsprung_mass = 35.0
tyre_stiffness = 180000.0
tyre_damping = 0.0
spring_stiffness = 17000.0
damper = 1000.0
""" for n, x, y in (("fl", 1.189, 0.7975), ("fr", 1.189, -0.7975), ("rl", -1.696, 0.7975),
                    ("rr", -1.696, -0.7975))) + """
[[anti_roll_bars]]
corners = ["fl", "fr"]
stiffness = 15000.0
"""
    car = from_toml(text)
    assert car.dofs == ("z_fl", "z_fr", "z_rl", "z_rr", "z", "theta", "phi")
    assert car.anti_roll_bars == (AntiRollBar(("fl", "fr"), 15000.0),)
    # the bar adds 1/2 k (e_fl - e_fr)^2: roll stiffness k (2 y)^2 with the wheels held
    i = car.dofs.index("theta")
    d0 = dynamic_stiffness(car, [0.0])[0].real
    bare = dynamic_stiffness(replace(car, anti_roll_bars=()), [0.0])[0].real
    assert d0[i, i] - bare[i, i] == pytest.approx(15000.0 * (2 * 0.7975) ** 2, rel=1e-12)


@pytest.mark.parametrize("edit, field", [
    (lambda t: t.replace('name = "fr"', 'name = "fl"'), "corners[1].name"),
    (lambda t: t.replace("pitch_inertia = 1920.0", ""), "body.pitch_inertia"),
    (lambda t: t.replace('"fl.lower", "hub"', '"xx.lower", "hub"'), "hydraulics.circuits.A"),
    (lambda t: t.replace("x = 1.13", "x = 1e9", 1), "corners[0].x"),
    (lambda t: t.replace("[body]", "[body]\nwheelbase = 2.6"), "body.wheelbase"),
])
def test_bad_corner_files_name_the_field(edit, field):
    text = edit(car_to_toml(preset("full_car_roll_his")))
    with pytest.raises(ParameterError) as info:
        from_toml(text)
    assert info.value.field.startswith(field), info.value


def test_collinear_corners_are_refused():
    corners = tuple(CarCorner(n, x, 0.0, 40.0, 2e5) for n, x in (("a", 1.0), ("b", -1.0)))
    with pytest.raises(ParameterError, match="roll_inertia|pitch_inertia|line"):
        Car("c", CarBody(500.0, roll_inertia=100.0), corners)
    # on a diagonal line: roll and pitch both present, the body free to turn about it
    with pytest.raises(ParameterError, match="line"):
        Car("c", CarBody(500.0, 100.0, 200.0), (CarCorner("a", 1.0, 1.0, 40.0, 2e5),
                                                CarCorner("b", -1.0, -1.0, 40.0, 2e5)))


def test_readme_stiffness_numbers_are_true():
    from pathlib import Path
    text = " ".join((Path(__file__).resolve().parents[1] / "README.md").read_text().split())
    his, bare = stiffness(preset("full_car_roll_his")), \
        stiffness(preset("full_car_roll_his").without_hydraulics())
    bars = stiffness(preset("full_car_conventional"))

    def fmt(x):
        return f"{float(f'{x:.3g}'):,.0f}"
    claim = (f"the HIS adds {fmt(his['roll'] - bare['roll'])} N m/rad of static roll stiffness "
             f"to the bare car's {fmt(bare['roll'])}")
    assert claim in text
    assert f"warp stiffness from {fmt(his['warp'])} to {fmt(bars['warp'])} N/m" in text



# --- the LTI model of any car -----------------------------------------------------

@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_hydragas",
                                  "full_car_conventional"])
def test_lti_meets_the_bound_against_the_exact_model(name):
    import control
    from hisride.car.lti import car_lti, car_lti_order, lti_frf
    car = preset(name)
    order = car_lti_order(car)
    assert order.within()
    sys = car_lti(car)
    assert sys.nstates == order.n_states
    assert np.all(control.poles(sys).real < 0)
    # the built system's own response, against the exact model, over the band
    f = np.linspace(0.0, 20.0, 201)
    t, t_ss = frf(car, f), lti_frf(car, sys, f)
    err = np.abs(t_ss - t).max(axis=0) / np.maximum(np.abs(t).max(axis=0), 1e-300)
    assert err.max() <= 0.01 + 1e-9
    # static: the rational model keeps the exact static limit (no drift at s = 0)
    np.testing.assert_allclose(t_ss[0], t[0], atol=1e-9)


def test_two_corner_lti_has_the_half_car_poles():
    import control
    from hisride.car.lti import car_lti
    v = hisride.typical()
    half = np.sort_complex(control.poles(hisride.statespace.assemble(v)))
    car = np.sort_complex(control.poles(car_lti(from_vehicle(v), 3, 1)))
    assert half.size == car.size
    np.testing.assert_allclose(car, half, rtol=1e-8)


def test_lti_modes_match_exact_modes(roll_his):
    ss, ex = hisride.lti_modes(roll_his), exact_modes(roll_his)
    assert ss.labels == ex.labels
    for m in ex:
        assert ss[m.label].f_hz == pytest.approx(m.f_hz, rel=2e-3)
        assert ss[m.label].zeta == pytest.approx(m.zeta, rel=5e-3)


def test_hisride_lti_takes_a_car(roll_his):
    sys = hisride.lti(roll_his, actuators=True)
    assert sys.input_labels[-4:] == ["u_fl", "u_fr", "u_rl", "u_rr"]
    assert "p_fl_lower" in sys.output_labels and "tyre_force_rr" in sys.output_labels
    for bad in ({"road": "modal"}, {"reduce": True}):
        with pytest.raises(ParameterError):
            hisride.lti(roll_his, **bad)


def test_frozen_start_path_finds_the_same_roots(roll_his, monkeypatch):
    # with no LTI model the search starts from the frozen-stiffness iteration
    from hisride.modes import roots as roots_mod
    normal = exact_modes(roll_his)
    monkeypatch.setattr(roots_mod, "lti_starts", lambda v: None)
    frozen = exact_modes(roll_his)
    assert frozen.labels == normal.labels
    for m in normal:
        assert abs(frozen[m.label].pole - m.pole) <= 1e-9 * abs(m.pole), m.label


def test_overdamped_modes_of_a_heavily_valved_car(roll_his):
    # valves 10x stiffer: the fluid bleeds slowly through them, and two of the
    # structural roots are real (overdamped relaxations), found from the LTI
    # model's real poles; the bounce mode (body and wheels on the tyres, the
    # struts nearly locked) is the same root for the exact and the LTI model
    def stiff(e):
        return replace(e, resistance=10 * e.resistance) if hasattr(e, "resistance") else e
    h = roll_his.hydraulics
    nets = tuple(replace(n, edges=tuple(replace(e, elements=tuple(stiff(x) for x in e.elements))
                                        for e in n.edges)) for n in h.circuits)
    car = replace(roll_his, hydraulics=replace(h, circuits=nets))
    ex, ss = exact_modes(car), hisride.lti_modes(car)
    assert len(set(m.pole for m in ex)) == 7
    assert sum(m.zeta >= 1 - 1e-12 for m in ex) >= 1          # real roots
    for m in ex:
        d = dynamic_stiffness(car, [m.pole])[0]
        assert abs(np.linalg.det(d)) <= 1e-10 * np.prod(np.linalg.norm(d, axis=1))
    assert ss.bounce.f_hz == pytest.approx(ex.bounce.f_hz, rel=1e-3)
    assert 3.0 < ex.bounce.f_hz < 5.0


def test_the_unpivoted_symmetric_solve_and_its_pivoted_fallback():
    from hisride.car.model import _ldl_solve_t
    rng = np.random.default_rng(11)
    n, size = 64, 7
    a = rng.normal(size=(n, size, size)) + 1j * rng.normal(size=(n, size, size))
    a = a + a.transpose(0, 2, 1)                      # complex symmetric
    a[:5, 0, 0] = 0.0                                  # no LDL^T without pivoting here
    a[5:9, 1, 1] = a[5:9, 0, 1] ** 2 / a[5:9, 0, 0]    # the second pivot cancels to 0
    b = rng.normal(size=(n, size, 3)) + 0j
    x = _ldl_solve_t(np.ascontiguousarray(a.transpose(1, 2, 0)),
                     np.ascontiguousarray(b.transpose(1, 2, 0))).transpose(2, 0, 1)
    want = np.linalg.solve(a, b)
    # well-conditioned random systems: both solves to ~1e-13 of the solution's size
    assert np.abs(x - want).max() <= 1e-11 * np.abs(want).max()
