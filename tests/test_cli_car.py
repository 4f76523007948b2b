"""The command line on corner-form (full-car) files: the issue's contracts."""
import json

import numpy as np

import pytest

from hisride.car.io import PRESETS, load
from hisride.cli import main

BODY = {"bounce", "roll", "pitch"}
HOPS = {"hop_bounce", "hop_pitch", "hop_roll", "hop_warp"}
AXLES = {"hop_front", "tramp_front", "hop_rear", "tramp_rear"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def his_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("car") / "f.toml"
    assert main(["vehicle", "--preset", "full_car_roll_his", "--write", str(path)]) == 0
    return path


def test_list_presets(capsys):
    code, out, _ = run(capsys, "vehicle", "--list-presets")
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == list(PRESETS)


def test_the_done_when_chain(capsys, his_file):
    assert load(his_file).name == "full_car_roll_his"
    code, out, _ = run(capsys, "modes", "--vehicle", str(his_file), "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"his", "equivalent_bounce", "equivalent_roll", "equivalent_realistic"}
    assert set(data["his"]) == BODY | HOPS
    assert set(data["his"]["roll"]) == {"f_hz", "zeta"}
    # the equivalents carry what was matched: the bounce car the HIS bounce eigenvalue,
    # the roll car the roll eigenvalue, the realistic car the roll frequency with bars
    for name, mode in (("equivalent_bounce", "bounce"), ("equivalent_roll", "roll")):
        for key in ("f_hz", "zeta"):
            assert data[name]["modes"][mode][key] == pytest.approx(data["his"][mode][key],
                                                                   rel=1e-6)
    real = data["equivalent_realistic"]
    assert real["modes"]["roll"]["f_hz"] == pytest.approx(data["his"]["roll"]["f_hz"], rel=1e-6)
    assert real["k"] == pytest.approx(data["equivalent_bounce"]["k"])
    assert set(real["anti_roll_bars"]) == {"fl-fr", "rl-rr"}
    code, out, _ = run(capsys, "stiffness", "--vehicle", str(his_file), "--json")
    assert code == 0
    k = json.loads(out)
    assert set(k) == {"car", "equivalent_bounce", "equivalent_roll", "equivalent_realistic"}
    assert set(k["car"]) == {"bounce", "pitch", "roll", "warp"}
    # what the HIS buys: the realistic (bar) car needs more warp stiffness for its roll
    assert k["equivalent_realistic"]["warp"] > 2 * k["car"]["warp"]


def test_conventional_corner_file_in_the_commands_that_take_it(capsys, tmp_path):
    path = tmp_path / "c.toml"
    code, out, _ = run(capsys, "vehicle", "--preset", "full_car_conventional", "--write", str(path))
    assert code == 0 and out.startswith("wrote the full_car_conventional vehicle")
    code, out, _ = run(capsys, "modes", "--vehicle", str(path), "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"car"} and set(data["car"]) == BODY | AXLES
    code, out, _ = run(capsys, "stiffness", "--vehicle", str(path), "--json")
    assert code == 0 and set(json.loads(out)) == {"car"}
    code, out, _ = run(capsys, "frf", "--vehicle", str(path), "--freqs", "0,1", "--json")
    assert code == 0
    frf = json.loads(out)
    per = frf["vehicles"]["car"]
    assert set(per) == {"fl", "fr", "rl", "rr"}
    assert set(per["fl"]) == {"z_fl", "z_fr", "z_rl", "z_rr", "z", "theta", "phi"}
    # static: a common road lift moves every wheel and the body by the lift
    for dof in ("z_fl", "z_rr", "z"):
        lift = sum(per[c][dof]["abs"][0] * np.exp(1j * np.radians(per[c][dof]["phase_deg"][0]))
                   for c in per)
        assert lift == pytest.approx(1.0, abs=1e-9)
    code, out, _ = run(capsys, "vehicle", "--show", str(path))
    assert code == 0 and "anti-roll bar fl-fr" in out
    # the commands that still take half-cars only say so in one line, status 2
    code, out, _ = run(capsys, "check", "--vehicle", str(path), "--json")
    assert code == 0 and json.loads(out)["max_rel_err_mag"] == pytest.approx(0.0, abs=1e-9)
    code, out, _ = run(capsys, "rms", "--vehicle", str(path), "--speed", "20", "--json")
    assert code == 0 and set(json.loads(out)["vehicles"]) == {"car"}
    # an infinite band has no quadrature and no delay approximant: one line, status 2
    code, out, err = run(capsys, "rms", "--vehicle", str(path), "--band", "0,inf",
                         "--method", "h2")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "corner-form" in err


def test_half_car_stiffness_json(capsys):
    code, out, _ = run(capsys, "stiffness", "--json")
    assert code == 0
    k = json.loads(out)
    assert set(k) == {"car", "equivalent_bounce", "equivalent_roll"}
    assert set(k["car"]) == {"bounce", "roll"}


def test_preset_needs_write(capsys):
    code, _, err = run(capsys, "vehicle", "--preset", "full_car_roll_his")
    assert code == 2 and "--" in err


def test_full_car_report(capsys, his_file, tmp_path):
    from hisride.publish import MARKER
    from hisride.report_car import RIDE_METHODS, car_report_files
    out = tmp_path / "rep"
    code, stdout, err = run(capsys, "report", "--vehicle", str(his_file), "--out", str(out),
                            "--quiet")
    assert code == 0, err
    assert RIDE_METHODS in stdout
    names = {p.name for p in out.iterdir()}
    assert names == set(car_report_files(car=load(his_file))) | {MARKER}
    assert {"roll_frf.png", "roll_step.png", "step_steer.png", "understeer_split.png",
            "tradeoff.png"} <= names
    results = json.loads((out / "results.json").read_text())
    assert set(results["modes"]["his"]) == BODY | HOPS
    assert results["stiffness"]["car"]["warp"] < results["stiffness"]["equivalent_realistic"]["warp"]
    assert results["vehicle_toml"] == his_file.read_text()
    ride = results["rms"]["quadrature"]["vehicles"]
    assert set(ride["his"]) == {"10", "30"} and "pitch_acc_we" in ride["his"]["10"]
    html = (out / "index.html").read_text()
    assert html.count("<img") == len(results["figures"]) == 14
    hand = results["handling"]
    assert set(hand["static"]) == set(results["modes"])       # keyed by the fleet's names
    assert hand["step_steer"]["his"]["ay_g"] == 0.4 and hand["step_steer"]["his"]["speed"] == 25
    assert "Handling" in html
    assert set(results["wheelbase_filtering_speeds_m_s"]) == {"bounce", "pitch"}
    assert results["lti"]["max_rel_err_mag"] <= 0.01
    # both methods, each car and speed, within 2 % (measured 0.08 %)
    h2 = results["rms"]["h2"]["vehicles"]
    assert set(h2) == set(ride) and results["rms"]["h2"]["route"] == "modal"
    for name, per in ride.items():
        for speed, vals in per.items():
            for key, value in vals.items():
                assert h2[name][speed][key] == pytest.approx(value, rel=0.02), (name, key)
    assert results["rms_agreement"]["max_rel_diff"] < 0.02
    assert "exact axle delay" in html and f"{100 * results['rms_agreement']['max_rel_diff']:.2f} %" in html
    # a directory of the user's is refused (replacing a previous report is the
    # publication of tests/test_report.py, shared through hisride.publish)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    code, _, err = run(capsys, "report", "--vehicle", str(his_file), "--out", str(mine))
    assert code == 2 and (mine / "notes.txt").read_text() == "keep"


def test_full_car_lti_in_the_cli(capsys, his_file):
    code, out, _ = run(capsys, "check", "--vehicle", str(his_file), "--json")
    data = json.loads(out)
    assert code == 0 and data["within_bounds"]
    assert data["max_rel_err_mag"] <= 0.01 and data["max_err_phase_deg"] <= 1.0
    assert set(data["modes_ss_vs_exact"]) == BODY | HOPS
    # an explicit low order that misses the bound: status 1
    code, out, _ = run(capsys, "check", "--vehicle", str(his_file), "--branches", "0")
    assert code == 1 and "OUT OF BOUNDS" in out
    code, out, _ = run(capsys, "modes", "--vehicle", str(his_file), "--method", "ss", "--json")
    ss = json.loads(out)
    code, out, _ = run(capsys, "modes", "--vehicle", str(his_file), "--json")
    ex = json.loads(out)
    for label, m in ex["his"].items():
        assert ss["his"][label]["f_hz"] == pytest.approx(m["f_hz"], rel=2e-3), label


def test_a_full_car_whose_wheels_are_off_two_paths_has_no_h2_table():
    # the rear wheels off the front wheels' paths: no H2 route; the report keeps
    # the quadrature table and says why
    from dataclasses import replace

    from hisride import Road
    from hisride.car.io import preset
    from hisride.report_car import h2_table, ride_summary
    car = preset("full_car_conventional")
    wide = replace(car, corners=tuple(replace(c, y=1.08 * c.y) if c.x < 0 else c
                                      for c in car.corners))
    table, agree, why = h2_table({"car": wide}, Road(), (10.0,), (0.0, 20.0), {})
    assert table is None and agree is None and "two wheel paths" in why
    assert "H2 route does not apply" in ride_summary(agree, why)
    q = {"car": {"10": {"bounce_acc_wk": 0.3}}}
    table, agree, why = h2_table({"car": car}, Road(), (10.0,), (0.0, 20.0), q)
    assert why is None and agree["vehicle"] == "car" and "bounce_acc_wk" in table["car"]["10"]


def test_a_conventional_car_has_no_his_tradeoff_in_its_handling_section(tmp_path):
    # the trade-off compares the HIS family with its conventional one: a car
    # without hydraulics gets the rest of the section (it used to stop there)
    from hisride.car.io import preset
    from hisride.report_handling import handling_files, handling_section, handling_steps
    car = preset("full_car_conventional")
    steps = []
    section = handling_section({"car": car}, tmp_path, progress=steps.append)
    assert "tradeoff" not in section.results and "step_steer" in section.results
    assert sorted(p.name for p, _ in section.figures) == sorted(handling_files(car))
    assert "tradeoff.png" not in handling_files(car) and len(steps) == handling_steps(car) == 2
    assert "tradeoff.png" in handling_files(preset("full_car_roll_his"))
