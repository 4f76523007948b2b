"""Benchmark: the self-sized LTI model on issue 8's 165 plausible cars.

Every parameter of the canonical car scaled by a log-uniform factor in 0.3-3
(``tests/plausible.py``, seed 2026).  Per car: ``hisride.lti(car)`` cold
(order search included, the cache cleared), the chosen order and states, and
the state-space cross-check (:func:`hisride.accuracy.accuracy` of the built
model).  Baseline, same run: the unchecked build at the fixed default order
(3 branches, 1 Pi-section per pipe), and how often that order meets the bound.
Goal (issue 8): every car within 1 % / 1 deg or a ModelError; median build
including the check <= 50 ms.  Prints JSON.
"""
import json
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
from _common import median_time, np  # noqa: E402

import hisride  # noqa: E402
from hisride import order  # noqa: E402
from hisride.accuracy import accuracy  # noqa: E402
from hisride.statespace import assemble  # noqa: E402
from plausible import plausible_cars  # noqa: E402

N_CARS, SEED = 165, 2026


def _stats(values) -> dict:
    values = np.asarray(values, dtype=float)
    return {"min": float(values.min()), "median": float(np.median(values)),
            "p90": float(np.percentile(values, 90)), "max": float(values.max())}


def main():
    cars = plausible_cars(N_CARS, SEED)
    default_ok, auto_ok, refused, warned = 0, 0, [], 0
    states, build_ms, cached_ms, baseline_ms, evaluations = [], [], [], [], []
    max_branches, max_segments, uniform = Counter(), Counter(), 0
    worst_default = (0.0, 0.0)
    for car in cars:
        default = order.check_order(car, 3, 1)
        default_ok += default.within()
        worst_default = max(worst_default, (default.max_mag, default.max_phase_deg))
        order._lti_order_cached.cache_clear()
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                sys_ = hisride.lti(car)
        except hisride.ModelError as err:
            refused.append({"car": car.name, "error": str(err)})
            continue
        build_ms.append(1e3 * (time.perf_counter() - t0))
        warned += bool(caught)
        cached_ms.append(1e3 * median_time(lambda: hisride.lti(car), repeat=3, warmup=0))
        baseline_ms.append(1e3 * median_time(lambda: assemble(car, 3, 1), repeat=3, warmup=0))
        chosen = order.lti_order(car)
        auto_ok += accuracy(car, (0.0, 20.0), sys=sys_).within()
        states.append(sys_.nstates)
        evaluations.append(chosen.evaluations)
        max_branches[chosen.branches] += 1
        max_segments[chosen.segments] += 1
        uniform += chosen.uniform
    print(json.dumps({
        "benchmark": "lti_order",
        "cars": N_CARS,
        "seed": SEED,
        "default_order_within_bound": default_ok / N_CARS,
        "baseline_default_order_worst": {"max_mag": worst_default[0],
                                         "max_phase_deg": worst_default[1]},
        "auto_within_bound_state_space_check": auto_ok / N_CARS,
        "auto_refused_model_error": len(refused) / N_CARS,
        "refused": refused,
        "auto_warnings": warned,
        "auto_uniform_order": uniform / max(len(states), 1),
        "caps": {"branches": order.AUTO_MAX_BRANCHES, "segments": order.AUTO_MAX_SEGMENTS},
        "max_branches_per_car": {str(k): v for k, v in sorted(max_branches.items())},
        "max_segments_per_car": {str(k): v for k, v in sorted(max_segments.items())},
        "n_states": _stats(states),
        "candidate_evaluations": _stats(evaluations),
        "build_with_check_ms": _stats(build_ms),
        "build_goal_ms": 50.0,
        "build_cached_ms": _stats(cached_ms),
        "baseline_unchecked_default_build_ms": _stats(baseline_ms),
    }, indent=2))


if __name__ == "__main__":
    main()
