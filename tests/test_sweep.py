"""Sweeps (issue 13): the spec and its refusals, the designs, the Dask runner
(the same table on 1 and 2 workers and through a scheduler address), a
design that makes the car invalid as a row with its error, kill-and-resume,
and the sweep directory's care for the user's files.

Runs on the batched evaluator when it exists (a few hundred designs), else on
the reference per-design loop (a few dozen); the kill-and-resume test always
uses the reference, slow enough to be killed in the middle."""
import argparse
import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.distributed")
pq = pytest.importorskip("pyarrow.parquet")

import hisride  # noqa: E402
from hisride import cli  # noqa: E402
from hisride.errors import ParameterError  # noqa: E402
from hisride.sweep.reference import BatchResult, evaluate_reference  # noqa: E402
from hisride.sweep.runner import (MARKER, PARTS, RESULTS, default_evaluator,  # noqa: E402
                                  read_results, run_sweep)
from hisride.sweep.spec import designs, load_spec, parse_spec, spec_digest  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
BATCH = default_evaluator() is not evaluate_reference
#: Designs of the worker-count comparison: a few hundred on the batched evaluator.
N_SWEEP = 256 if BATCH else 32
GAS = "hydraulics.circuits[*].elements[2].accumulator.gas_volume"

SPEC = """\
# a sweep of the canonical car
vehicle = "typical"
speeds = [10.0, 30.0]
band_hz = [0.0, 20.0]
outputs = ["bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left"]
[road]
c = 50e-8
w = 1.25
[sample]
kind = "{kind}"
n = {n}
seed = {seed}
[[parameters]]
name = "gas_volume"
path = "{gas}"
range = [2e-4, 4e-3]
scale = "log"
[[parameters]]
name = "rod"                     # crosses the bore (0.05 m): those designs are invalid
path = "hydraulics.cylinders.left.rod"
range = [0.02, 0.06]
scale = "linear"
"""


def spec_text(kind="sobol", n=N_SWEEP, seed=1, **subs):
    text = SPEC.format(kind=kind, n=n, seed=seed, gas=GAS)
    for old, new in subs.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def write_spec(tmp_path, name="spec.toml", **kw) -> Path:
    p = tmp_path / name
    p.write_text(spec_text(**kw))
    return p


@pytest.fixture
def main(monkeypatch):
    """hisride.cli.main with ``sweep`` registered (as cli.build_parser will
    register it; until then the test adds it)."""
    from hisride.cli_sweep import add_sweep_commands
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "sweep" not in sub.choices:
        original = cli.build_parser

        def build_parser():
            p = original()
            s = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
            add_sweep_commands(s)
            return p
        monkeypatch.setattr(cli, "build_parser", build_parser)
    return cli.main


def run(main, capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns)
            for p in sorted(d.rglob("*"))}


# --- the spec --------------------------------------------------------------------------

