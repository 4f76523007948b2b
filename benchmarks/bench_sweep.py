"""Benchmark: the batched ride table of many designs (issue 13, item 1).

Designs/s of :func:`hisride.sweep.batch.evaluate` on ONE core (BLAS pinned to
one thread) for the half-car ride table (4 indices x 2 speeds, 0-20 Hz) of
``typical`` designs sampled in a box:

* ``a``: valves (both cylinder valves and the accumulator valve), accumulator
  gas volume, springs and body mass vary (goal >= 50,000/s); springs the same
  on both sides (a mirror-symmetric design);
* ``a_asymmetric``: the same with the left and right springs sampled
  independently (every design asymmetric: the general 4x4 solve);
* ``b``: ``a`` plus the pipe lengths and diameters (goal >= 10,000/s).

Beside them, in the same run, today's per-design loops: ``rms_quadrature`` per
design and speed, and the H2 route of ``examples/design_sweep.py``
(``rms_h2(ride_system(v, road, speed))``); and the worst relative difference
of the batch from ``rms_quadrature`` on a sample including corners of the
box; then the example sweep (its 2^20 designs, ``examples/sweep_typical.toml``)
through ``run_sweep`` on 1 and 2 embedded Dask workers, alternated over three
rounds, best of each (goal: 2 workers >= 1.7 x one), beside the machine's own
2-process scaling on pure CPU work measured before each round (the ceiling at
that moment), their tables compared,
and the largest worker's memory
(``--no-workers`` skips this part).  Also the full car: designs/s of
:func:`hisride.sweep.batch.car.evaluate_car` on ``full_car_roll_his`` (valves,
accumulators, springs and mass; the mechanics alone; and with pipe diameters
and lengths too) beside the reference per-design loop, and their worst
difference.  The machine's load average is printed too: on a shared machine another
process on the sibling core slows the numbers down.  Prints JSON.
"""
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: before numpy loads BLAS

import itertools  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, np  # noqa: E402

import hisride  # noqa: E402
from hisride.ride import ride_system, rms_h2  # noqa: E402
from hisride.sweep import batch  # noqa: E402
from hisride.sweep.paths import apply, build, vehicle_dict  # noqa: E402

A = "hydraulics.circuits[*]"
SPEEDS = (10.0, 30.0)
BAND = (0.0, 20.0)
N = 20_000
# path: (low, high, log scale); "spring" is one column set on both sides
BOX_A = {
    f"{A}.elements[2].accumulator.gas_volume": (2e-4, 4e-3, True),
    f"{A}.elements[0].resistance": (3e7, 1e9, True),
    f"{A}.elements[4].resistance": (3e7, 1e9, True),
    f"{A}.elements[2].elements[0].resistance": (3e7, 1e9, True),
    "left.spring_stiffness": (8e3, 3e4, False),
    "right.spring_stiffness": (8e3, 3e4, False),
    "body.mass": (450.0, 800.0, False),
}
BOX_B = dict(BOX_A, **{
    f"{A}.elements[1].length": (0.3, 4.0, True),
    f"{A}.elements[3].length": (0.3, 4.0, True),
    f"{A}.elements[1].diameter": (0.008, 0.03, True),
    f"{A}.elements[3].diameter": (0.008, 0.03, True),
})


def sample(box, n, rng, symmetric_springs=True):
    lo, hi, log = (np.array(x) for x in zip(*box.values()))
    u = rng.random((n, lo.size))
    if symmetric_springs:
        paths = list(box)
        u[:, paths.index("right.spring_stiffness")] = u[:, paths.index("left.spring_stiffness")]
    return np.where(log, lo * (hi / lo) ** u, lo + (hi - lo) * u)


def corners(box, count, rng):
    lo, hi, _ = (np.array(x) for x in zip(*box.values()))
    every = np.array(list(itertools.product(*zip(lo, hi))))
    return every[rng.choice(len(every), size=min(count, len(every)), replace=False)]


def throughput(base, paths, values, repeat=3):
    batch.evaluate(base, paths, values[:500])                       # warm-up
    t = median_time(lambda: batch.evaluate(base, paths, values), repeat=repeat, warmup=0)
    res = batch.evaluate(base, paths, values)
    return {"designs": len(values), "seconds": t, "designs_per_s": len(values) / t,
            "failed": int(sum(e is not None for e in res.error)),
            "refined_fraction": float(np.mean(res.panels > res.panels.min())),
            "mean_panels": float(np.mean(res.panels)),
            "max_error_estimate": float(np.nanmax(res.error_estimate))}


def worst_vs_quadrature(base, paths, values):
    res = batch.evaluate(base, paths, values, speeds=SPEEDS, band_hz=BAND)
    data = vehicle_dict(base)
    worst = 0.0
    for i, row in enumerate(values):
        v = build(apply(data, paths, row))
        for speed in SPEEDS:
            ref = hisride.rms_quadrature(v, hisride.Road(), speed, band_hz=BAND)
            for o in batch.DEFAULT_OUTPUTS:
                worst = max(worst, abs(res.columns[f"{o}@{speed:g}"][i] / ref[o] - 1))
    return worst


