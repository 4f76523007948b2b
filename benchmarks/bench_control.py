"""Benchmark: closed_loop_rms for 3 speeds (skyhook and the H2 design, both
methods) beside control.h2syn and control.lqr on the same generalised plant.

Goal (issue 9): closed_loop_rms for 3 speeds in at most 50 ms.  Prints JSON,
with the largest exact-vs-LTI relative gap of each law over every key and speed
(power relative to max(|P|, 1 W)).
"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import median_time  # noqa: E402

import control  # noqa: E402

import hisride  # noqa: E402
from hisride import controllers as hc  # noqa: E402


def main():
    car, road, speeds = hisride.typical(), hisride.Road(), (10.0, 20.0, 30.0)
    plant = hisride.lti(car, actuators=True)
    gp = hc.design_plant(car, road, 20.0, sys=plant)
    a, b1, b2, c1, c2, _, d12, d21, _ = gp.parts()
    t_h2syn = median_time(lambda: control.h2syn(gp.system, gp.n_y, gp.n_u), repeat=3, warmup=1)
    t_lqr = median_time(lambda: control.lqr(a, b2, c1.T @ c1, d12.T @ d12, c1.T @ d12),
                        repeat=3, warmup=1)
    design = hc.h2_design(car, road, 20.0, sys=plant, plant=gp, method="lqg")
    out = {"benchmark": "closed_loop_rms_3_speeds", "goal_ms": 50.0,
           "design_plant_states": gp.system.nstates, "h2syn_ms": 1e3 * t_h2syn,
           "lqr_ms": 1e3 * t_lqr}
    for name, k in (("skyhook", hc.skyhook(2000.0)), ("h2", design.controller)):
        for method in ("quadrature", "h2"):
            t = median_time(lambda: hc.closed_loop_rms(car, k, road, speeds, method=method,
                                                       sys=plant), repeat=3, warmup=1)
            out[f"closed_loop_rms_{name}_{method}_ms"] = 1e3 * t
        ex, lt = (hc.closed_loop_rms(car, k, road, speeds, method=m, sys=plant).values
                  for m in ("quadrature", "h2"))
        out[f"{name}_exact_vs_lti_max_rel"] = max(
            abs(lt[s][key] - ex[s][key]) / max(abs(ex[s][key]), 1.0 if key.startswith("power")
                                               else 1e-300)
            for s in speeds for key in ex[s])
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
