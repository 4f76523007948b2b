"""hisride report, hisride vehicle, the examples, and bad input at the surface."""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import hisride
from hisride.cli import main
from hisride.report import build_report

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"index.md", "index.html", "results.json", "rms.csv", "figure2_frf.png",
            "psd_10ms.png", "psd_30ms.png", "bode_exact_vs_lti.png", "pole_map.png",
            "rms_bars.png"}


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "hisride-report"
    code = main(["report", "--out", str(out), "--quiet"])
    assert code == 0
    return out


def test_report_writes_every_file(report_dir):
    assert {p.name for p in report_dir.iterdir()} == EXPECTED
    for name in EXPECTED:
        assert (report_dir / name).stat().st_size > 1000, name
    assert not [p for p in report_dir.parent.iterdir() if p.name.startswith(".")]


def test_results_json_carries_everything(report_dir):
    data = json.loads((report_dir / "results.json").read_text())
    assert data["hisride_version"] == hisride.__version__
    from hisride.io import vehicle_from_dict, tomllib
    assert vehicle_from_dict(tomllib.loads(data["vehicle_toml"])) == hisride.typical()
    assert set(data["modes"]) == {"exact", "ss"}
    assert set(data["modes"]["exact"]["his"]) == {"bounce", "roll", "hop_bounce", "hop_roll"}
    for method in ("quadrature", "h2"):
        rms = data["rms"][method]
        assert rms["method"] == method and set(rms["vehicles"]["his"]) == {"10", "30"}
    acc = data["accuracy"]["vehicles"]["his"]
    assert acc["max_rel_err_mag"] <= 0.01 and acc["max_err_phase_deg"] <= 1.0
    assert data["derived"]["his_roll_stiffness"] > data["derived"]["his_bounce_stiffness"]
    assert data["road_filters"]["in_phase_max_error_db"] < 0.05
    assert len(data["reading"]) >= 9
    assert set(data["figures"]) == {n for n in EXPECTED if n.endswith(".png")}


def test_rms_csv_and_changes_against_his(report_dir):
    rows = list(csv.DictReader((report_dir / "rms.csv").open()))
    assert len(rows) == 3 * 2 * 8
    his = [r for r in rows if r["vehicle"] == "his"]
    assert all(float(r["change_vs_his_percent"]) == 0.0 for r in his)
    for r in rows:
        q, h = float(r["rms_quadrature"]), float(r["rms_h2"])
        assert abs(h / q - 1) < 0.02


def test_index_is_self_contained_and_reads_from_numbers(report_dir):
    html = (report_dir / "index.html").read_text()
    assert html.count("data:image/png;base64,") == 6
    assert "src='http" not in html and 'src="http' not in html
    md = (report_dir / "index.md").read_text()
    for section in ("Vehicle parameters", "Derived quantities", "Modes", "Equivalent conventional cars",
                    "RMS ride indices", "Exact model vs LTI model", "Findings"):
        assert f"## {section}" in md
    data = json.loads((report_dir / "results.json").read_text())
    # the reading names the best car per index as the numbers say
    q = data["rms"]["quadrature"]["vehicles"]
    best = min(q, key=lambda n: q[n]["10"]["deflection_left"])
    line = next(x for x in data["reading"] if x.startswith("Working space") and "10 m/s" in x)
    assert f"best {best.replace('_', ' ')}" in line


def test_report_progress_and_quiet(tmp_path, capsys):
    assert main(["report", "--out", str(tmp_path / "r"), "--speeds", "15"]) == 0
    err = capsys.readouterr().err
    assert "[1/7]" in err and "[7/7]" in err
    assert (tmp_path / "r" / "psd_15ms.png").exists()
    assert main(["report", "--out", str(tmp_path / "r"), "--speeds", "15", "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_failed_report_leaves_no_partial_directory(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "old.txt").write_text("previous report")
    import hisride.report as rep

    def boom(*a, **k):
        raise RuntimeError("stage failed")

    monkeypatch.setattr(rep, "rms_table", boom)
    with pytest.raises(RuntimeError):
        build_report(hisride.typical(), out, quiet=True)
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert [p.name for p in out.iterdir()] == ["old.txt"]


@pytest.mark.parametrize("argv,needle", [
    (["report", "--vehicle", "/nonexistent.toml"], "cannot be read"),
    (["report", "--speeds", "-10"], "--speed"),
    (["report", "--band", "4,4"], "--band"),
    (["report", "--band", "0,inf"], "finite"),
    (["report", "--speeds", "10,10"], "distinct"),
    (["report", "--bogus"], "unrecognized"),
    (["vehicle", "--show", "/nonexistent.toml"], "cannot be read"),
    (["vehicle"], "required"),
])
def test_bad_input_at_the_surface(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_unwritable_or_invalid_output(tmp_path, capsys):
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    assert main(["report", "--out", str(blocker / "rep"), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["report", "--out", str(blocker), "--quiet"]) == 2
    assert "not a directory" in capsys.readouterr().err
    malformed = tmp_path / "bad.toml"
    malformed.write_text("name = \n")
    assert main(["report", "--vehicle", str(malformed), "--out", str(tmp_path / "x")]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_vehicle_write_and_show(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    assert main(["vehicle", "--write", str(path)]) == 0
    text = path.read_text()
    assert text.startswith("#") and "# kg" in text
    assert hisride.load_vehicle(path) == hisride.typical()
    capsys.readouterr()
    assert main(["vehicle", "--show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "his_roll_stiffness" in out and "body.mass" in out


@pytest.mark.parametrize("script", ["paper_figures.py", "h2_rms.py", "bode_comparison.py",
                                    "design_sweep.py"])
def test_examples_run_headless(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), str(tmp_path / "out")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    if script != "h2_rms.py":
        assert list((tmp_path / "out").glob("*.png"))
