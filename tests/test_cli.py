"""The command line: JSON contracts, tables, one-line errors with status 2."""
import json

import numpy as np
import pytest

from hisride.cli import main

MODE_KEYS = {"bounce", "roll", "hop_bounce", "hop_roll"}


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_modes_json(capsys, fleet):
    code, out, _ = run(capsys, "modes", "--json")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"his", "equivalent_bounce", "equivalent_roll"}
    assert set(data["his"]) == MODE_KEYS
    assert set(data["his"]["roll"]) == {"f_hz", "zeta"}
    for name in ("equivalent_bounce", "equivalent_roll"):
        assert set(data[name]) == {"k", "c", "modes"}
        assert set(data[name]["modes"]) == MODE_KEYS
    assert data["his"]["roll"]["f_hz"] == pytest.approx(fleet.modes.roll.f_hz)
    assert data["equivalent_roll"]["modes"]["roll"]["zeta"] == pytest.approx(fleet.modes.roll.zeta)


def test_modes_table(capsys):
    code, out, _ = run(capsys, "modes")
    assert code == 0 and "hop_roll" in out and "k_e" in out


def test_frf_json(capsys):
    code, out, _ = run(capsys, "frf", "--freqs", "0.5,1,2", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["freqs_hz"] == [0.5, 1.0, 2.0]
    assert set(data["vehicles"]) == {"his", "equivalent_bounce", "equivalent_roll"}
    his = data["vehicles"]["his"]
    assert set(his) == {"left", "right"}
    assert set(his["left"]) == {"y_wl", "y_wr", "y", "theta"}
    assert len(his["left"]["theta"]["abs"]) == 3 and len(his["right"]["y"]["phase_deg"]) == 3


def test_frf_json_ss_matches_exact(capsys):
    assert main(["frf", "--freqs", "1,5", "--json"]) == 0
    ex = json.loads(capsys.readouterr().out)
    assert main(["frf", "--freqs", "1,5", "--json", "--method", "ss"]) == 0
    ss = json.loads(capsys.readouterr().out)
    a = ss["vehicles"]["his"]["left"]["theta"]["abs"]
    b = ex["vehicles"]["his"]["left"]["theta"]["abs"]
    assert a == pytest.approx(b, rel=0.01)


def test_frf_table(capsys):
    code, out, _ = run(capsys, "frf", "--freqs", "1")
    assert code == 0 and "theta" in out


def test_vehicle_file_option(capsys, car, fleet, tmp_path):
    """The file's car is the one analysed: doubling the body's roll inertia in the
    file lowers the roll mode by about 1/sqrt(2) (body-dominated; 2 % for the
    wheels' share) and leaves bounce alone (symmetric car: bounce and roll
    decouple), exactly as the library computes for that car."""
    import dataclasses
    import hisride
    heavy = dataclasses.replace(car, name="heavy-roll", body=dataclasses.replace(
        car.body, roll_inertia=2 * car.body.roll_inertia))
    path = hisride.save_vehicle(heavy, tmp_path / "heavy.toml")
    code, out, _ = run(capsys, "modes", "--json", "--vehicle", str(path))
    assert code == 0
    his = json.loads(out)["his"]
    expected = hisride.exact_modes(heavy)
    assert his["roll"]["f_hz"] == pytest.approx(expected.roll.f_hz, rel=1e-9)
    assert his["roll"]["f_hz"] == pytest.approx(fleet.modes.roll.f_hz / np.sqrt(2), rel=0.02)
    assert his["bounce"]["f_hz"] == pytest.approx(fleet.modes.bounce.f_hz, rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["frf", "--freqs", "a,b"],
    ["frf", "--freqs", "-1"],
    ["frf"],
    ["modes", "--vehicle", "/nonexistent/car.toml"],
    ["modes", "--bogus"],
    ["nosuchcommand"],
    [],
])
def test_bad_input_is_one_line_and_status_2(capsys, argv):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_malformed_vehicle_file(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[body]\nmass = -3\n')
    code, _, err = run(capsys, "modes", "--vehicle", str(bad))
    assert code == 2 and err.count("\n") == 1


def test_python_dash_m(tmp_path):
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "hisride", "weighting", "Wk", "--freqs", "1",
                           "--json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0 and json.loads(proc.stdout)["freqs_hz"] == [1.0]
    proc = subprocess.run([sys.executable, "-m", "hisride", "rms", "--speed", "0"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


# --- issue 8: an equivalent that cannot exist --------------------------------------

WHY = "the roll eigenvalue needs k_e < 0"


def _without(fl, name="equivalent_roll", why=WHY):
    """A hand-made fleet whose ``name`` equivalent could not be built."""
    import dataclasses
    return dataclasses.replace(fl, **{name: None}, errors={name: why})


@pytest.fixture
def no_roll(monkeypatch, fleet):
    import hisride.cli as cli
    monkeypatch.setattr(cli, "fleet", lambda v, **kw: _without(fleet))


def _one_warning(err, needle):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hisride: warning: ") and needle in lines[0], err


def test_missing_equivalent_modes_json(capsys, no_roll, fleet):
    code, out, err = run(capsys, "modes", "--json")
    assert code == 0
    _one_warning(err, WHY)
    data = json.loads(out)
    assert data["equivalent_roll"] is None and data["equivalent_roll_error"] == WHY
    assert data["his"]["roll"]["f_hz"] == pytest.approx(fleet.modes.roll.f_hz)
    assert set(data["equivalent_bounce"]) == {"k", "c", "modes"}


def test_missing_equivalent_modes_table(capsys, no_roll):
    code, out, err = run(capsys, "modes")
    assert code == 0
    _one_warning(err, "equivalent roll")
    assert "equivalent_bounce  bounce" in out and "equivalent_roll    bounce" not in out
    assert f"equivalent_roll: none ({WHY})" in out


@pytest.mark.parametrize("argv", [["frf", "--freqs", "1,2", "--json"],
                                  ["rms", "--speed", "10", "--json"],
                                  ["check", "--json"]])
def test_missing_equivalent_other_commands_json(capsys, no_roll, argv):
    code, out, err = run(capsys, *argv)
    assert code == 0
    _one_warning(err, WHY)
    data = json.loads(out)
    per = data["vehicles"]
    assert per["equivalent_roll"] is None and per["equivalent_roll_error"] == WHY
    assert per["his"] is not None and per["equivalent_bounce"] is not None
    if argv[0] == "check":
        assert data["n_states"]["equivalent_roll"] is None
        assert set(data["n_states"]) == {"his", "equivalent_bounce", "equivalent_roll",
                                         "equivalent_roll_error"}


def test_missing_equivalent_rms_table(capsys, no_roll):
    code, out, err = run(capsys, "rms", "--speed", "10")
    assert code == 0
    _one_warning(err, WHY)
    rows = [line.split()[0] for line in out.splitlines()[2:]]
    assert rows == ["his", "equivalent_bounce"]


def _no_roll_car(tmp_path):
    """A real design (stiff accumulators, a very restrictive accumulator valve)
    for which no conventional car has the HIS car's roll eigenvalue."""
    import hisride
    from variants import redesigned
    car = redesigned(hisride.typical(), 0.2e-3, 1.5e8, 1.2e9)
    return hisride.save_vehicle(car, tmp_path / "no_roll.toml")


def test_real_car_without_equivalent_roll(capsys, tmp_path):
    path = _no_roll_car(tmp_path)
    code, out, err = run(capsys, "modes", "--json", "--vehicle", str(path))
    assert code == 0
    _one_warning(err, "no equivalent roll car")
    data = json.loads(out)
    assert data["equivalent_roll"] is None and "k_e" in data["equivalent_roll_error"]
    assert data["equivalent_bounce"]["k"] > 0


# --- issue 14: non-finite results, warnings, signals -------------------------------

def _one_error(err, *needles):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hisride: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_huge_road_coefficient_names_the_flag(capsys, json_flag):
    code, out, err = run(capsys, "rms", "--road-c", "1e300", "--speed", "10", *json_flag)
    assert code == 2 and out == ""
    _one_error(err, "--road-c = 1e+300")
    assert "JSON compliant" not in err


def test_non_finite_rms_names_speed_and_road(capsys, monkeypatch):
    import hisride.ride as ride
    real = ride.rms_table

    def overflowing(vehicles, road, speeds, *a, **kw):
        table = real(vehicles, road, speeds, *a, **kw)
        table.values["his"][speeds[-1]]["tyre_force_left"] = float("inf")
        return table
    monkeypatch.setattr(ride, "rms_table", overflowing)
    for json_flag in ([], ["--json"]):
        code, out, err = run(capsys, "rms", "--speed", "10,30", *json_flag)
        assert code == 2 and out == ""
        _one_error(err, "non-finite RMS in vehicles.his.30.tyre_force_left", "--speed 30",
                   "c = 5e-07")


@pytest.mark.parametrize("speed", ["1e300", "1e-300", "0", "-10", "nan", "inf", "151", "0.09"])
def test_speed_out_of_range_names_the_flag(capsys, speed):
    from hisride.road import SPEED_RANGE
    code, out, err = run(capsys, "rms", "--speed", speed, "--json")
    assert code == 2 and out == ""
    _one_error(err, "--speed = ", f"[{SPEED_RANGE[0]:g}, {SPEED_RANGE[1]:g}] [m/s]")


def test_fractional_speed_h2(capsys):
    code, out, err = run(capsys, "rms", "--method", "h2", "--speed", "12.5", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert set(data["vehicles"]["his"]) == {"12.5"}
    assert 0 < data["vehicles"]["his"]["12.5"]["bounce_acc_wk"] < 10


def test_non_finite_json_is_refused_with_its_key_path(capsys, monkeypatch):
    import hisride.iso2631 as iso
    monkeypatch.setattr(iso, "weighting_abs", lambda name, f: np.array([1.0, np.nan]))
    code, out, err = run(capsys, "weighting", "Wk", "--freqs", "1,2", "--json")
    assert code == 2 and out == ""
    _one_error(err, "non-finite", "abs[1]")


def test_non_finite_table_is_refused(capsys, monkeypatch):
    import hisride.cli as cli
    monkeypatch.setattr(cli, "frf", lambda v, f, method="exact": np.full((len(f), 4, 2), np.inf))
    code, out, err = run(capsys, "frf", "--freqs", "1")
    assert code == 2 and out == ""
    _one_error(err, "non-finite FRF", "vehicles.his.left.y_wl.abs[0]")


def test_numeric_warning_behind_a_broken_result_is_named_in_the_error(capsys, monkeypatch):
    import hisride.iso2631 as iso

    def overflowing(name, f):
        return np.asarray(f) * np.float64(1e308) * 10.0   # RuntimeWarning: overflow
    monkeypatch.setattr(iso, "weighting_abs", overflowing)
    code, out, err = run(capsys, "weighting", "Wk", "--freqs", "1", "--json")
    assert code == 2 and out == ""
    _one_error(err, "non-finite", "overflow encountered")


def test_warnings_are_one_line_each(capsys, monkeypatch, fleet):
    import warnings

    import hisride.cli as cli

    def noisy(v, **kw):
        np.float64(1e308) * 10.0                       # numpy RuntimeWarning, benign here
        warnings.warn("first line\n  second line\n  third line", UserWarning)
        return fleet
    monkeypatch.setattr(cli, "fleet", noisy)
    code, out, err = run(capsys, "modes", "--json")
    assert code == 0 and json.loads(out)["his"]
    lines = err.strip().splitlines()
    assert len(lines) == 2 and all(x.startswith("hisride: warning: ") for x in lines), err
    assert "first line second line third line" in err and "overflow" in err


def test_explicit_order_missing_the_bound_is_one_line_and_status_1(capsys):
    code, out, err = run(capsys, "check", "--branches", "0", "--json")
    assert code == 1
    assert json.loads(out)["within_bounds"] is False
    lines = err.strip().splitlines()
    assert lines and all(x.startswith("hisride: warning: ") for x in lines), err
    assert "branches=0" in err and "Traceback" not in err


@pytest.mark.parametrize("value", ["17", "-1", "x", "2.5", ""])
def test_branches_is_bounded(capsys, value):
    code, out, err = run(capsys, "check", "--branches", value)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--branches" in lines[0] and "0 <= N <= 16" in lines[0]


def test_ctrl_c_is_one_line_and_status_130(capsys, monkeypatch):
    import hisride.cli as cli

    def interrupted(v, **kw):
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "fleet", interrupted)
    for argv in (["modes"], ["rms", "--json"], ["frf", "--freqs", "1"], ["check"]):
        code, out, err = run(capsys, *argv)
        assert (code, out, err) == (130, "", "hisride: interrupted\n")


def test_sigterm_is_one_line_and_status_143(capsys, monkeypatch):
    import os
    import signal
    import time

    import hisride.cli as cli

    def terminated(v, **kw):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)            # the handler raises before this ends
        raise AssertionError("SIGTERM was not handled")
    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(cli, "fleet", terminated)
    code, out, err = run(capsys, "modes")
    assert (code, out, err) == (143, "", "hisride: terminated\n")
    assert signal.getsignal(signal.SIGTERM) is before


def test_unexpected_exception_is_one_line(capsys, monkeypatch):
    import hisride.cli as cli

    def broken(v, **kw):
        raise RuntimeError("something\nbroke")
    monkeypatch.setattr(cli, "fleet", broken)
    code, out, err = run(capsys, "modes")
    assert code == 2 and out == ""
    assert err == "hisride: internal error: RuntimeError: something broke (please report)\n"


# --- issue 14: bad input at the surface ---------------------------------------------

@pytest.mark.parametrize("argv,needles", [
    (["modes", "--vehicle", ""], ["vehicle file"]),
    (["rms", "--vehicle", "", "--json"], ["vehicle file"]),
    (["vehicle", "--show", ""], ["vehicle file"]),
    (["vehicle", "--write", ""], ["--write", "file name"]),
    (["rms", "--iso-class", "C", "--road-c", "1e-6"], ["--iso-class", "--road-c"]),
    (["rms", "--iso-class", "C", "--road-w", "1.5"], ["--iso-class", "--road-w"]),
    (["rms", "--iso-class", "C", "--sided", "one"], ["--iso-class", "--sided"]),
    (["rms", "--road-w", "5"], ["--road-w = 5.0"]),
    (["rms", "--road-c", "-1"], ["--road-c = -1.0"]),
    (["rms", "--speed", "10,10"], ["--speed", "distinct"]),
    (["rms", "--speed", ","], ["--speed", "at least one"]),
])
def test_more_bad_input_is_one_line(capsys, argv, needles):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_directory_as_vehicle(capsys, tmp_path):
    code, out, err = run(capsys, "modes", "--vehicle", str(tmp_path))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "directory" in err.lower()


def test_iso_class_alone_and_explicit_road_flags(capsys):
    code, out, _ = run(capsys, "rms", "--iso-class", "C", "--speed", "10", "--json")
    assert code == 0
    iso = json.loads(out)
    assert iso["road"] == {"c": pytest.approx(2.56e-6), "w": 1.0, "sided": "one"}
    code, out, _ = run(capsys, "rms", "--road-c", "2.56e-6", "--road-w", "1", "--speed", "10",
                       "--json")
    assert code == 0
    explicit = json.loads(out)
    assert explicit["vehicles"]["his"]["10"]["bounce_acc_wk"] == pytest.approx(
        iso["vehicles"]["his"]["10"]["bounce_acc_wk"], rel=1e-9)


@pytest.mark.parametrize("kind", ["fifo", "/dev/zero"])
@pytest.mark.parametrize("command", [["modes"], ["report", "--quiet"]])
def test_special_files_as_vehicle(tmp_path, kind, command):
    """Neither blocks on a FIFO nor reads /dev/zero forever: one line, status 2
    (in a subprocess with a timeout and a memory cap, so a regression fails
    instead of hanging the suite)."""
    import os
    import resource
    import subprocess
    import sys
    if kind == "fifo":
        path = tmp_path / "car.toml"
        os.mkfifo(path)
    else:
        path = kind

    def cap_memory():
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
    argv = [sys.executable, "-m", "hisride", *command, "--vehicle", str(path)]
    if command[0] == "report":
        argv += ["--out", str(tmp_path / "rep")]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=60, cwd=tmp_path,
                          preexec_fn=cap_memory)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert proc.stdout == ""
    assert not (tmp_path / "rep").exists()


def _toml_value(data, dotted: str):
    """Follow a parameter_rows path (``a.b[2].c``) through parsed TOML."""
    import re
    node = data
    for part in dotted.split("."):
        m = re.fullmatch(r"(\w+)((?:\[\d+\])*)", part)
        node = node[m.group(1)]
        for idx in re.findall(r"\[(\d+)\]", m.group(2)):
            node = node[int(idx)]
    return node


def test_vehicle_show_prints_the_file_paths(capsys, tmp_path):
    import hisride
    from hisride.io import tomllib
    from variants import two_accumulators
    path = hisride.save_vehicle(two_accumulators(hisride.typical()), tmp_path / "two.toml")
    data = tomllib.loads(path.read_text())
    code, out, _ = run(capsys, "vehicle", "--show", str(path))
    assert code == 0
    assert "cylinder_left" not in out and "hydraulics.cylinders.left.bore" in out
    rows = [line.split()[:2] for line in out.splitlines()[1:]]
    rows = rows[:[r[0] for r in rows].index("derived")]
    assert len(rows) > 40
    for key, shown in rows:
        value = _toml_value(data, key)
        if key.endswith("ports"):
            assert shown == value[0]
        elif isinstance(value, float):
            assert float(shown) == pytest.approx(value, rel=1e-5), key
        else:
            assert shown == str(value), key