def per_design_loops(base, paths, values):
    data = vehicle_dict(base)
    road = hisride.Road()
    designs = [build(apply(data, paths, row)) for row in values]

    def quadrature():
        for v in designs:
            for speed in SPEEDS:
                hisride.rms_quadrature(v, road, speed, band_hz=BAND)

    def h2():
        for v in designs:
            for speed in SPEEDS:
                rms_h2(ride_system(v, road, speed, band_hz=BAND), BAND)

    t_q = median_time(quadrature, repeat=1, warmup=1)
    t_h2 = median_time(h2, repeat=1, warmup=1)
    return len(designs) / t_q, len(designs) / t_h2


def _spin(seconds):
    """CPU work for ``seconds``: a Python loop and a small BLAS product, as the
    evaluator mixes them; returns the rounds done."""
    import time as _time
    a = np.random.default_rng(0).random((200, 200))
    t, n = _time.perf_counter(), 0
    while _time.perf_counter() - t < seconds:
        x = 0
        for i in range(20000):
            x += i * i
        a @ a
        n += 1
    return n


def machine_scaling(seconds=3.0):
    """The machine's own 2-process throughput over one process's on pure CPU
    work (the ceiling of any 2-worker speed-up at that moment: on this VM it
    moves between about 1.6 and 2.1 from minute to minute)."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    with ctx.Pool(1) as pool:
        one = pool.map(_spin, [seconds])[0]
    with ctx.Pool(2) as pool:
        two = sum(pool.map(_spin, [seconds, seconds]))
    return two / one


def workers_scaling(n_designs=2 ** 20, rounds=3):
    """The example spec's first ``n_designs`` through ``run_sweep`` on 1 and on
    2 embedded workers, alternated for ``rounds`` rounds (the VM has another
    tenant whose load comes and goes: each count's best round is reported, with
    every round beside it), the tables compared, and the largest worker RSS
    (children's ru_maxrss) [MB].  Rates over the whole run (cluster start and
    the final merge included) and over the compute phase alone.  The client's
    own first imports (Dask, pyarrow) are paid before the first round, so that
    neither count is charged them."""
    import resource
    import tempfile

    import dask.distributed
    import pyarrow.parquet as pq
    assert dask.distributed.Client      # the client's imports, paid before timing

    from hisride.sweep.runner import run_sweep
    from hisride.sweep.spec import load_spec, parse_spec
    spec_path = Path(__file__).resolve().parents[1] / "examples" / "sweep_typical.toml"
    text = spec_path.read_text().replace("n = 1048576", f"n = {n_designs}")
    spec = parse_spec(text, str(spec_path), spec_path.parent)
    assert spec.n_designs == n_designs and load_spec(spec_path).n_designs >= n_designs
    runs = {1: [], 2: []}
    identical = True
    with tempfile.TemporaryDirectory() as tmp:
        machine = []
        for r in range(rounds):
            machine.append(machine_scaling())
            tables = []
            for w in (1, 2):
                d = Path(tmp) / f"w{w}-{r}"
                summary = run_sweep(spec, d, workers=w, progress=False)
                meta = json.loads((d / "meta.json").read_text())
                runs[w].append({"designs_per_s": summary.designs_per_s,
                                "designs_per_s_compute": meta["designs_per_s_compute"],
                                "seconds_startup_merge": meta["seconds_startup"]
                                + meta["seconds_merge"]})
                tables.append(pq.read_table(d / "results.parquet"))
            identical &= bool(tables[0].equals(tables[1]))
    out = {}
    for w in (1, 2):
        out[f"workers_{w}_designs_per_s"] = max(x["designs_per_s"] for x in runs[w])
        out[f"workers_{w}_designs_per_s_compute"] = max(x["designs_per_s_compute"]
                                                       for x in runs[w])
        out[f"workers_{w}_seconds_startup_merge"] = min(x["seconds_startup_merge"]
                                                       for x in runs[w])
        out[f"workers_{w}_rounds"] = runs[w]
    out["speedup_2_vs_1_workers"] = (out["workers_2_designs_per_s"]
                                     / out["workers_1_designs_per_s"])
    # the evaluation's scaling: the compute phase (cluster start and the
    # final merge are fixed costs of either run)
    out["speedup_2_vs_1_workers_compute"] = (out["workers_2_designs_per_s_compute"]
                                             / out["workers_1_designs_per_s_compute"])
    out["speedup_2_vs_1_workers_per_round"] = [
        b["designs_per_s"] / a["designs_per_s"] for a, b in zip(runs[1], runs[2])]
    out["speedup_2_vs_1_workers_compute_per_round"] = [
        b["designs_per_s_compute"] / a["designs_per_s_compute"]
        for a, b in zip(runs[1], runs[2])]
    # baseline, same run: what two processes of pure CPU work got just before
    out["machine_2_vs_1_process_per_round"] = machine
    out["tables_identical"] = identical
    out["designs"] = n_designs
    out["max_worker_rss_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    out["speedup_goal"] = 1.7
    return out


# the full car: path: (low, high, log scale)
FULL = "hydraulics.circuits[*]"
BOX_FULL = {
    f"{FULL}.edges[*].elements[0].resistance": (3e7, 1e9, True),
    f"{FULL}.taps[0].elements[0].resistance": (3e7, 1e9, True),
    f"{FULL}.taps[0].accumulator.gas_volume": (4e-4, 4e-3, True),
    "corners[*].spring_stiffness": (9e3, 3e4, False),
    "body.mass": (900.0, 1500.0, False),
}
BOX_FULL_PIPES = dict(BOX_FULL, **{
    f"{FULL}.edges[*].elements[1].diameter": (0.012, 0.032, True),
    f"{FULL}.edges[1].elements[1].length": (0.5, 3.0, True),
})
FULL_OUTPUTS = ("bounce_acc_wk", "roll_acc_we", "pitch_acc_we", "tyre_force_fl",
                "deflection_fl")


def full_car(n=2000, n_check=6):
    """evaluate_car on the HIS full car beside the reference loop (same designs)."""
    from hisride.sweep.batch.car import evaluate_car
    from hisride.sweep.reference import evaluate_reference
    rng = np.random.default_rng(17)
    car = hisride.preset("full_car_roll_his")
    paths = list(BOX_FULL)
    vals = sample(BOX_FULL, n, rng, symmetric_springs=False)
    out = {}
    for name, cols in (("hydraulics_and_mechanics", slice(None)), ("mechanics", slice(3, 5))):
        ps, vs = paths[cols], vals[:, cols]
        evaluate_car(car, ps, vs[:50], SPEEDS, FULL_OUTPUTS)              # warm-up
        t = median_time(lambda: evaluate_car(car, ps, vs, SPEEDS, FULL_OUTPUTS), repeat=1,
                        warmup=0)
        out[f"{name}_designs_per_s"] = n / t
    check = np.vstack([corners(BOX_FULL, 2, rng), vals[:n_check]])
    t0 = time.perf_counter()
    ref = evaluate_reference(car, paths, check, SPEEDS, FULL_OUTPUTS, BAND, hisride.Road())
    out["reference_designs_per_s"] = len(check) / (time.perf_counter() - t0)
    got = evaluate_car(car, paths, check, SPEEDS, FULL_OUTPUTS)
    out["worst_rel_diff_vs_reference"] = max(
        float(np.nanmax(np.abs(got.columns[k] / ref.columns[k] - 1))) for k in ref.columns)
    out["speedup_vs_reference"] = out["hydraulics_and_mechanics_designs_per_s"] / \
        out["reference_designs_per_s"]
    # line sizes too: the friction factor per design
    pp, vp = list(BOX_FULL_PIPES), sample(BOX_FULL_PIPES, n, rng, symmetric_springs=False)
    t = median_time(lambda: evaluate_car(car, pp, vp, SPEEDS, FULL_OUTPUTS), repeat=1, warmup=0)
    out["plus_pipe_diameters_lengths_designs_per_s"] = n / t
    return out


def main():
    rng = np.random.default_rng(13)
    base = hisride.typical()
    load_before = os.getloadavg()[0]
    pa, pb = list(BOX_A), list(BOX_B)
    va = sample(BOX_A, N, rng)
    va_asym = sample(BOX_A, N, rng, symmetric_springs=False)
    vb = sample(BOX_B, N, rng)
    case_a = throughput(base, pa, va)
    case_a_asym = throughput(base, pa, va_asym)
    case_b = throughput(base, pb, vb)
    quad_per_s, h2_per_s = per_design_loops(base, pa, va[:4])
    t0 = time.perf_counter()
    err_a = worst_vs_quadrature(base, pa, np.vstack([corners(BOX_A, 24, rng), va[:16],
                                                     va_asym[:8]]))
    err_b = worst_vs_quadrature(base, pb, np.vstack([corners(BOX_B, 16, rng), vb[:8]]))
    t_check = time.perf_counter() - t0
    full = full_car()
    scaling = workers_scaling() if "--no-workers" not in sys.argv else None
    print(json.dumps({
        "benchmark": "batched_ride_table_typical",
        "table": {"outputs": list(batch.DEFAULT_OUTPUTS), "speeds": list(SPEEDS),
                  "band_hz": list(BAND)},
        "blas_threads": 1,
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "a_valves_accumulators_springs_mass": case_a,
        "a_goal_designs_per_s": 50_000,
        "a_asymmetric_springs": case_a_asym,
        "b_plus_pipe_lengths_diameters": case_b,
        "b_goal_designs_per_s": 10_000,
        "per_design_rms_quadrature_designs_per_s": quad_per_s,
        "per_design_h2_designs_per_s": h2_per_s,
        "speedup_a_vs_h2_loop": case_a["designs_per_s"] / h2_per_s,
        "speedup_a_vs_quadrature_loop": case_a["designs_per_s"] / quad_per_s,
        "worst_rel_diff_vs_rms_quadrature_a": err_a,
        "worst_rel_diff_vs_rms_quadrature_b": err_b,
        "accuracy_goal": 0.01,
        "accuracy_check_seconds": t_check,
        "full_car_roll_his": full,
        "sweep_on_workers": scaling,
    }, indent=2))


if __name__ == "__main__":
    main()
