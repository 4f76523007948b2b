"""Benchmark: the RMS table (8 signals x 3 vehicles x 2 speeds).

Goals (issue 4): by H2 <= 50 ms once the models exist (ride systems built),
by adaptive quadrature <= 200 ms; baseline, same run: a fixed-grid Simpson
integration of the exact PSDs at 200,001 points per vehicle and speed.
Prints JSON.
"""
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time, np  # noqa: E402

from scipy import integrate  # noqa: E402

import hisride  # noqa: E402
from hisride.ride import RMS_KEYS, response_psd, ride_system, rms_h2, rms_table  # noqa: E402
from hisride.road import Road  # noqa: E402


def main():
    fl = hisride.fleet(hisride.typical())
    road, speeds = Road(), (10.0, 30.0)
    res = fl.resonances()
    systems = {(n, s): ride_system(v, road, s) for n, v in fl.vehicles.items() for s in speeds}

    def h2():
        return {k: rms_h2(sysk, (0, 20)) for k, sysk in systems.items()}

    def quad():
        return rms_table(fl.vehicles, road, speeds, method="quadrature", resonances=res)

    f = np.linspace(0.0, 20.0, 200_001)

    def simpson():
        out = {}
        for n, v in fl.vehicles.items():
            for s in speeds:
                psd = response_psd(v, road, s, f[1:])
                out[(n, s)] = {k: math.sqrt(integrate.simpson(np.concatenate([[0.0], psd[k]]), x=f))
                               for k in RMS_KEYS}
        return out

    t_h2 = median_time(h2, repeat=10)
    t_quad = median_time(quad, repeat=5)
    t_simp = median_time(simpson, repeat=2, warmup=1)
    q, h, sp = quad(), h2(), simpson()
    err_h2 = max(abs(h[(n, s)][k] / q.values[n][s][k] - 1)
                 for n in fl.vehicles for s in speeds for k in RMS_KEYS)
    err_simp = max(abs(sp[(n, s)][k] / q.values[n][s][k] - 1)
                   for n in fl.vehicles for s in speeds for k in RMS_KEYS)
    print(json.dumps({
        "benchmark": "rms_table_3x2",
        "h2_ms": 1e3 * t_h2, "h2_goal_ms": 50.0,
        "quadrature_ms": 1e3 * t_quad, "quadrature_goal_ms": 200.0,
        "simpson_200001_ms": 1e3 * t_simp,
        "speedup_h2_vs_simpson": t_simp / t_h2,
        "speedup_quadrature_vs_simpson": t_simp / t_quad,
        "max_rel_diff_h2_vs_quadrature": err_h2,
        "max_rel_diff_simpson_vs_quadrature": err_simp,
    }, indent=2))


if __name__ == "__main__":
    main()
