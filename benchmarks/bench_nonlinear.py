"""Benchmark: the nonlinear time-domain simulation (issue 15's speed goal).

The canonical car with every nonlinear element (:func:`hisride.nonlinear.example_car`,
orifice valves, precharged accumulators, stroke-dependent chambers; built on
``typical``) on a 60 s random road record (the paper's average road,
``hisride.Road()``, at 20 m/s, seed 1) with outputs at 1 kHz, on ONE core:

* the fast path (``simulate(method="fast")``, the compiled SDIRK integrator;
  goal: 50 x faster than real time, i.e. the 60 s record in under 1.2 s),
  the median of a few runs, numba's compilation (or cache load) timed apart
  and excluded; beside it the same path at a twice longer and a twice
  shorter step (the step-accuracy trade-off);
* the reference paths on the first ``PIECE`` seconds of the same record,
  their time scaled linearly to 60 s: ``simulate(method="Radau")`` (solve_ivp
  on the model's Python right-hand side and analytic Jacobian) and
  ``control.input_output_response`` on ``model.nlsys()`` (its default RK45,
  and Radau with a finite-difference Jacobian);
* the RMS difference (over the reference's RMS) of the main outputs between
  the fast path and Radau on that piece, broadband and in the ride band
  0-20 Hz (Hann-windowed spectra).

Prints JSON.
"""
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: before numpy loads BLAS

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import np  # noqa: E402

import control  # noqa: E402

import hisride  # noqa: E402
from hisride.nonlinear import NonlinearModel, example_car, fast, random_road, simulate  # noqa: E402

DURATION = 60.0
FS = 1000.0
SPEED = 20.0
PIECE = 0.5          # [s] of the record for the slow reference paths
REPEAT = 3
GOAL = 50.0          # x real time
MAIN = ("bounce_acc", "roll_acc", "deflection_left", "deflection_right", "tyre_force_left",
        "tyre_force_right")


def _rms_diff(got, ref, band=False):
    """RMS of got - ref over the RMS of ref; with ``band`` of their 0-20 Hz
    content (Hann-windowed spectra: the piece is not periodic, and the window
    keeps the 220-250 Hz content from leaking into the band)."""
    if band:
        win = np.hanning(ref.size)
        keep = np.fft.rfftfreq(ref.size, 1 / FS) <= 20.0
        d, r = (np.abs(np.fft.rfft(win * z))[keep] for z in (got - ref, ref))
        return float(np.sqrt(np.sum(d ** 2) / np.sum(r ** 2)))
    return float(np.sqrt(np.mean((got - ref) ** 2) / np.mean(ref ** 2)))


def _diffs(outputs, ref, n):
    broad = {k: _rms_diff(outputs[k][:n], ref[k]) for k in MAIN}
    band = {k: _rms_diff(outputs[k][:n], ref[k], band=True) for k in MAIN}
    return broad, band


