"""Where does the linear model stop being true?  The canonical car with orifice
valves, precharged accumulators and stroke-dependent chambers: its
equivalent-linear valves on a rough road, 20 s ride records of the nonlinear,
linear and equivalent-linear models over the same seeded road, a small
validity map, and the roll under a 0.3 g step of lateral acceleration.

    python examples/nonlinear.py [OUT_DIR]     (default: nonlinear/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride.nonlinear import (LateralStep, NonlinearModel, equivalent_linear,  # noqa: E402
                               example_car, linearised, ride_record, simulate, validity_map)
from hisride.plots import save  # noqa: E402

KEYS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left")


def main(out="nonlinear"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    car = example_car()                       # linearises to hisride.typical() exactly
    road, speed = hisride.Road.iso8608("C"), 20.0

    eq = equivalent_linear(car, road, speed)
    print(f"equivalent linearisation on class C at {speed:g} m/s: {eq.iterations} iterations")
    for path, r in eq.resistance.items():
        print(f"  {path:<44} sigma_Q {eq.sigma_q[path]:.3e} m^3/s, "
              f"R_eq / R_0 = {r / eq.laminar[path]:.2f}")

    records = {m: ride_record(car, road, speed, 20.0, np.random.default_rng(1), model=m)
               for m in ("nonlinear", "linear", "equivalent-linear")}
    print(f"{'model':<18} " + " ".join(f"{k:>16}" for k in KEYS) + "   x real time")
    for m, rec in records.items():
        rms = rec.rms()
        print(f"{m:<18} " + " ".join(f"{rms[k]:16.4g}" for k in KEYS)
              + f"   {rec.realtime_factor:8.0f}")
    save(records["nonlinear"].plot(records["linear"])[0], out / "record_vs_linear.png")

    # a small map (the report's: classes A-E x 10, 20, 30 m/s, 2 seeds x 20 s)
    vm = validity_map(car, classes="AE", speeds=(10.0, 30.0), seeds=(1,), duration=5.0)
    for model in ("linear", "equivalent"):
        print(f"{model} model within 5 % of the nonlinear one:")
        for k, cells in vm.within(model).items():
            print(f"  {k:<16} {', '.join(f'{c}@{s:g}' for c, s in cells) or 'nowhere'}")
    save(vm.plot()[0], out / "validity_map.png")

    ay = LateralStep(0.3 * 9.80665)
    for name, v in (("orifices", car), ("linear", linearised(car))):
        res = simulate(NonlinearModel(v, lateral=True), None, 4.0, lateral=ay)
        roll = np.degrees(res.outputs["theta"])
        print(f"0.3 g step, {name:<8}: peak roll {roll.max():.3f} deg, after 4 s {roll[-1]:.3f} deg")
    print(f"figures in {out}/")


if __name__ == "__main__":
    main(*sys.argv[1:2])
