"""hisride report, hisride vehicle, the examples, and bad input at the surface."""
import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import hisride
from hisride.cli import main
from hisride.report import MARKER, build_report

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"index.md", "index.html", "results.json", "rms.csv", "figure2_frf.png",
            "psd_10ms.png", "psd_30ms.png", "bode_exact_vs_lti.png", "pole_map.png",
            "rms_bars.png", "roll_frf.png", "roll_step.png"}    # the last two: Handling


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "hisride-report"
    code = main(["report", "--out", str(out), "--quiet"])
    assert code == 0
    return out


def test_report_writes_the_frf_figure(report_dir):
    assert (report_dir / "figure2_frf.png").stat().st_size > 10_000


def test_report_writes_every_file(report_dir):
    assert {p.name for p in report_dir.iterdir()} == EXPECTED | {MARKER}
    marker = json.loads((report_dir / MARKER).read_text())
    assert marker["kind"] == "hisride report" and set(marker["files"]) == EXPECTED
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
    hand = data["handling"]
    assert set(hand["static"]) == {"his", "equivalent_bounce", "equivalent_roll"}
    assert hand["roll_response"]["his"]["step"]["steady_roll_deg"] == pytest.approx(
        0.5 * hand["static"]["his"]["roll_gradient_deg_per_g"], rel=1e-9)


def test_a_half_car_without_cg_height_gets_a_note_not_figures(tmp_path):
    import dataclasses
    from hisride.report import build_report
    v = hisride.typical()
    bare = dataclasses.replace(v, body=dataclasses.replace(v.body, cg_height=None))
    rep = build_report(bare, tmp_path / "r", speeds=(20.0,), quiet=True)
    assert "roll_frf.png" not in rep.files
    assert "body.cg_height" in rep.results["handling"]["skipped"]
    assert "No handling analysis" in (tmp_path / "r" / "index.md").read_text()


def test_rms_csv_and_changes_against_his(report_dir):
    rows = list(csv.DictReader((report_dir / "rms.csv").open()))
    assert len(rows) == 3 * 2 * 8
    his = {(r["speed_m_s"], r["signal"]): float(r["rms_quadrature"])
           for r in rows if r["vehicle"] == "his"}
    for r in rows:
        q, h = float(r["rms_quadrature"]), float(r["rms_h2"])
        assert abs(h / q - 1) < 0.02
        # the change is the quadrature RMS against the HIS car's at the same speed
        expected = 100 * (q / his[r["speed_m_s"], r["signal"]] - 1)
        assert float(r["change_vs_his_percent"]) == pytest.approx(expected, abs=0.01)
    assert any(abs(float(r["change_vs_his_percent"])) > 10 for r in rows)
    data = json.loads((report_dir / "results.json").read_text())
    assert data["rms_agreement"]["max_rel_diff"] < 0.02 and data["warnings"] == []


