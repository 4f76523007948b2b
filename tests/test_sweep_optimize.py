"""hisride.sweep.optimize (NSGA-II on the batched evaluator) and the sweep
pictures (hisride.sweep.plots)."""
import numpy as np
import pytest

import matplotlib

matplotlib.use("Agg")

from hisride.errors import ParameterError  # noqa: E402
from hisride.io import tomllib  # noqa: E402
from hisride.sweep.optimize import OPTIMIZE_KEYS, optimize, parse_optimize  # noqa: E402
from hisride.sweep.plots import (pareto_front, plot_parallel, plot_pareto,  # noqa: E402
                                 plot_sensitivity)
from hisride.sweep.spec import parse_spec  # noqa: E402

SPEC = """
vehicle = "typical"
speeds = [20.0]
outputs = ["bounce_acc_wk", "deflection_left"]
[sample]
kind = "random"
n = 1
[[parameters]]
name = "gas_volume"
path = "hydraulics.circuits[*].elements[2].accumulator.gas_volume"
range = [2e-4, 4e-3]
scale = "log"
[[parameters]]
name = "valve"
path = "hydraulics.circuits[*].elements[0].resistance"
range = [2e7, 1e9]
scale = "log"
[[objectives]]
minimize = "bounce_acc_wk@20"
[[objectives]]
maximize = "roll_stiffness"
[[constraints]]
column = "deflection_left@20"
max = 0.02
[optimize]
population = 8
generations = 3
seed = 3
"""


def _ospec(text=SPEC):
    spec = parse_spec(text, extra_keys=OPTIMIZE_KEYS)
    return parse_optimize(spec, tomllib.loads(text))


def _evaluator():
    from hisride.sweep.runner import default_evaluator
    return default_evaluator()


def test_nsga2_is_seeded_and_its_set_is_non_dominated_and_feasible():
    ospec = _ospec()
    a = optimize(ospec, evaluator=_evaluator())
    b = optimize(ospec, evaluator=_evaluator())
    assert np.array_equal(a.values, b.values) and len(a.values) >= 2
    f1, f2 = a.columns["bounce_acc_wk@20"], -a.columns["roll_stiffness"]
    for i in range(len(f1)):        # no member is dominated by another
        dominated = (f1 <= f1[i]) & (f2 <= f2[i]) & ((f1 < f1[i]) | (f2 < f2[i]))
        assert not dominated.any()
    assert np.all(a.columns["deflection_left@20"] <= 0.02)
    assert a.evaluations == 8 * 3 and a.generations == 3
    lo, hi = 2e-4, 4e-3
    assert np.all((a.values[:, 0] >= lo) & (a.values[:, 0] <= hi))


@pytest.mark.parametrize("old,new,field", [
    ('minimize = "bounce_acc_wk@20"', 'minimize = "nope@20"', "objectives[0].minimize"),
    ('column = "deflection_left@20"\nmax = 0.02', 'column = "deflection_left@20"',
     "constraints[0]"),
    ("population = 8", "population = 2", "optimize.population"),
])
def test_bad_objectives_and_settings_are_named(old, new, field):
    with pytest.raises(ParameterError) as info:
        _ospec(SPEC.replace(old, new))
    assert info.value.field == field


def _table(n=500, seed=4):
    rng = np.random.default_rng(seed)
    cols = {"a": rng.random(n), "b": rng.random(n) * 10 + 1, "k": rng.random(n)}
    cols["y"] = cols["a"] + np.log(cols["b"])
    cols["error"] = np.array([None] * (n - 1) + ["failed"], dtype=object)
    return cols


def test_pareto_front_minimises_x_and_maximises_y():
    cols = _table()
    x, y = cols["y"], cols["k"]
    idx = pareto_front(x, y, maximize_y=True)
    brute = [i for i in range(len(x))
             if not np.any((x <= x[i]) & (y >= y[i]) & ((x < x[i]) | (y > y[i])))]
    assert sorted(idx) == sorted(brute)
    assert np.all(np.diff(x[idx]) >= 0) and np.all(np.diff(y[idx]) >= 0)


def test_sweep_pictures_return_figures():
    cols = _table()
    fig, ax = plot_pareto(cols, "y", "k", color="a")
    assert ax.get_xlabel() == "y"
    fig, axes = plot_sensitivity(cols, ["a", "b"], "y")
    assert axes.shape == (1, 2) and axes[0, 1].get_xscale() == "linear"
    fig, ax = plot_parallel(cols, ["a", "b", "k", "y"], "y", best=20)
    assert len(ax.lines) == 20
    with pytest.raises(ParameterError):
        plot_pareto(cols, "nope", "k")


def test_cli_optimize_writes_the_pareto_set_and_never_a_users_directory(tmp_path, capsys):
    import json
    from hisride.cli import main
    spec = tmp_path / "opt.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    assert main(["optimize", str(spec), "--out", str(out), "--workers", "1", "--json",
                 "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["evaluations"] == 24 and summary["pareto_designs"] >= 2
    from hisride.sweep.plots import read_columns
    cols = read_columns(out / "pareto.parquet")
    assert {"gas_volume", "valve", "bounce_acc_wk@20", "roll_stiffness"} <= set(cols)
    assert (out / "pareto.png").read_bytes()[:4] == b"\x89PNG"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main(["optimize", str(spec), "--out", str(mine), "--quiet"]) == 2
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    assert "not a hisride optimisation" in capsys.readouterr().err
