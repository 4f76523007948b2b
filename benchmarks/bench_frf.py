"""Benchmark: exact FRF of the canonical HIS car, 10,000 frequencies, both inputs.

Goal (issue 2): at most 10 ms on one core.  Baseline, measured in the same
run: a plain loop that builds D(s) and calls numpy.linalg.solve per frequency.
Prints JSON.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, np  # noqa: E402

import hisride  # noqa: E402
from hisride.vehicle import dynamic_stiffness, road_forcing  # noqa: E402


def main():
    car = hisride.typical()
    freqs = np.linspace(0.0, 20.0, 10_000)
    s_all = 2j * np.pi * freqs

    def baseline():
        out = np.empty((freqs.size, 4, 2), complex)
        for k, s in enumerate(s_all):
            out[k] = np.linalg.solve(dynamic_stiffness(car, [s])[0], road_forcing(car, [s])[0])
        return out

    t_fast = median_time(lambda: hisride.frf(car, freqs), repeat=40)
    t_base = median_time(baseline, repeat=3, warmup=1)
    assert np.allclose(baseline(), hisride.frf(car, freqs), rtol=1e-9, atol=1e-12)
    print(json.dumps({
        "benchmark": "exact_frf_his_10k",
        "n_freq": freqs.size,
        "hisride_ms": 1e3 * t_fast,
        "goal_ms": 10.0,
        "baseline_per_frequency_solve_ms": 1e3 * t_base,
        "speedup_vs_baseline": t_base / t_fast,
    }, indent=2))


if __name__ == "__main__":
    main()
