"""Ride records, ``hisride simulate`` and the validity map (issue 15, items 5-6)."""

import json
import math

import numpy as np
import pytest

import hisride
from hisride.cli import main
from hisride.errors import ParameterError
from hisride.nonlinear import (Bump, example_car, linearised, parse_event, ride_record,
                               validity_map)
from hisride.road import Road


@pytest.fixture(scope="module")
def car():
    return example_car()


def test_parse_event():
    b = parse_event("pothole:0.03:0.4:left", 20.0, 1.0)
    assert isinstance(b, Bump) and b.height == -0.03 and b.length == 0.4
    assert tuple(b.tracks) == (1.0, 0.0) and b.start == 1.0 and b.end == pytest.approx(1.02)
    assert parse_event("bump:0.05", 10.0, 0.5).length == 0.5
    for bad in ("bump", "bump:x", "hump:0.05", "bump:0.05:0.5:middle", "bump:-1", "bump:2",
                "bump:0.05:0:both", "bump:nan"):
        with pytest.raises(ParameterError, match="event"):
            parse_event(bad, 20.0, 0.0)


def test_linearised_is_linear(car):
    from hisride.nonlinear import NonlinearModel
    lin = linearised(car)
    assert NonlinearModel(lin).linear and not NonlinearModel(car).linear
    v = hisride.typical()
    assert linearised(v) is v
    for s in (10.0, 30.0):
        a, b = hisride.rms_quadrature(lin, Road(), s), hisride.rms_quadrature(car, Road(), s)
        assert a == b


def test_linear_record_matches_the_lti_simulation(car):
    """The linear ride record against the first wave's LTI simulation
    (control.forced_response, periodic steady state) on the same seeded road:
    the RMS agree to the integrator's error and the warm-up's residual
    transient (1 %)."""
    lin = linearised(car)
    rec = ride_record(lin, Road(), 20.0, 20.0, np.random.default_rng(3), model="linear")
    ref = hisride.simulate(lin, Road(), 20.0, 20.0, 1000.0, np.random.default_rng(3))
    want = ref.rms()
    got = rec.rms()
    for k in ("bounce_acc", "roll_acc", "tyre_force_left", "deflection_left", "bounce_acc_wk",
              "roll_acc_we"):
        assert got[k] == pytest.approx(want[k], rel=0.01), k
    # and the seeded road is the same record
    assert np.allclose(rec.xi, ref.xi, atol=1e-9)


def test_record_contract(car):
    rec = ride_record(car, Road(), 20.0, 2.0, np.random.default_rng(1), warmup=0.5,
                      event="bump:0.03")
    d = rec.as_dict()
    assert d["model"] == "nonlinear" and d["duration_s"] == 2.0 and d["realtime_factor"] > 0
    for k in ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left"):
        assert math.isfinite(d["rms"][k]) and d["rms"][k] > 0
    for k in ("pressure_A_max", "pressure_B_max", "deflection_left_max"):
        assert k in d["peak"]
    # absolute pressures about the static 1.5 MPa
    assert d["peak"]["pressure_A_min"] < 1.5e6 < d["peak"]["pressure_A_max"]
    json.dumps(d, allow_nan=False)
    # the event is in the road heights: 3 cm under both wheels 0.5 s in
    i = int(0.5 * 1000) + 13
    assert rec.xi[0, i] - rec.xi[0, i - 20] > 0.01


def test_weak_orifice_record_is_the_linear_record():
    weak = example_car(coefficient=1e6)
    a = ride_record(weak, Road(), 20.0, 2.0, np.random.default_rng(2), warmup=0.5).rms()
    b = ride_record(weak, Road(), 20.0, 2.0, np.random.default_rng(2), warmup=0.5,
                    model="linear").rms()
    for k in a:
        # gas law and stroke terms stay: second order in the small amplitude
        assert a[k] == pytest.approx(b[k], rel=2e-3), k


def test_record_refusals(car):
    rng = np.random.default_rng(1)
    with pytest.raises(ParameterError, match="model"):
        ride_record(car, Road(), 20.0, 1.0, rng, model="exact")
    with pytest.raises(ParameterError, match="duration"):
        ride_record(car, Road(), 20.0, 0.0, rng)
    with pytest.raises(ParameterError, match="fs"):
        ride_record(car, Road(), 20.0, 1.0, rng, fs=100.0)
    with pytest.raises(ParameterError, match="v"):
        ride_record(hisride.fleet(hisride.typical()).vehicles["equivalent_roll"], Road(), 20.0,
                    1.0, rng)


