"""Benchmark: the ride-band reduced model (hisride.reduce) of the canonical car.

Times, same run, one BLAS thread: ``reduction(lti(car), car)`` (the whole
search, the exact reference cached as in repeated use), its construction
steps alone (fast-mode residualisation + scaled balancing), ``control.balred``
alone at the same order (slycot, DC matching), and ``hisride.lti(car)``.
Reports states and cond(A) before/after, the error against the exact model,
and the discretisation error (Tustin, ZOH at 1 and 5 ms) of both models over
0-20 Hz.  Goal (issue 9): reduction <= 20 ms.  Prints JSON.
"""
import json
import sys
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import median_time, np  # noqa: E402

import control  # noqa: E402

import hisride  # noqa: E402
from hisride import reduce as red_mod  # noqa: E402
from hisride.mechanics import DOFS  # noqa: E402
from hisride.vehicle import OUTPUTS  # noqa: E402


def _frf(sys, w):
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    z = 1j * w if sys.dt == 0 else np.exp(1j * w * sys.dt)
    x = np.linalg.solve(z[:, None, None] * np.eye(a.shape[0]) - a,
                        np.broadcast_to(b, (w.size,) + b.shape))
    return c @ x + d


def _disc_error(cont, dt, method, w):
    """max_w |G_d(e^{jwT}) - G(jw)| / max_w |G(jw)|, worst ride entry (xi inputs)."""
    rows = [cont.output_labels.index(n) for n in list(DOFS) + list(OUTPUTS)]
    g = _frf(cont, w)[:, rows, :2]
    gd = _frf(cont.sample(dt, method=method), w)[:, rows, :2]
    return float(np.max(np.abs(gd - g).max(axis=0) / np.abs(g).max(axis=0)))


def main():
    car = hisride.typical()
    full = hisride.lti(car)
    result = red_mod.reduction(full, car)
    r = result.n_states
    a, b, c, d = (np.asarray(x, dtype=float) for x in (full.A, full.B, full.C, full.D))
    limit = result.fast_limit_rad_s

    def construct():
        a1, b1, c1, d1, _ = red_mod.fast_split(a, b, c, d, limit)
        u, y = red_mod._scales(a1, b1, c1, d1, (0.0, 20.0))
        return red_mod._balance(a1, b1, c1, u, y)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        balred_ms = 1e3 * median_time(lambda: control.balred(full, r, method="matchdc"),
                                      repeat=5, warmup=1)
    reduce_ms = 1e3 * median_time(lambda: red_mod.reduction(full, car), repeat=10)
    construct_ms = 1e3 * median_time(construct, repeat=30)
    lti_ms = 1e3 * median_time(lambda: hisride.lti(car), repeat=10)
    w = 2 * np.pi * np.linspace(0.0, 20.0, 401)
    disc = {f"{m}_{int(dt * 1e3)}ms": {"full": _disc_error(full, dt, m, w),
                                        "reduced": _disc_error(result.sys, dt, m, w)}
            for dt in (1e-3, 5e-3) for m in ("tustin", "zoh")}
    print(json.dumps({
        "benchmark": "reduce",
        "car": car.name,
        "states": {"full": result.n_full, "after_fast_residualisation": result.n_slow,
                   "reduced": r},
        "fast_limit_rad_s": limit,
        "max_pole_rad_s": {"full": float(np.abs(control.poles(full)).max()),
                           "reduced": float(np.abs(control.poles(result.sys)).max())},
        "cond_A": {"full": result.cond_full, "reduced": result.cond_reduced},
        "vs_exact": {"max_mag": result.max_mag, "max_phase_deg": result.max_phase_deg,
                     "worst": result.worst, "rolloff_ratio": result.rolloff},
        "reduction_ms": reduce_ms,
        "reduction_goal_ms": 20.0,
        "construction_only_ms": construct_ms,
        "baseline_control_balred_matchdc_ms": balred_ms,
        "lti_build_ms": lti_ms,
        "discretisation_error_0_20Hz": disc,
    }, indent=2))


if __name__ == "__main__":
    main()
