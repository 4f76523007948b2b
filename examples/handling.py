"""Does the interconnected suspension buy handling?  The roll-plane HIS car
against the anti-roll-bar car of the same static roll stiffness and its
conventional equivalents: roll gradient, load-transfer split, roll under a
step of lateral acceleration, a step steer at 25 m/s, and how moving the
roll stiffness between the axles moves the understeer gradient.

    python examples/handling.py [OUT_DIR]     (default: handling/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import hisride  # noqa: E402
from hisride.handling import handling_table, roll_response, step_steer  # noqa: E402
from hisride.handling.yaw import split_study  # noqa: E402
from hisride.plots import save  # noqa: E402
from hisride.plots_handling import (plot_roll_responses, plot_split_study,  # noqa: E402
                                    plot_step_steer)


def main(out="handling"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    his = hisride.preset("full_car_roll_his")
    cars = {"his": his, "anti-roll bars": hisride.preset("full_car_conventional"),
            **{n: e.car for n, e in hisride.car_fleet(his).equivalents.items()}}
    print(f"{'car':<22} {'roll [deg/g]':>12} {'front share':>12} {'warp [N/m]':>11} "
          f"{'K [deg/g]':>10} {'yaw rise [s]':>12}")
    steer = {}
    for name, car in cars.items():
        t = handling_table(car)
        steer[name] = step_steer(car, 25.0, 0.4)
        print(f"{name:<22} {t.roll_gradient_deg_per_g:12.3f} "
              f"{t.front_load_transfer_share:12.3f} {t.warp_stiffness:11.0f} "
              f"{steer[name].understeer_deg_per_g:10.3f} {steer[name].yaw_rise_s:12.3f}")
    rolls = {n: (roll_response(c, "step"), roll_response(c, "ramp")) for n, c in cars.items()}
    save(plot_roll_responses(rolls)[0], out / "roll_step.png")
    save(plot_step_steer(steer)[0], out / "step_steer.png")
    bars = split_study(cars["anti-roll bars"])
    print("front bar share -> front load-transfer share, understeer gradient [deg/g]:")
    for s, x, k in zip(bars.bar_shares, bars.load_transfer_shares, bars.understeer_deg_per_g):
        print(f"  {s:4.2f} -> {x:.3f}, {k:.3f}")
    save(plot_split_study({"anti-roll bars": bars})[0], out / "understeer_split.png")
    print(f"figures in {out}/")


if __name__ == "__main__":
    main(*sys.argv[1:2])