def test_cli_simulate(tmp_path, capsys):
    f = tmp_path / "nl.toml"
    assert main(["vehicle", "--write", str(f), "--nonlinear"]) == 0
    capsys.readouterr()
    assert main(["simulate", "--vehicle", str(f), "--speed", "20", "--duration", "2",
                 "--seed", "1", "--model", "nonlinear", "--event", "bump:0.05", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"model", "duration_s", "rms", "peak", "realtime_factor"}
    assert d["model"] == "nonlinear" and d["duration_s"] == 2.0
    assert {"bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left"} <= set(d["rms"])
    assert {"pressure_A_max", "pressure_B_max", "deflection_left_max"} <= set(d["peak"])
    png = tmp_path / "sim.png"
    assert main(["simulate", "--vehicle", str(f), "--duration", "1", "--iso-class", "C",
                 "--model", "equivalent-linear", "--out", str(png)]) == 0
    out = capsys.readouterr().out
    assert "equivalent-linear model" in out and png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, what", [
    (["--duration", "0"], "--duration"),
    (["--event", "hump:1"], "event"),
    (["--iso-class", "C", "--road-c", "1e-6"], "--iso-class"),
    (["--fs", "50"], "fs"),
    (["--speed", "10,20"], "--speed"),
])
def test_cli_simulate_refusals(argv, what, capsys, tmp_path):
    assert main(["simulate", "--duration", "1", *argv] if "--duration" not in argv
                else ["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert what in err and len(err.strip().splitlines()) == 1


def test_cli_simulate_refuses_a_corner_car(capsys, tmp_path):
    f = tmp_path / "full.toml"
    assert main(["vehicle", "--write", str(f), "--preset", "full_car_roll_his"]) == 0
    assert main(["simulate", "--vehicle", str(f), "--duration", "1"]) == 2
    assert "half-car" in capsys.readouterr().err
    assert main(["vehicle", "--write", str(f), "--preset", "full_car_roll_his",
                 "--nonlinear"]) == 2


def test_validity_map_small(car):
    """A small map: the linear model's error grows with the road's roughness,
    the equivalent-linear one is much closer on a rough road."""
    vm = validity_map(car, classes="AD", speeds=(20.0,), seeds=(1, 2), duration=4.0)
    assert not vm.failures
    for k in ("bounce_acc_wk", "deflection_left"):
        assert abs(vm.linear[("D", 20.0)][k]) > abs(vm.linear[("A", 20.0)][k])
        assert abs(vm.equivalent[("D", 20.0)][k]) < 0.5 * abs(vm.linear[("D", 20.0)][k])
    d = vm.as_dict()
    json.dumps(d, allow_nan=False)
    assert set(d["cells"]) == {"A@20", "D@20"}
    fig, axes = vm.plot()
    assert axes.shape == (2, 4)


def test_report_has_the_validity_section(car, tmp_path, monkeypatch):
    import hisride.report_nonlinear as rn
    from hisride.report import build_report
    monkeypatch.setattr(rn, "CAMPAIGN", {"classes": "AC", "speeds": (20.0,), "seeds": (1,),
                                         "duration": 2.0})
    rep = build_report(car, tmp_path / "rep", speeds=(20.0,), quiet=True)
    assert "validity_map.png" in rep.files
    res = json.loads((tmp_path / "rep" / "results.json").read_text())
    nl = res["nonlinear"]
    assert set(nl["validity_map"]["cells"]) == {"A@20", "C@20"}
    eq = nl["equivalent_linear"]["rms"]["20"]["bounce_acc_wk"]
    lin = res["rms"]["quadrature"]["vehicles"]["his"]["20"]["bounce_acc_wk"]
    assert eq > 1.1 * lin          # orifices stiffen on the average road
    md = (tmp_path / "rep" / "index.md").read_text()
    assert "Nonlinear elements: where the linear answers hold" in md
    finding = next(x for x in res["reading"] if x.startswith("Nonlinear elements"))
    assert "of 2 cells" in finding
    # a linear car gets no section
    assert rn.nonlinear_files(hisride.typical()) == ()


def test_pieces_on_any_sample_grid(car):
    """An odd rate and piece length: the record has its samples, and cutting
    the integration into pieces (the state carried over) changes nothing but
    the Newton iterations' rounding."""
    kw = dict(model="nonlinear", fs=1234.5, warmup=0.31)
    one = ride_record(car, Road(), 20.0, 1.3, np.random.default_rng(4), chunk_s=10.0, **kw)
    cut = ride_record(car, Road(), 20.0, 1.3, np.random.default_rng(4), chunk_s=0.37, **kw)
    assert one.t.size == cut.t.size == round(1.3 * 1234.5)
    for k, y in one.outputs.items():
        assert np.max(np.abs(cut.outputs[k] - y)) <= 1e-4 * np.max(np.abs(y)), k
