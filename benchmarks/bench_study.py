"""Benchmark: ``hisride report`` wall time and designs per second in the design sweep.

Report (issue 5 goal: <= 15 s): the full report of the canonical car in a
subprocess, beside the same interpreter running ``hisride modes`` (start-up,
imports and the exact modes: the floor any command pays), measured in the same
run.  Design sweep: designs scored per second by the band-limited H2 method
(as the example does) against the same scores by adaptive quadrature of the
exact PSDs.  Prints JSON.
"""
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "examples"))

from _common import median_time  # noqa: E402

import hisride  # noqa: E402
from hisride.ride import rms_quadrature  # noqa: E402


def wall(argv) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, capture_output=True)
    return time.perf_counter() - t0


def main():
    import design_sweep as ds
    cli = [sys.executable, "-c", "import sys; from hisride.cli import main; sys.exit(main())"]
    with tempfile.TemporaryDirectory() as tmp:
        t_report = min(wall(cli + ["report", "--quiet", "--out", f"{tmp}/r"]) for _ in range(2))
    t_modes = min(wall(cli + ["modes"]) for _ in range(3))

    car = hisride.typical()
    grid = [(vg, rc, ra) for vg in (0.5e-3, 0.8e-3, 1.2e-3) for rc in (0.8e8, 1.5e8)
            for ra in (0.6e8, 1.2e8)]
    designs = [ds.design(car, *g) for g in grid]
    t_h2 = median_time(lambda: [ds.comfort(d) for d in designs], repeat=3, warmup=1)
    t_quad = median_time(lambda: [rms_quadrature(d, ds.ROAD, ds.SPEED)["bounce_acc_wk"]
                                  for d in designs], repeat=3, warmup=1)
    print(json.dumps({
        "benchmark": "study",
        "report_wall_s": t_report,
        "report_goal_s": 15.0,
        "baseline_hisride_modes_wall_s": t_modes,
        "report_over_modes": t_report / t_modes,
        "design_sweep_designs_per_s_h2": len(designs) / t_h2,
        "baseline_designs_per_s_quadrature": len(designs) / t_quad,
        "speedup_h2_vs_quadrature": t_quad / t_h2,
    }, indent=2))


if __name__ == "__main__":
    main()
