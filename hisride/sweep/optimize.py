"""Multi-objective optimisation of a design space: NSGA-II (pymoo) with its
populations evaluated by the sweep's batched evaluator, on a Dask client.

The spec is a sweep spec (:mod:`hisride.sweep.spec`; its ``[sample]`` is not
used) plus::

    [[objectives]]
    minimize = "bounce_acc_wk@20"        # a column of the sweep's table
    [[objectives]]
    maximize = "roll_stiffness"
    [[constraints]]
    column = "deflection_left@20"
    max = 0.012                          # and/or min = ...
    [optimize]                           # optional
    population = 64
    generations = 30
    seed = 1

The variables are the parameters mapped to the unit cube (``log`` ranges
uniform in log), so NSGA-II's operators treat every parameter alike.  A
design the evaluator rejects (its ``error`` column) is infeasible with a
large violation, never a silent number.  Seeded: the same spec gives the
same Pareto set.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError
from .spec import SweepSpec, from_unit

__all__ = ["Objective", "Constraint", "OptimizeSpec", "OptimizeResult", "parse_optimize",
           "optimize", "run_optimize", "load_optimize", "OPTIMIZE_KEYS"]

#: Top-level keys an optimisation spec adds to a sweep spec.
OPTIMIZE_KEYS = ("objectives", "constraints", "optimize")
#: Objective value of a failed design (NSGA-II sorts it last, it is infeasible anyway).
_FAILED = 1e30


@dataclasses.dataclass(frozen=True)
class Objective:
    column: str
    sense: str            # "min" or "max"


@dataclasses.dataclass(frozen=True)
class Constraint:
    column: str
    low: float | None = None
    high: float | None = None


@dataclasses.dataclass(frozen=True)
class OptimizeSpec:
    """A sweep spec with objectives, constraints and NSGA-II settings."""

    sweep: SweepSpec
    objectives: tuple
    constraints: tuple
    population: int = 64
    generations: int = 30
    seed: int = 0


def _columns(spec: SweepSpec) -> tuple:
    return spec.output_columns + ("roll_stiffness", "bounce_stiffness")


def _int(table: dict, key: str, default: int, lo: int, hi: int) -> int:
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ParameterError(f"optimize.{key}", value, f"must be an integer in [{lo}, {hi}]")
    return value


def parse_optimize(spec: SweepSpec, data: dict) -> OptimizeSpec:
    """The :class:`OptimizeSpec` of a parsed spec file ``data`` (module docstring)."""
    known = _columns(spec)
    objs = data.get("objectives")
    if not isinstance(objs, list) or not objs:
        raise ParameterError("objectives", objs, "must be one or more [[objectives]] tables "
                                                 "with minimize = or maximize = a column")
    objectives = []
    for i, o in enumerate(objs):
        if not isinstance(o, dict) or len(o) != 1 or next(iter(o)) not in ("minimize",
                                                                          "maximize"):
            raise ParameterError(f"objectives[{i}]", o, "must hold one key, minimize or "
                                                        "maximize")
        key, col = next(iter(o.items()))
        if col not in known:
            raise ParameterError(f"objectives[{i}].{key}", col,
                                 f"must be a column of the sweep: {', '.join(known)}")
        objectives.append(Objective(col, "min" if key == "minimize" else "max"))
    constraints = []
    for i, c in enumerate(data.get("constraints", [])):
        if not isinstance(c, dict) or set(c) - {"column", "min", "max"} or "column" not in c:
            raise ParameterError(f"constraints[{i}]", c, "must hold column and min and/or max")
        if c["column"] not in known:
            raise ParameterError(f"constraints[{i}].column", c["column"],
                                 f"must be a column of the sweep: {', '.join(known)}")
        bounds = {}
        for key in ("min", "max"):
            v = c.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                                  or not math.isfinite(v)):
                raise ParameterError(f"constraints[{i}].{key}", v, "must be a finite number")
            bounds[key] = None if v is None else float(v)
        if bounds["min"] is None and bounds["max"] is None:
            raise ParameterError(f"constraints[{i}]", c, "must give min or max")
        constraints.append(Constraint(c["column"], bounds["min"], bounds["max"]))
    opt = data.get("optimize", {})
    if not isinstance(opt, dict) or set(opt) - {"population", "generations", "seed"}:
        raise ParameterError("optimize", opt, "must be a table of population, generations, seed")
    return OptimizeSpec(spec, tuple(objectives), tuple(constraints),
                        _int(opt, "population", 64, 4, 100_000),
                        _int(opt, "generations", 30, 1, 10_000),
                        _int(opt, "seed", spec.seed, 0, 2 ** 63 - 1))


def load_optimize(path) -> OptimizeSpec:
    """The :class:`OptimizeSpec` of the spec file ``path``."""
    from ..io import tomllib
    from .spec import load_spec
    spec = load_spec(path, extra_keys=OPTIMIZE_KEYS)
    return parse_optimize(spec, tomllib.loads(spec.text))


@dataclasses.dataclass(frozen=True)
class OptimizeResult:
    """The Pareto set: ``values`` (n, p) parameter values, ``columns``
    {column: (n,)} of the evaluator, ``evaluations`` designs evaluated,
    ``generations`` run, ``history`` the front size per generation."""

    spec: OptimizeSpec
    values: np.ndarray
    columns: dict
    evaluations: int
    generations: int
    history: tuple

    def table(self) -> dict:
        """{column: ndarray}: each parameter by name, then every output column."""
        out = {p.name: self.values[:, j] for j, p in enumerate(self.spec.sweep.parameters)}
        out.update(self.columns)
        return out


def _evaluate(ospec: OptimizeSpec, values: np.ndarray, evaluator, client):
    spec = ospec.sweep
    args = (spec.paths, spec.speeds, spec.outputs, spec.band_hz, spec.road)
    if client is None:
        return [evaluator(spec.base(), args[0], values, *args[1:])]
    try:
        info = client.scheduler_info(n_workers=-1)    # all of them (dask lists 5 by default)
    except TypeError:
        info = client.scheduler_info()
    n = len(info.get("workers", {})) or 1
    parts = np.array_split(values, min(n, len(values)))
    futures = [client.submit(evaluator, spec.base(), args[0], part, *args[1:], pure=False)
               for part in parts if len(part)]
    return client.gather(futures)


def _merge(results) -> tuple:
    cols = {k: np.concatenate([r.columns[k] for r in results]) for k in results[0].columns}
    err = np.concatenate([r.error for r in results])
    return cols, err


def optimize(ospec: OptimizeSpec, evaluator=None, client=None, progress=None) -> OptimizeResult:
    """Run NSGA-II on ``ospec`` (module docstring).

    Parameters
    ----------
    ospec : OptimizeSpec
    evaluator : callable, optional
        ``evaluate(base, paths, values, speeds, outputs, band_hz, road)``
        (default :func:`hisride.sweep.runner.default_evaluator`).
    client : dask.distributed.Client, optional
        Evaluate each population split over its workers; None: in process.
    progress : callable, optional
        ``progress(generation, evaluations, front_size)`` after each generation.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    if evaluator is None:
        from .runner import default_evaluator
        evaluator = default_evaluator(ospec.sweep.base())
    spec = ospec.sweep
    objectives, constraints = ospec.objectives, ospec.constraints
    seen = {"n": 0, "gen": 0, "history": []}

    class _Problem(Problem):
        def __init__(self):
            super().__init__(n_var=len(spec.parameters), n_obj=len(objectives),
                             n_ieq_constr=max(1, sum((c.low is not None) + (c.high is not None)
                                                     for c in constraints)),
                             xl=0.0, xu=1.0)

        def _evaluate(self, x, out, *args, **kwargs):
            values = from_unit(spec, np.atleast_2d(x))
            cols, err = _merge(_evaluate(ospec, values, evaluator, client))
            bad = np.array([e is not None for e in err])
            f = np.column_stack([cols[o.column] * (1.0 if o.sense == "min" else -1.0)
                                 for o in objectives])
            g = []
            for c in constraints:
                v = cols[c.column]
                scale = max(abs(c.high if c.high is not None else c.low), 1e-300)
                if c.high is not None:
                    g.append((v - c.high) / scale)
                if c.low is not None:
                    g.append((c.low - v) / scale)
            g = np.column_stack(g) if g else np.zeros((len(values), 1)) - 1.0
            f[bad], g[bad] = _FAILED, _FAILED
            out["F"], out["G"] = f, g
            seen["n"] += len(values)

    def _callback(algorithm):
        seen["gen"] += 1
        front = algorithm.opt
        seen["history"].append(len(front) if front is not None else 0)
        if progress:
            progress(seen["gen"], seen["n"], seen["history"][-1])

    res = minimize(_Problem(), NSGA2(pop_size=ospec.population), ("n_gen", ospec.generations),
                   seed=int(ospec.seed % (2 ** 32)), callback=_callback, verbose=False)
    x = np.empty((0, len(spec.parameters))) if res.X is None else np.atleast_2d(res.X)
    values = from_unit(spec, x)
    if len(values):
        cols, err = _merge(_evaluate(ospec, values, evaluator, client))
        keep = np.array([e is None for e in err])
        values = values[keep]
        cols = {k: v[keep] for k, v in cols.items()}
        order = np.lexsort([cols[o.column] for o in objectives[::-1]])
        values, cols = values[order], {k: v[order] for k, v in cols.items()}
    else:
        cols = {k: np.empty(0) for k in _columns(spec)}
    return OptimizeResult(ospec, values, cols, seen["n"], seen["gen"], tuple(seen["history"]))


