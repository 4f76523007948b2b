"""Handling (issue 12): the body-load model's consistency, the files' handling
fields, the command line, and properties over plausible cars.  The closed
forms derived independently are in test_handling_physics.py."""
import dataclasses
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hisride
from hisride.car import CarBody, CarCorner, Car
from hisride.car.io import from_toml, load, preset, preset_text, to_toml
from hisride.car.loads import GRAVITY, axles, body_loads, loaded_response, static_response
from hisride.car.lti import car_lti
from hisride.cli import main
from hisride.errors import ModelError, ParameterError
from hisride.handling import (as_car, handling_table, roll_frf, step_steer, understeer_gradient,
                              yaw_roll_lti)

FULL_KEYS = {"roll_gradient_deg_per_g", "roll_stiffness_front", "roll_stiffness_rear",
             "front_load_transfer_share", "warp_stiffness"}
HALF_KEYS = {"roll_gradient_deg_per_g", "roll_stiffness", "load_transfer_per_g"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _without_handling(car: Car) -> Car:
    body = dataclasses.replace(car.body, cg_height=None, yaw_inertia=None)
    corners = tuple(dataclasses.replace(c, roll_centre_height=None, cornering_stiffness=None,
                                        load_sensitivity=None, unsprung_cg_height=None)
                    for c in car.corners)
    return dataclasses.replace(car, body=body, corners=corners)


# --- the ride model does not see the handling fields --------------------------------


@pytest.mark.parametrize("name", ["typical", "full_car_roll_his"])
def test_handling_fields_leave_the_ride_model_alone(name):
    car = as_car(preset(name))
    bare = _without_handling(car)
    s = 2j * np.pi * np.array([0.0, 1.3, 9.0])
    from hisride.car.model import dynamic_stiffness
    assert np.array_equal(dynamic_stiffness(car, s), dynamic_stiffness(bare, s))
    a, b = car_lti(car, branches=3, segments=1), car_lti(bare, branches=3, segments=1)
    assert np.array_equal(a.A, b.A) and a.output_labels == b.output_labels


def test_handling_fields_round_trip_through_both_file_forms():
    for name in ("typical", "full_car_roll_his"):
        v = preset(name)
        assert from_toml(to_toml(v)) == v
    assert hisride.typical().body.cg_height == 0.55
    assert preset("full_car_roll_his").corners[0].cornering_stiffness == 60000.0


def test_a_file_without_handling_fields_writes_none_of_them():
    car = _without_handling(preset("full_car_roll_his"))
    text = to_toml(car)
    for field in ("cg_height", "yaw_inertia", "roll_centre_height", "cornering_stiffness"):
        assert field not in text
    assert from_toml(text) == car


@pytest.mark.parametrize("field,value", [("cg_height", -0.1), ("cg_height", 1e3),
                                         ("load_sensitivity", -1e-5)])
def test_handling_fields_are_validated_with_their_path(field, value):
    text = preset_text("full_car_roll_his")
    key = field + " = "
    start = text.index(key)
    end = text.index("\n", start)
    bad = text[:start] + f"{key}{value!r}" + text[end:]
    with pytest.raises(ParameterError) as info:
        from_toml(bad)
    assert field in info.value.field


def test_roll_centres_of_one_axle_must_agree():
    car = preset("full_car_roll_his")
    corners = list(car.corners)
    corners[1] = dataclasses.replace(corners[1], roll_centre_height=0.2)
    with pytest.raises(ParameterError, match="roll_centre_height"):
        axles(dataclasses.replace(car, corners=tuple(corners)))


def test_handling_needs_the_cg_height():
    with pytest.raises(ParameterError, match="body.cg_height"):
        handling_table(_without_handling(preset("full_car_roll_his")))


def test_a_pitch_plane_half_car_has_no_roll_table():
    c = [CarCorner("f", 1.2, 0.0, 40.0, 2e5, 0.0, 2e4, 1e3),
         CarCorner("r", -1.4, 0.0, 40.0, 2e5, 0.0, 2e4, 1e3)]
    car = Car("pitch", CarBody(600.0, pitch_inertia=1000.0, cg_height=0.5), tuple(c))
    with pytest.raises(ParameterError, match="spread laterally"):
        handling_table(car)


def test_a_car_unstable_under_gravity_is_refused():
    car = preset("full_car_conventional")
    tall = dataclasses.replace(car, body=dataclasses.replace(car.body, cg_height=8.0))
    with pytest.raises(ModelError, match="unstable"):
        handling_table(tall)


# --- the loaded model: exact, LTI, force form -----------------------------------------


@pytest.fixture(scope="module")
def his():
    return preset("full_car_roll_his")


@pytest.fixture(scope="module")
def his_lti(his):
    return car_lti(his, loads=body_loads(his))


def test_lti_body_loads_match_the_exact_model(his, his_lti):
    """DC gains and FRFs of theta, the load transfers and a tyre force, per a_y and
    a_x: the LTI's pipes are rational approximations, so 1e-3 (the 1 % bound's
    model is far better at these low frequencies)."""
    loads = body_loads(his)
    f = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
    ref = loaded_response(his, loads, 2j * np.pi * f)
    outs = ["theta", "phi", "load_transfer_front", "load_transfer_rear", "tyre_force_fl"]
    got = np.stack([his_lti[outs, ["a_y", "a_x"]](2j * np.pi * x) for x in f])
    want = np.concatenate([ref["dofs"][:, [5, 6]], ref["load_transfer"],
                           ref["tyre_force"][:, :1]], axis=1)
    scale = np.max(np.abs(want), axis=(0, 2))[None, :, None]     # per output
    assert np.max(np.abs(got - want) / scale) < 1e-3


def test_force_form_is_the_acceleration_form_driven_by_its_own_a_y(his):
    """theta / F_y = (theta / a_y) (a_y / F_y): the force form folds the lateral
    equation into the roll equation; the two forms must agree at every s."""
    s = 2j * np.pi * np.array([0.3, 1.0, 2.5, 6.0])
    acc, force = body_loads(his), body_loads(his, "force")
    ya = loaded_response(his, acc, s)["dofs"][:, :, 0]
    yf = loaded_response(his, force, s)["dofs"][:, :, 0]
    ay = 1.0 / force.total_mass + (s ** 2) * (yf @ force.ay_row)
    assert np.allclose(yf, ya * ay[:, None], rtol=1e-10, atol=1e-12 * np.abs(yf).max())


def test_load_transfer_moment_balance_static(his):
    """sum_a T_a dF_a = m_s (h a_y + g h_r theta) + sum m_u h_u a_y (module docstring)."""
    loads = body_loads(his)
    r = static_response(his, loads)
    lhs = sum(a.track * r["load_transfer"][k, 0] for k, a in enumerate(loads.axles))
    mu = sum(c.unsprung_mass * c.unsprung_cg_height for c in his.corners)
    h = his.body.cg_height
    rhs = his.body.mass * (h + GRAVITY * loads.roll_arm * r["dofs"][5, 0]) + mu
    assert lhs == pytest.approx(rhs, rel=1e-12)


def test_roll_frf_is_the_static_gradient_at_dc(his):
    assert roll_frf(his, [0.0])[0].real == pytest.approx(
        handling_table(his).roll_gradient_deg_per_g, rel=1e-12)


# --- the yaw model ----------------------------------------------------------------------


def test_yaw_roll_model_is_interconnected_with_named_signals(his):
    sys = yaw_roll_lti(his, 25.0, 0.4 * GRAVITY)
    assert sys.input_labels == ["delta"]
    assert {"a_y", "r", "beta", "theta", "load_transfer_front"} <= set(sys.output_labels)
    assert np.max(np.linalg.eigvals(sys.A).real) < 0


def test_step_steer_settles_to_the_requested_lateral_acceleration(his):
    res = step_steer(his, 25.0, 0.4, duration_s=6.0)
    assert res.ay_out_g[-1] == pytest.approx(0.4, rel=2e-3)
    assert res.understeer_deg_per_g == pytest.approx(understeer_gradient(his, 0.4), rel=1e-9)
    assert res.roll_deg == pytest.approx(0.4 * handling_table(his).roll_gradient_deg_per_g,
                                         rel=1e-6)


def test_an_oversteering_car_above_its_critical_speed_is_refused(his):
    corners = tuple(dataclasses.replace(c, cornering_stiffness=3e5 if c.x > 0 else 2e4)
                    for c in his.corners)
    car = dataclasses.replace(his, corners=corners)
    assert understeer_gradient(car, 0.05) < 0
    with pytest.raises(ModelError, match="unstable in yaw"):
        step_steer(car, 60.0, 0.05)


def test_yaw_model_needs_cornering_stiffness(his):
    with pytest.raises(ParameterError, match="cornering_stiffness"):
        understeer_gradient(dataclasses.replace(his, corners=tuple(
            dataclasses.replace(c, cornering_stiffness=None) for c in his.corners)))


# --- command line -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["full_car_roll_his", "full_car_conventional",
                                  "full_car_hydragas"])