def main():
    load_before = os.getloadavg()[0]
    car = example_car()
    model = NonlinearModel(car)
    road = random_road(car, hisride.Road(), speed=SPEED, duration=DURATION,
                       rng=np.random.default_rng(1))
    t0 = time.perf_counter()
    fast.warm_up(fast.compile_model(model))
    compile_s = time.perf_counter() - t0

    runs = [simulate(model, road, DURATION, fs=FS) for _ in range(REPEAT)]
    best = sorted(runs, key=lambda r: r.elapsed_s)[len(runs) // 2]
    elapsed = [r.elapsed_s for r in runs]
    med = float(np.median(elapsed))

    n = int(round(PIECE * FS)) + 1
    t0 = time.perf_counter()
    radau = simulate(model, road, PIECE, fs=FS, method="Radau")
    radau_s = time.perf_counter() - t0
    ref = {k: radau.outputs[k] for k in MAIN}

    sysnl = model.nlsys()
    t_piece = np.arange(n) / FS
    u_piece = road.many(t_piece)
    nlsys = {}
    for meth in ("RK45", "Radau"):
        t0 = time.perf_counter()
        resp = control.input_output_response(sysnl, t_piece, u_piece, X0=np.zeros(sysnl.nstates),
                                             solve_ivp_method=meth)
        el = time.perf_counter() - t0
        y = {k: resp.outputs[sysnl.output_labels.index(k)] for k in MAIN}
        nlsys[meth] = {"elapsed_s": el, "scaled_to_60s_s": el * DURATION / PIECE,
                       "realtime_factor": PIECE / el,
                       "worst_rms_diff_vs_radau": max(_diffs(y, ref, n)[0].values())}

    broad, band = _diffs(best.outputs, ref, n)
    tradeoff = []
    for step in (1e-3, 5e-4, 2.5e-4):
        r = best if step == best.info["step_s"] else simulate(model, road, DURATION, fs=FS,
                                                               max_step=step)
        b, lp = _diffs(r.outputs, ref, n)
        tradeoff.append({"step_s": r.info["step_s"], "elapsed_s": r.elapsed_s,
                         "rms_diff_vs_radau": b,
                         "realtime_factor": r.realtime_factor,
                         "newton_iterations_per_stage": r.info["newton_iterations"]
                         / (2 * r.info["steps"]),
                         "worst_rms_diff_vs_radau": max(b.values()),
                         "worst_rms_diff_vs_radau_0_20hz": max(lp.values()),
                         "worst_output": max(b, key=b.get)})

    info = best.info
    print(json.dumps({
        "benchmark": "nonlinear_simulation_60s",
        "car": car.name,
        "nstates": model.nstates,
        "road": "hisride.Road() (the paper's average road), seed 1",
        "speed_m_s": SPEED, "duration_s": DURATION, "output_hz": FS,
        "blas_threads": 1,
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "compile_s": compile_s,
        "compile_note": "numba compilation, or its on-disk cache load, once per process; "
                        "excluded from every timing below",
        "fast": {"elapsed_s": med, "runs_s": elapsed, "realtime_factor": DURATION / med,
                 "goal_realtime_factor": GOAL, "goal_met": DURATION / med >= GOAL,
                 "step_s": info["step_s"], "substeps": info["substeps"], "steps": info["steps"],
                 "newton_iterations": info["newton_iterations"],
                 "jacobians": best.njev, "inversions": info["inversions"],
                 "integrate_s": info["integrate_s"]},
        "fast_step_tradeoff": tradeoff,
        "radau": {"piece_s": PIECE, "elapsed_s": radau_s,
                  "scaled_to_60s_s": radau_s * DURATION / PIECE,
                  "realtime_factor": PIECE / radau_s, "nfev": radau.nfev, "njev": radau.njev,
                  "rtol": 1e-6, "atol": 1e-9},
        "nlsys_input_output_response": dict(piece_s=PIECE, **nlsys),
        "scaling_note": f"Radau and input_output_response run on the first {PIECE:g} s of "
                        "the same record; their times are scaled linearly to 60 s",
        "speedup_fast_vs_radau": radau_s * DURATION / PIECE / med,
        "speedup_fast_vs_nlsys_rk45": nlsys["RK45"]["scaled_to_60s_s"] / med,
        "accuracy_vs_radau": {
            "piece_s": PIECE,
            "rms_diff_over_rms": broad, "worst": max(broad.values()),
            "rms_diff_over_rms_0_20hz": band, "worst_0_20hz": max(band.values()),
            "note": "the broadband difference is the pipe modes at 220-250 Hz (damping "
                    "ratios 0.003-0.05), shifted in frequency by ~(omega h)^2 / 24 (8 % at "
                    "the default 1 ms step, 2 % at 0.5 ms); the model's pipe order is "
                    "fitted over 0-20 Hz"},
    }, indent=2))


if __name__ == "__main__":
    main()
