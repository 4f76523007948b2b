"""The command line: JSON contracts, tables, one-line errors with status 2."""
import json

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


def test_vehicle_file_option(capsys, car, tmp_path):
    import hisride
    path = hisride.save_vehicle(car.conventional(20e3, 1500.0, name="c"), tmp_path / "c.toml")
    code, out, _ = run(capsys, "modes", "--json", "--vehicle", str(path))
    assert code == 0 and "his" in json.loads(out)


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


def test_report_writes_the_frf_figure(capsys, tmp_path):
    code, out, _ = run(capsys, "report", "--out", str(tmp_path / "r"))
    assert code == 0
    assert (tmp_path / "r" / "figure2_frf.png").stat().st_size > 10_000


def test_python_dash_m(tmp_path):
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, "-m", "hisride", "weighting", "Wk", "--freqs", "1",
                           "--json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0 and json.loads(proc.stdout)["freqs_hz"] == [1.0]
    proc = subprocess.run([sys.executable, "-m", "hisride", "rms", "--speed", "0"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