#: Marker file of an optimisation directory, and the files it may hold.
MARKER = ".hisride-optimize"
_FILES = ("pareto.parquet", "pareto.png", "spec.toml", "meta.json", MARKER)


def _check_out(out):
    """``out`` new, empty or a previous optimisation's (only its files); refused
    and untouched otherwise."""
    from .runner import check_out_dir

    def foreign(d):
        return [e for e in sorted(d.iterdir()) if e.name not in _FILES and
                not e.name.startswith(".") or e.is_symlink()]

    d, _ = check_out_dir(out, "optimisation", "optimize-out",
                         lambda d: (d / MARKER).is_file(),
                         lambda d: [e.name for e in foreign(d)], MARKER, links=False)
    return d


def run_optimize(ospec: OptimizeSpec, out, workers=None, scheduler=None, evaluator=None,
                 progress: bool = True) -> dict:
    """:func:`optimize` on a Dask client (as :func:`hisride.sweep.runner.run_sweep`)
    and its outputs in ``out``: ``pareto.parquet`` (parameters, every output
    column), ``pareto.png`` (the set on the first two objectives, coloured by a
    third column where there is one), ``spec.toml``, ``meta.json``.  Returns
    the summary written to ``meta.json``."""
    import os
    import sys
    import time

    import pyarrow as pa
    import pyarrow.parquet as pq

    from .. import __version__
    from .runner import _atomic, _write_json, _write_text, dask_client, default_evaluator
    d = _check_out(out)
    t0 = time.perf_counter()
    evaluator = evaluator or default_evaluator(ospec.sweep.base())

    def say(gen, n, front):
        if progress:
            print(f"hisride optimize: generation {gen}/{ospec.generations}, {n} designs, "
                  f"front {front}", file=sys.stderr)
    with dask_client(workers, scheduler) as (client, _threads):
        res = optimize(ospec, evaluator, client, say)
    seconds = time.perf_counter() - t0
    d.mkdir(exist_ok=True)
    # the marker first: a run killed while writing leaves a directory the next
    # run recognises as its own
    _write_json(d / MARKER, {"kind": "hisride optimize", "files": list(_FILES)})
    table = pa.table({k: np.asarray(v, dtype=float) for k, v in res.table().items()})
    _atomic(d / "pareto.parquet", lambda tmp: pq.write_table(table, tmp))
    objs = [o.column for o in ospec.objectives]
    summary = {"hisride_version": __version__, "vehicle": ospec.sweep.vehicle,
               "pareto_designs": int(len(res.values)), "evaluations": res.evaluations,
               "generations": res.generations, "population": ospec.population,
               "seed": ospec.seed, "seconds": seconds, "objectives":
                   [{"column": o.column, "sense": o.sense} for o in ospec.objectives],
               "front_size_per_generation": list(res.history), "out": os.fspath(d)}
    if len(res.values) and len(objs) >= 2:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401 - closed below
        from .plots import plot_pareto
        cols = res.table()
        third = next((c for c in ospec.sweep.output_columns if c not in objs), None)
        fig, _ = plot_pareto(cols, objs[0], objs[1], color=third,
                             maximize_y=ospec.objectives[1].sense == "max")
        _atomic(d / "pareto.png", lambda tmp: fig.savefig(tmp, format="png", dpi=120))
        matplotlib.pyplot.close(fig)
    _write_text(d / "spec.toml", ospec.sweep.text)
    _write_json(d / "meta.json", summary)
    return summary
