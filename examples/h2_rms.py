"""RMS ride indices as H2 norms, and the LTI model in your own python-control script.

    python examples/h2_rms.py

1. The RMS table of the study by band-limited H2 norms, beside the quadrature
   of the exact PSDs.
2. The same H2 computation by hand: road shaping filters, the vehicle's LTI
   model and an ISO 2631-1 weighting joined with control.interconnect, then
   one Lyapunov solve.
"""
import math

import control
import numpy as np

import hisride
from hisride.iso2631 import weighting_block
from hisride.ride import band_gramian, rms_table
from hisride.road import Road, road_block


def main():
    car = hisride.typical()
    fleet = hisride.fleet(car)
    road = Road()
    h2 = rms_table(fleet.vehicles, road, [10.0, 30.0], method="h2")
    quad = rms_table(fleet.vehicles, road, [10.0, 30.0], method="quadrature")
    print(f"{'vehicle':<18} {'V':>4} {'signal':<16} {'H2':>11} {'quadrature':>11} {'diff':>7}")
    for name in fleet.vehicles:
        for speed in (10.0, 30.0):
            for key in ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left"):
                a, b = h2.values[name][speed][key], quad.values[name][speed][key]
                print(f"{name:<18} {speed:4g} {key:<16} {a:11.5g} {b:11.5g} {100 * (a / b - 1):+6.2f}%")

    # --- by hand: your own interconnection -------------------------------
    vehicle = hisride.lti(car)                        # inputs xi_l, xi_r, xidot_l, xidot_r
    print("\nvehicle inputs:", vehicle.input_labels)
    print("lightest-damped poles [rad/s]:", np.round(sorted(control.poles(vehicle),
                                                            key=lambda p: -p.real)[:4], 3))
    road20 = road_block(road, car.body.track_width, 20.0)    # w_in, w_anti -> xi, xidot
    wk = weighting_block("Wk", "bounce_acc", "bounce_acc_wk")
    system = control.interconnect([road20, vehicle, wk], inplist=["w_in", "w_anti"],
                                  outlist=["bounce_acc_wk"], check_unused=False)
    p = band_gramian(np.asarray(system.A), np.asarray(system.B), (0.0, 20.0))
    c = np.asarray(system.C)
    rms = math.sqrt((c @ p @ c.T)[0, 0])
    print(f"Wk-weighted bounce acceleration at 20 m/s, 0-20 Hz: {rms:.4f} m/s^2 "
          f"({system.nstates} states)")
    return h2, quad, rms


if __name__ == "__main__":
    main()