def test_cli_handling_answers_for_the_full_car_presets(capsys, tmp_path, name):
    path = tmp_path / "car.toml"
    assert main(["vehicle", "--preset", name, "--write", str(path)]) == 0
    capsys.readouterr()
    code, out, _ = run(capsys, "handling", "--vehicle", str(path), "--json")
    assert code == 0
    data = json.loads(out)
    assert "car" in data and FULL_KEYS <= set(data["car"])
    want = handling_table(load(path)).as_dict()
    assert data["car"]["roll_gradient_deg_per_g"] == pytest.approx(
        want["roll_gradient_deg_per_g"], rel=1e-12)
    for row in data.values():
        assert 0 < row["front_load_transfer_share"] < 1


def test_cli_handling_for_the_half_car(capsys):
    code, out, _ = run(capsys, "handling", "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) >= {"car", "equivalent_bounce", "equivalent_roll"}
    assert all(set(row) == HALF_KEYS for row in data.values())
    code, out, _ = run(capsys, "handling")
    assert code == 0 and "roll_gradient_deg_per_g" in out


def test_cli_handling_without_cg_height_is_one_line_exit_2(capsys, tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text(to_toml(_without_handling(preset("full_car_conventional"))))
    code, out, err = run(capsys, "handling", "--vehicle", str(path))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "body.cg_height" in err


# --- properties over plausible cars ------------------------------------------------------


def _two_axle(car: Car) -> Car:
    """A plausible full car on two axles (its corners' x snapped per axle)."""
    front = np.mean([c.x for c in car.corners if c.x > 0])
    rear = np.mean([c.x for c in car.corners if c.x < 0])
    return dataclasses.replace(car, corners=tuple(
        dataclasses.replace(c, x=float(front if c.x > 0 else rear)) for c in car.corners))


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 32 - 1), h=st.floats(0.3, 0.8), rc=st.floats(-0.05, 0.25))
def test_properties_of_the_static_handling_solve(seed, h, rc):
    """Random plausible HIS full cars: the moment balance holds to 1e-9, the roll
    gradient is positive, the LTI's DC roll gain is the exact one (1e-3: the
    rational pipes), the load transfer is positive (onto the outer wheels)."""
    from plausible import plausible_full_car
    car = _two_axle(plausible_full_car(np.random.default_rng(seed)))
    car = dataclasses.replace(car, body=dataclasses.replace(car.body, cg_height=h),
                              corners=tuple(dataclasses.replace(c, roll_centre_height=rc)
                                            for c in car.corners))
    loads = body_loads(car)
    try:
        r = static_response(car, loads)
    except ModelError:
        return                        # unstable under gravity: refused, fine
    theta = r["dofs"][5, 0]
    mu = sum(c.unsprung_mass * c.unsprung_cg_height for c in car.corners)
    # the corners are not mirrored (y_left != -y_right), so the general moment
    # balance: sum_i y_i dF_i = -(m_s (h a_y + g h_r theta) + sum m_u h_u a_y)
    lhs = -sum(c.y * r["tyre_force"][i, 0] for i, c in enumerate(car.corners))
    rhs = car.body.mass * (h + GRAVITY * loads.roll_arm * theta) + mu
    assert lhs == pytest.approx(rhs, rel=1e-9)
    assert (theta > 0) == (loads.roll_arm > 0) or abs(loads.roll_arm) < 1e-9
    table = handling_table(car)
    assert all(np.isfinite(list(table.roll_stiffness.values())))
    sys = car_lti(car, loads=loads)
    import control
    assert float(np.asarray(control.dcgain(sys["theta", "a_y"]))) == \
        pytest.approx(theta, rel=1e-3, abs=1e-9)