def test_index_is_self_contained_and_reads_from_numbers(report_dir):
    html = (report_dir / "index.html").read_text()
    assert html.count("data:image/png;base64,") == 8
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
    # every step counted: the seven of the study and the handling section's one
    steps = re.findall(r"\[(\d+)/(\d+)\]", err)
    assert [int(k) for k, _ in steps] == list(range(1, 9)) and {t for _, t in steps} == {"8"}
    assert (tmp_path / "r" / "psd_15ms.png").exists()
    # a previous report is replaced as a whole: its psd_15ms.png goes
    assert main(["report", "--out", str(tmp_path / "r"), "--speeds", "12.5", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    names = {p.name for p in (tmp_path / "r").iterdir()}
    assert "psd_12.5ms.png" in names and "psd_15ms.png" not in names
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def _previous_report(out, text="previous report"):
    """A minimal previous report: one file and the marker naming it."""
    import hisride.report as rep
    out.mkdir()
    (out / "index.html").write_text(text)
    rep._write_marker(out, ["index.html"])


def test_failed_report_leaves_no_partial_directory(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    _previous_report(out)
    import hisride.report as rep

    def boom(*a, **k):
        raise RuntimeError("stage failed")

    monkeypatch.setattr(rep, "rms_table", boom)
    with pytest.raises(RuntimeError):
        build_report(hisride.typical(), out, quiet=True)
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "index.html"]
    assert (out / "index.html").read_text() == "previous report"


@pytest.mark.parametrize("argv,needle", [
    (["report", "--vehicle", "/nonexistent.toml"], "cannot be read"),
    (["report", "--speeds", "-10"], "--speeds = -10.0"),
    (["report", "--speeds", "0"], "--speeds = 0.0"),
    (["report", "--out", ""], "--out"),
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
                                    "design_sweep.py", "full_car.py", "handling.py",
                                    "nonlinear.py", pytest.param(
                                        "active_suspension.py", marks=[pytest.mark.slow,
                                        pytest.mark.skipif(not os.environ.get("HISRIDE_SLOW"),
                                                           reason="40 s; HISRIDE_SLOW=1 runs "
                                                                  "it (tests/test_controllers.py "
                                                                  "covers the designs)")])])
def test_examples_run_headless(script, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), str(tmp_path / "out")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    if script != "h2_rms.py":
        assert list((tmp_path / "out").glob("*.png"))


# --- issue 14: the output directory is never someone else's -----------------------

def _hidden(parent):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def test_foreign_directory_is_refused_and_kept(tmp_path, capsys):
    d = tmp_path / "d"
    d.mkdir()
    (d / "precious.txt").write_text("x\n")
    assert main(["report", "--out", str(d)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--out" in err and "not a hisride report" in err
    assert [p.name for p in d.iterdir()] == ["precious.txt"]
    assert (d / "precious.txt").read_text() == "x\n"
    assert _hidden(tmp_path) == []


def test_previous_report_with_a_foreign_file_is_refused(tmp_path, capsys):
    out = tmp_path / "rep"
    _previous_report(out)
    (out / "notes.txt").write_text("mine")
    assert main(["report", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "'notes.txt'" in err
    assert (out / "notes.txt").read_text() == "mine" and (out / "index.html").exists()
    assert _hidden(tmp_path) == []


def test_forged_or_broken_marker_is_not_a_report(tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "data.csv").write_text("1,2")
    (out / MARKER).write_text("not json")
    assert main(["report", "--out", str(out), "--quiet"]) == 2
    assert "not a hisride report" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "data.csv"]


def test_empty_existing_directory_is_used(tmp_path):
    import hisride.publish as rep
    out = tmp_path / "empty"
    out.mkdir()
    target, tmp = rep._prepare_out(out, ["index.html"])
    (tmp / "index.html").write_text("new")
    rep._publish(tmp, target, str(out))
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "index.html"]
    assert _hidden(tmp_path) == []


def test_exchange_swaps_two_directories(tmp_path):
    import hisride.publish as rep
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "f").write_text("A")
    (b / "f").write_text("B")
    if not rep._exchange(a, b):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    assert (a / "f").read_text() == "B" and (b / "f").read_text() == "A"


def _publish_watched(tmp_path, monkeypatch, exchange=True):
    """Replace a previous report with _publish while every os call that moves or
    deletes anything checks that DIR holds a complete report before and after."""
    import hisride.publish as rep
    out = tmp_path / "rep"
    _previous_report(out, "old")
    target, tmp = rep._prepare_out(out, ["index.html"])
    (tmp / "index.html").write_text("new")
    gaps = []

    def complete(when, call):
        try:
            ok = (out / "index.html").read_text() in ("old", "new") and \
                rep._read_marker(out) is not None
        except OSError:
            ok = False
        if not ok:
            gaps.append(f"{when} {call}")

    for name in ("rename", "replace", "unlink", "rmdir"):
        real = getattr(os, name)

        def watched(*a, _real=real, _name=name, **kw):
            complete("before", _name)
            result = _real(*a, **kw)
            complete("after", _name)
            return result
        monkeypatch.setattr(os, name, watched)
    if not exchange:
        monkeypatch.setattr(rep, "_exchange", lambda a, b: False)
    rep._publish(tmp, target, str(out))
    monkeypatch.undo()
    assert (out / "index.html").read_text() == "new"
    assert _hidden(tmp_path) == []
    return gaps


def test_replacing_a_report_is_atomic(tmp_path, monkeypatch):
    import hisride.publish as rep
    probe = tmp_path / "probe"
    probe.mkdir()
    (probe / "a").mkdir()
    (probe / "b").mkdir()
    if not rep._exchange(probe / "a", probe / "b"):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    shutil.rmtree(probe)
    assert _publish_watched(tmp_path, monkeypatch) == []


def test_fallback_publish_has_the_window_the_watch_detects(tmp_path, monkeypatch):
    # Without the exchange, two renames: DIR is briefly absent (and the watch of
    # the test above would see it), but the new report still replaces the old.
    gaps = _publish_watched(tmp_path, monkeypatch, exchange=False)
    assert gaps and all("replace" in g for g in gaps)


def test_leftovers_of_killed_runs_are_cleaned(tmp_path):
    import hisride.publish as rep
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    out = tmp_path / "rep"

    def leftover(name, pid, extra=()):
        d = tmp_path / name
        d.mkdir()
        (d / "index.md").write_text("partial")
        rep._write_marker(d, ["index.md", "rms.csv"])
        marker = json.loads((d / MARKER).read_text())
        marker["pid"] = pid
        (d / MARKER).write_text(json.dumps(marker))
        for e in extra:
            (d / e).write_text("the user's")
        return d

    killed = leftover(".rep-abcd1234", int(dead))
    running = leftover(".rep-efgh5678", os.getpid())          # a live run: left alone
    foreign = leftover(".rep-ijkl9012", int(dead), ["mine.txt"])
    unmarked = tmp_path / ".rep-mnop3456"
    unmarked.mkdir()
    (unmarked / "index.md").write_text("no marker")
    other = tmp_path / ".rep-backup"                          # not our pattern
    other.mkdir()
    (other / MARKER).write_text((killed / MARKER).read_text())
    target, tmp = rep._prepare_out(out, ["index.html"])
    rep._discard(tmp, ["index.html"])
    assert not killed.exists()
    assert running.exists() and (running / "index.md").exists()
    assert [p.name for p in foreign.iterdir()] == ["mine.txt"]
    assert (unmarked / "index.md").exists() and other.exists()
    assert not tmp.exists()


def test_interrupt_inside_report_removes_the_temporary_directory(tmp_path, monkeypatch, capsys):
    import hisride.report as rep
    out = tmp_path / "rep"
    _previous_report(out)

    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(rep, "rms_table", interrupted)
    assert main(["report", "--out", str(out), "--quiet"]) == 130
    assert capsys.readouterr() == ("", "hisride: interrupted\n")
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert (out / "index.html").read_text() == "previous report"


def test_non_finite_result_writes_nothing(tmp_path, monkeypatch, capsys):
    import hisride.report as rep
    real = rep.rms_table

    def broken(vehicles, road, speeds, *a, **kw):
        table = real(vehicles, road, speeds, *a, **kw)
        table.values["his"][speeds[0]]["roll_acc"] = float("nan")
        return table
    monkeypatch.setattr(rep, "rms_table", broken)
    assert main(["report", "--out", str(tmp_path / "rep"), "--quiet", "--speeds", "10"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "non-finite result in rms.quadrature.vehicles.his.10.roll_acc" in err
    assert list(tmp_path.iterdir()) == []


def _signal_run(tmp_path, sig):
    """Start `hisride report` over a previous report, send ``sig`` once its
    temporary directory exists; return (process, stderr)."""
    import signal
    import time
    out = tmp_path / "rep"
    _previous_report(out)
    proc = subprocess.Popen([sys.executable, "-m", "hisride", "report", "--out", str(out),
                             "--quiet"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not [p for p in tmp_path.iterdir() if p.name.startswith(".rep-")]:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    time.sleep(0.3)
    proc.send_signal(sig)
    out_text, err = proc.communicate(timeout=120)
    assert out_text == ""
    return proc, err


@pytest.mark.parametrize("sig,status,line", [("SIGTERM", 143, "hisride: terminated"),
                                             ("SIGINT", 130, "hisride: interrupted")])
def test_signal_during_report_cleans_up(tmp_path, sig, status, line):
    import signal
    proc, err = _signal_run(tmp_path, getattr(signal, sig))
    assert proc.returncode == status and err == line + "\n"
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert (tmp_path / "rep" / "index.html").read_text() == "previous report"


def test_sigkill_leftover_is_cleaned_by_the_next_run(tmp_path):
    import signal
    proc, _ = _signal_run(tmp_path, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    assert _hidden(tmp_path)                                  # the killed run's temp dir
    assert main(["report", "--out", str(tmp_path / "rep"), "--quiet", "--speeds", "20"]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["rep"]
    assert (tmp_path / "rep" / "psd_20ms.png").exists()


def test_report_of_a_car_without_equivalent_roll(tmp_path, capsys, monkeypatch):
    import dataclasses

    import hisride.report as rep
    from test_cli import _no_roll_car
    car = _no_roll_car(tmp_path)
    out = tmp_path / "rep"
    real_fleet = rep.fleet

    def fleet(v, method="exact", **kw):   # and, from the LTI poles, no soft car either
        fl = real_fleet(v, method=method, **kw)
        if method == "ss":
            fl = dataclasses.replace(fl, equivalent_bounce=None,
                                     errors=dict(fl.errors, equivalent_bounce="LTI: none"))
        return fl
    monkeypatch.setattr(rep, "fleet", fleet)
    assert main(["report", "--vehicle", str(car), "--out", str(out), "--quiet",
                 "--speeds", "12.5,30"]) == 0
    stdout, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hisride: warning: no equivalent roll car")
    assert (out / "psd_12.5ms.png").exists()
    data = json.loads((out / "results.json").read_text())
    assert data["modes"]["exact"]["equivalent_roll"] is None
    assert data["modes"]["exact"]["equivalent_roll_error"]
    assert data["vehicle_toml"] == car.read_text()
    for method in ("quadrature", "h2"):
        per = data["rms"][method]["vehicles"]
        assert per["equivalent_roll"] is None and set(per["his"]) == {"12.5", "30"}
    assert data["accuracy"]["vehicles"]["equivalent_roll"] is None
    assert len(data["warnings"]) == 1
    rows = list(csv.DictReader((out / "rms.csv").open()))
    assert {r["vehicle"] for r in rows} == {"his", "equivalent_bounce"}
    assert data["modes"]["ss"]["equivalent_bounce"] is None
    assert data["modes"]["exact"]["equivalent_bounce"]["k"] > 0
    md = (out / "index.md").read_text()
    assert "No equivalent roll car exists" in md
    assert "From the LTI poles no equivalent bounce car exists (LTI: none)" in md
    tables = [line for line in md.splitlines() if line.startswith("| ")]
    assert not [t for t in tables if "equivalent roll" in t]
    soft_modes = [t for t in tables if t.startswith("| equivalent bounce | bounce |")]
    assert len(soft_modes) == 1 and soft_modes[0].endswith("| - | - |")
    # the reading compares with the soft car only, and says why
    reading = data["reading"]
    assert reading == [x for x in stdout.splitlines() if not x.startswith("report:")]
    assert any(x.startswith("No equivalent roll car exists") for x in reading)
    assert not [x for x in reading if "vs equivalent roll" in x or "same roll mode" in x]
    assert any("vs equivalent bounce" in x for x in reading)


def test_h2_and_quadrature_disagreement_is_flagged():
    """The report warns when H2 and quadrature differ by more than 2 %."""
    from hisride.report import H2_AGREEMENT, method_agreement
    from hisride.ride import RideRMS
    road = hisride.Road()
    base = {"his": {10.0: {"bounce_acc_wk": 1.0, "roll_acc_we": 2.0}}}
    off = {"his": {10.0: {"bounce_acc_wk": 1.0 + 1.5 * H2_AGREEMENT, "roll_acc_we": 2.0}}}
    quad = RideRMS("quadrature", (0.0, 20.0), road, (10.0,), base)
    assert method_agreement(quad, RideRMS("h2", (0.0, 20.0), road, (10.0,), base))[
        "max_rel_diff"] == 0.0
    worst = method_agreement(quad, RideRMS("h2", (0.0, 20.0), road, (10.0,), off))
    assert worst["signal"] == "bounce_acc_wk" and worst["max_rel_diff"] > H2_AGREEMENT