def test_spec_parses_and_digest_ignores_layout(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    assert spec.vehicle == spec.vehicle_source == "typical"
    assert spec.speeds == (10.0, 30.0) and spec.band_hz == (0.0, 20.0)
    assert spec.names == ("gas_volume", "rod") and spec.paths[0] == GAS
    assert spec.parameters[0].scale == "log" and spec.parameters[1].range == (0.02, 0.06)
    assert spec.kind == "sobol" and spec.n_designs == N_SWEEP and spec.seed == 1
    assert spec.road == hisride.Road()
    assert spec.output_columns[:2] == ("bounce_acc_wk@10", "bounce_acc_wk@30")
    assert spec.columns[0] == "design" and spec.columns[-1] == "error"
    assert isinstance(spec.base(), hisride.Vehicle)
    # comments and layout do not count; what fixes the table does
    plain = parse_spec("\n".join(line.split("#")[0] for line in spec_text().splitlines()))
    assert spec_digest(plain) == spec_digest(spec)
    assert spec_digest(parse_spec(spec_text(seed=2))) != spec_digest(spec)
    assert spec_digest(parse_spec(spec_text(**{"c = 50e-8": "c = 60e-8"}))) != spec_digest(spec)


def test_spec_vehicle_file_relative_to_the_spec(tmp_path, monkeypatch):
    from hisride.car.io import to_toml
    car = (tmp_path / "cars")
    car.mkdir()
    (car / "mine.toml").write_text(to_toml(hisride.typical()))
    p = write_spec(car, **{'vehicle = "typical"': 'vehicle = "mine.toml"'})
    monkeypatch.chdir(tmp_path)
    spec = load_spec(p)
    assert spec.vehicle_source == str(car / "mine.toml")
    # the digest is the vehicle's content, not its name
    assert spec_digest(spec) == spec_digest(load_spec(write_spec(tmp_path)))


@pytest.mark.parametrize("kind", ["grid", "sobol", "lhs", "random"])
def test_designs_deterministic_sliceable_in_range(kind):
    n = 5 if kind == "grid" else 40
    spec = parse_spec(spec_text(kind=kind, n=n))
    x = designs(spec)
    assert x.shape == ((25 if kind == "grid" else 40), 2)
    assert np.array_equal(x, designs(parse_spec(spec_text(kind=kind, n=n))))
    for a, b in ((0, 7), (7, 19), (19, len(x))):
        assert np.array_equal(designs(spec, a, b), x[a:b])
    for j, p in enumerate(spec.parameters):
        assert np.all((x[:, j] >= p.low) & (x[:, j] <= p.high))
    if kind == "grid":   # the box's corners, exactly, and the log axis evenly in log
        assert {tuple(r) for r in x} >= {(2e-4, 0.02), (2e-4, 0.06), (4e-3, 0.02), (4e-3, 0.06)}
        assert np.allclose(np.diff(np.log(np.unique(x[:, 0]))), np.log(20) / 4)
    else:
        assert not np.array_equal(x, designs(parse_spec(spec_text(kind=kind, n=n, seed=2))))


REFUSALS = {
    "unknown path": ({"hydraulics.cylinders.left.rod": "hydraulics.cylinders.left.rood"},
                     "parameters[1].path", "has no 'rood'"),
    "empty range": ({"range = [0.02, 0.06]": "range = [0.06, 0.02]"},
                    "parameters[1].range", "is empty"),
    "log range including 0": ({"range = [2e-4, 4e-3]": "range = [0.0, 4e-3]"},
                              "parameters[0].range", "log"),
    "log range of negatives": ({"range = [2e-4, 4e-3]": "range = [-1e-3, 4e-3]"},
                               "parameters[0].range", "log"),
    "unknown output": ({'"deflection_left"]': '"deflection_lft"]'},
                       "outputs[3] = 'deflection_lft'", "unknown output"),
    "unknown sample kind": ({'kind = "sobol"': 'kind = "halton"'}, "sample.kind", "unknown"),
    "duplicate name": ({'name = "rod"': 'name = "gas_volume"'}, "parameters[1].name",
                       "duplicate"),
    "unknown key": ({"[road]": "[road]\nroughness = 1"}, "road.roughness", "unknown key"),
}


@pytest.mark.parametrize("case", list(REFUSALS))
def test_spec_refusals_exit_2_one_line(case, main, capsys, tmp_path):
    subs, field, why = REFUSALS[case]
    p = write_spec(tmp_path, **subs)
    out = tmp_path / "out"
    code, stdout, err = run(main, capsys, "sweep", p, "--out", out)
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith("hisride: error: ")
    assert field in err and why in err
    assert not out.exists()
    with pytest.raises(ParameterError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_spec(p)


def test_flag_refusals(main, capsys, tmp_path):
    p = write_spec(tmp_path)
    (tmp_path / "file").write_text("x")
    for argv, what in ((["--workers", "2", "--scheduler", "tcp://h:8786"], "not allowed"),
                       (["--workers", "0"], "--workers"), ([], "--out")):
        out = [] if not argv else ["--out", tmp_path / "o"]
        code, _, err = run(main, capsys, "sweep", p, *out, *argv)
        assert code == 2 and err.count("\n") == 1 and what in err, err
    code, _, err = run(main, capsys, "sweep", p, "--out", tmp_path / "file")
    assert code == 2 and "not a directory" in err
    code, _, err = run(main, capsys, "sweep", tmp_path / "missing.toml", "--out", tmp_path / "o")
    assert code == 2 and "sweep spec" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


# --- the evaluator ---------------------------------------------------------------------

def test_reference_matches_rms_quadrature_and_records_failures():
    v, road = hisride.typical(), hisride.Road()
    res = evaluate_reference(v, ["hydraulics.cylinders.left.rod", GAS],
                             [[0.025, 8e-4], [0.055, 8e-4]], (10.0, 30.0),
                             ("bounce_acc_wk", "deflection_left"), (0.0, 20.0), road)
    assert isinstance(res, BatchResult) and res.n == 2 and res.failed == 1
    for s in (10.0, 30.0):
        want = hisride.rms_quadrature(v, road, s, (0.0, 20.0), rtol=1e-3)
        for o in ("bounce_acc_wk", "deflection_left"):
            assert res.columns[f"{o}@{s:g}"][0] == want[o]
    k = hisride.stiffness(v)
    assert res.columns["roll_stiffness"][0] == k["roll"]
    assert res.columns["bounce_stiffness"][0] == k["bounce"]
    assert res.error[0] is None and "rod" in res.error[1] and "bore" in res.error[1]
    assert np.isnan(res.columns["bounce_acc_wk@10"][1])


# --- the runner ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def one_worker(tmp_path_factory):
    """The sweep of SPEC on one worker of the embedded cluster (the reference table)."""
    d = tmp_path_factory.mktemp("one")
    p = d / "spec.toml"
    p.write_text(spec_text())
    summary = run_sweep(load_spec(p), d / "out", workers=1, progress=False)
    return p, summary, read_results(d / "out")


def test_one_worker_table(one_worker):
    p, summary, table = one_worker
    spec = load_spec(p)
    out = Path(summary.out)
    assert summary.designs == N_SWEEP == table.num_rows and summary.workers == 1
    assert table.column_names == list(spec.columns)
    assert table.column("design").to_pylist() == list(range(N_SWEEP))
    x = designs(spec)
    assert np.array_equal(table.column("gas_volume").to_numpy(), x[:, 0])
    assert np.array_equal(table.column("rod").to_numpy(), x[:, 1])
    # a design whose rod is wider than the bore is a row with its error, not a crash
    err = table.column("error").to_pylist()
    bad = x[:, 1] >= 0.05
    assert bad.any() and (~bad).any()
    assert [e is not None for e in err] == list(bad) and summary.failed == int(bad.sum())
    assert all("rod" in e and "bore" in e for e in err if e is not None)
    vals = table.column("bounce_acc_wk@30").to_numpy(zero_copy_only=False)
    assert np.all(np.isnan(vals[bad])) and np.all(vals[~bad] > 0)
    assert table.column("bounce_acc_wk@30").null_count == int(bad.sum())
    # the directory: results, the spec as given, meta, the marker; parts merged away
    assert sorted(os.listdir(out)) == sorted([MARKER, RESULTS, "spec.toml", "meta.json",
                                              "vehicle.toml"])
    assert (out / "spec.toml").read_text() == p.read_text()
    meta = json.loads((out / "meta.json").read_text())
    assert meta["hisride_version"] == hisride.__version__ and meta["vehicle"] == "typical"
    assert meta["designs"] == N_SWEEP and meta["workers"] == 1 and meta["seconds"] > 0
    assert json.loads((out / MARKER).read_text())["status"] == "complete"
    assert isinstance(hisride.car.io.load(out / "vehicle.toml"), hisride.Vehicle)


def test_two_workers_same_table_through_main(one_worker, main, capsys, tmp_path):
    p, summary, table = one_worker
    code, out, _ = run(main, capsys, "sweep", p, "--out", tmp_path / "two", "--workers", "2",
                       "--json", "--quiet")
    assert code == 0
    data = json.loads(out)
    assert set(data) == {"designs", "failed", "seconds", "designs_per_s", "out"}
    assert data["designs"] == N_SWEEP and data["failed"] == summary.failed
    assert data["designs_per_s"] > 0
    assert read_results(tmp_path / "two").equals(table)
    assert json.loads((tmp_path / "two" / "meta.json").read_text())["workers"] == 2


@pytest.fixture(scope="module")
def scheduler():
    """The address of a 2-worker LocalCluster, as a cluster elsewhere would give."""
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_scheduler_address_same_table(one_worker, scheduler, tmp_path):
    p, _, table = one_worker
    s = run_sweep(load_spec(p), tmp_path / "sched", scheduler=scheduler, progress=False)
    assert s.workers == 2 and read_results(tmp_path / "sched").equals(table)
    assert json.loads((tmp_path / "sched" / "meta.json").read_text())["cluster"] == scheduler


def test_finished_sweep_resumed_is_left_alone(one_worker, tmp_path):
    import shutil
    p, summary, table = one_worker
    d = tmp_path / "copy"
    shutil.copytree(summary.out, d)
    before = snapshot(d)
    s = run_sweep(load_spec(p), d, resume=True, progress=False)
    assert s.computed == 0 and s.designs == N_SWEEP and s.failed == summary.failed
    assert snapshot(d) == before


def test_resume_refuses_other_code_or_evaluator(one_worker, tmp_path):
    import shutil
    p, summary, _ = one_worker
    d = tmp_path / "copy"
    shutil.copytree(summary.out, d)
    marker = json.loads((d / MARKER).read_text())
    with pytest.raises(ParameterError, match="computed by"):
        run_sweep(load_spec(p), d, resume=True, progress=False,
                  evaluator=functools.partial(evaluate_reference, rtol=1e-4))
    (d / MARKER).write_text(json.dumps(dict(marker, code_digest="0" * 64)))
    before = snapshot(d)
    with pytest.raises(ParameterError, match="code has changed"):
        run_sweep(load_spec(p), d, resume=True, progress=False)
    assert snapshot(d) == before


_KILLED = """
import sys
from hisride.sweep.reference import evaluate_reference
from hisride.sweep.runner import run_sweep
from hisride.sweep.spec import load_spec
run_sweep(load_spec(sys.argv[1]), sys.argv[2], workers=1, evaluator=evaluate_reference,
          chunk_size=2, progress=False)
"""


def test_kill_and_resume_gives_the_uninterrupted_table(main, capsys, scheduler, tmp_path):
    n = 48
    p = write_spec(tmp_path, n=n)
    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO)] + [
        x for x in os.environ.get("PYTHONPATH", "").split(os.pathsep) if x]))
    with open(tmp_path / "stderr.txt", "wb") as log:
        proc = subprocess.Popen([sys.executable, "-c", _KILLED, str(p), str(out)], env=env,
                                stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / PARTS).glob("part-*.parquet"))) >= 3:
                break
            time.sleep(0.01)
        assert proc.poll() is None, ("the sweep ended before it could be killed: "
                                     + (tmp_path / "stderr.txt").read_text()[-2000:])
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)   # its worker processes, if any remain
        except (ProcessLookupError, PermissionError):
            pass
    parts = len(list((out / PARTS).glob("part-*.parquet")))
    assert 3 <= parts < n // 2 and not (out / RESULTS).exists()
    assert json.loads((out / MARKER).read_text())["status"] == "running"
    # an unfinished sweep is not replaced without --resume
    code, _, err = run(main, capsys, "sweep", p, "--out", out, "--quiet")
    assert code == 2 and err.count("\n") == 1 and "--resume" in err
    # a changed spec is refused on resume, and the directory is left as it was
    before = snapshot(out)
    changed = write_spec(tmp_path, "changed.toml", n=n, seed=2)
    code, _, err = run(main, capsys, "sweep", changed, "--out", out, "--resume", "--quiet")
    assert code == 2 and err.count("\n") == 1 and "--resume" in err and "spec differs" in err
    with pytest.raises(ParameterError, match="chunk size"):
        run_sweep(load_spec(p), out, resume=True, evaluator=evaluate_reference, chunk_size=4)
    assert snapshot(out) == before
    # resumed: only the missing chunks, and the table of an uninterrupted run
    s = run_sweep(load_spec(p), out, scheduler=scheduler, resume=True,
                  evaluator=evaluate_reference, progress=False)
    assert s.resumed and s.designs == n and s.computed == n - 2 * parts
    fresh = run_sweep(load_spec(p), tmp_path / "fresh", scheduler=scheduler,
                      evaluator=evaluate_reference, chunk_size=2, progress=False)
    assert fresh.computed == n and fresh.failed == s.failed
    assert read_results(out).equals(read_results(tmp_path / "fresh"))
    assert not (out / PARTS).exists()