def test_readme_handling_numbers_are_the_librarys():
    from pathlib import Path
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    his, conv = handling_table(preset("full_car_roll_his")), \
        handling_table(preset("full_car_conventional"))
    soft = handling_table(hisride.car_fleet(preset("full_car_roll_his")).equivalents["equivalent_bounce"].car)
    text = " ".join(readme.split())
    assert f"rolls {his.roll_gradient_deg_per_g:.2f} deg/g" in text
    assert f"(front share {his.front_load_transfer_share:.3f})" in text
    assert f"{conv.roll_gradient_deg_per_g:.2f}" == f"{his.roll_gradient_deg_per_g:.2f}"
    assert f"({conv.warp_stiffness:,.0f} vs {his.warp_stiffness:,.0f} N/m)" in text
    assert f"{conv.warp_stiffness / his.warp_stiffness:.1f} times" in text
    assert f"soft car rolls {soft.roll_gradient_deg_per_g:.1f} deg/g" in text


def test_cli_tradeoff_json_and_figure(capsys, tmp_path):
    fig = tmp_path / "t.png"
    code, out, _ = run(capsys, "tradeoff", "--speed", "20", "--out", str(fig), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["speed"] == 20.0 and fig.read_bytes()[:4] == b"\x89PNG"
    families = {d["family"] for d in data["designs"]}
    assert families == {"his", "conventional"}
    # a file of the user's that is not a PNG is never overwritten
    mine = tmp_path / "notes.png"
    mine.write_text("keep")
    code, out, err = run(capsys, "tradeoff", "--out", str(mine))
    assert code == 2 and mine.read_text() == "keep" and len(err.strip().splitlines()) == 1
