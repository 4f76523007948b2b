"""Benchmark: building the HIS LTI model and its FRF at 10,000 frequencies.

Goals (issue 3): build <= 5 ms; FRF <= 20 ms.  Baseline, same run:
``control.frequency_response`` on the same system.  Prints JSON.
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, np  # noqa: E402

import control  # noqa: E402

import hisride  # noqa: E402
from hisride.statespace import freqresp  # noqa: E402


def main():
    car = hisride.typical()
    system = hisride.lti(car)
    omega = 2 * np.pi * np.linspace(0.0, 20.0, 10_000)
    t_build = median_time(lambda: hisride.lti(car), repeat=30)
    t_ours = median_time(lambda: freqresp(system, omega), repeat=20)
    t_control = median_time(lambda: control.frequency_response(system, omega), repeat=5, warmup=1)
    ref = np.moveaxis(control.frequency_response(system, omega, squeeze=False).complex, -1, 0)
    err = float(np.max(np.abs(freqresp(system, omega) - ref)) / np.max(np.abs(ref)))
    print(json.dumps({
        "benchmark": "lti_his",
        "n_states": system.nstates,
        "build_ms": 1e3 * t_build,
        "build_goal_ms": 5.0,
        "frf_10k_ms": 1e3 * t_ours,
        "frf_goal_ms": 20.0,
        "control_frequency_response_10k_ms": 1e3 * t_control,
        "speedup_vs_control": t_control / t_ours,
        "max_rel_difference": err,
    }, indent=2))


if __name__ == "__main__":
    main()
