"""What an interconnected suspension buys on four wheels: the roll-plane HIS
car against its conventional equivalents (springs and dampers matched to its
bounce mode, and the realistic one with anti-roll bars matched to its roll
frequency).

    python examples/full_car.py [OUT_DIR]     (default: full-car/)

Prints the stiffness table (bars that give the roll stiffness also resist
warp; the HIS does not), the roll mode of each car (the HIS damps it) and the
ride table at 20 m/s (by quadrature of the exact model and by H2 with the
exact axle delay), and writes the stiffness bars, the mode shapes and the
wheelbase-filtering figure.
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride.car.h2 import car_rms_h2  # noqa: E402
from hisride.car.ride import car_rms_quadrature, filtering_speeds, rms_against_speed  # noqa: E402
from hisride.plots import (plot_mode_shapes, plot_stiffness_bars,  # noqa: E402
                           plot_wheelbase_filtering, save)


def main(out="full-car"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fleet = hisride.car_fleet(hisride.preset("full_car_roll_his"))
    cars = {n: c for n, c in fleet.cars.items() if n in ("his", "equivalent_bounce",
                                                          "equivalent_realistic")}
    tables = {n: hisride.stiffness(c) for n, c in cars.items()}
    print(f"{'car':<22} " + " ".join(f"{k:>12}" for k in tables["his"]))
    for n, t in tables.items():
        print(f"{n:<22} " + " ".join(f"{v:12.0f}" for v in t.values()))
    modes = {"his": fleet.modes, **{n: e.modes for n, e in fleet.equivalents.items()
                                    if n in cars}}
    for n, m in modes.items():
        print(f"{n}: roll {m.roll.f_hz:.2f} Hz, zeta {m.roll.zeta:.3f}; "
              f"pitch {m.pitch.f_hz:.2f} Hz, zeta {m.pitch.zeta:.3f}")
    road = hisride.Road()
    for n, c in cars.items():
        rms = car_rms_quadrature(c, road, 20.0)
        h2 = car_rms_h2(c, road, 20.0)          # LTI model, the rear road wheelbase/V later
        worst = max(abs(h2[k] / rms[k] - 1) for k in rms)
        print(f"{n} at 20 m/s: Wk heave {rms['bounce_acc_wk']:.3f} m/s^2, We roll "
              f"{rms['roll_acc_we']:.3f} rad/s^2, driver {rms['point_acc_wk_driver']:.3f} m/s^2 "
              f"(H2 within {100 * worst:.2f} %)")
    fig, _ = plot_stiffness_bars(tables)
    save(fig, out / "stiffness.png")
    fig, _ = plot_mode_shapes(cars["his"], modes["his"])
    save(fig, out / "mode_shapes.png")
    speeds = np.linspace(2.0, 40.0, 10)
    curves = rms_against_speed(cars, road, speeds, keys=["bounce_acc_wk", "pitch_acc_we"],
                               resonances={n: [x.f_hz for x in m] for n, m in modes.items()},
                               rtol=1e-3)
    fig, _ = plot_wheelbase_filtering(speeds, curves, filtering_speeds(cars["his"], modes["his"]))
    save(fig, out / "wheelbase_filtering.png")
    print(f"figures in {out}/")


if __name__ == "__main__":
    main(*sys.argv[1:2])