def test_refuses_a_directory_that_is_not_a_sweep(main, capsys, tmp_path):
    p = write_spec(tmp_path)
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("my notes")
    (d / "sub").mkdir()
    before = snapshot(d)
    code, stdout, err = run(main, capsys, "sweep", p, "--out", d, "--quiet")
    assert code == 2 and stdout == "" and err.count("\n") == 1
    assert "not a hisride sweep" in err and "--out" in err
    code, _, err = run(main, capsys, "sweep", p, "--out", d, "--resume", "--quiet")
    assert code == 2 and "not a hisride sweep" in err
    assert snapshot(d) == before


def test_refuses_a_sweep_holding_other_files(one_worker, main, capsys, tmp_path):
    import shutil
    p, summary, _ = one_worker
    d = tmp_path / "copy"
    shutil.copytree(summary.out, d)
    (d / "analysis.ipynb").write_text("{}")
    before = snapshot(d)
    code, _, err = run(main, capsys, "sweep", p, "--out", d, "--quiet")
    assert code == 2 and err.count("\n") == 1 and "'analysis.ipynb'" in err
    assert snapshot(d) == before


def test_a_list_path_sets_every_field_it_names(tmp_path):
    """One parameter for both springs: the designs stay mirror-symmetric, the
    batch matches rms_quadrature, and a list naming an unknown field, or a
    field another parameter sets, is refused with the parameter's path."""
    import hisride
    from hisride.sweep.batch import evaluate
    from hisride.sweep.paths import apply, build
    from hisride.sweep.spec import designs, parse_spec
    text = """
vehicle = "typical"
speeds = [20.0]
outputs = ["bounce_acc_wk", "deflection_left"]
[sample]
kind = "random"
n = 6
seed = 3
[[parameters]]
name = "spring"
path = ["left.spring_stiffness", "right.spring_stiffness"]
range = [8e3, 3.2e4]
"""
    spec = parse_spec(text)
    values = designs(spec)
    res = evaluate(spec.base(), spec.paths, values, spec.speeds, spec.outputs, spec.band_hz,
                   spec.road)
    for k in (0, 5):
        car = build(apply(spec.vehicle_data, spec.paths, values[k]))
        assert car.left.spring_stiffness == car.right.spring_stiffness == values[k, 0]
        q = hisride.rms_quadrature(car, spec.road, 20.0)
        assert res.columns["bounce_acc_wk@20"][k] == pytest.approx(q["bounce_acc_wk"], rel=1e-3)
    with pytest.raises(ParameterError) as info:
        parse_spec(text.replace('"right.spring_stiffness"', '"right.spring"'))
    assert info.value.field == "parameters[0].path"
    twice = text + """
[[parameters]]
name = "left_spring"
path = "left.spring_stiffness"
range = [8e3, 3.2e4]
"""
    with pytest.raises(ParameterError, match="sets left.spring_stiffness"):
        parse_spec(twice)
