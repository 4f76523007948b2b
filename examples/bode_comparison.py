"""Exact impedance model vs rational LTI model: Bode overlay, pole map and
the accuracy against the order of the pipe model.

    python examples/bode_comparison.py [OUT_DIR]     (default: bode-comparison/)
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride.accuracy import accuracy  # noqa: E402
from hisride.plots import plot_bode_overlay, plot_pole_map, save  # noqa: E402
from hisride.vehicle import named_frf  # noqa: E402


def main(out="bode-comparison"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    car = hisride.typical()
    fleet = hisride.fleet(car)
    systems = {n: hisride.lti(v) for n, v in fleet.vehicles.items()}
    f = np.logspace(-1, np.log10(50.0), 400)
    exact = {n: named_frf(v, f) for n, v in fleet.vehicles.items()}
    pairs = [("xi_l", "y_wr"), ("xi_l", "theta"), ("xi_l", "bounce_acc"), ("xi_l", "deflection_left")]
    fig, _ = plot_bode_overlay(f, systems, exact, pairs)
    written = [save(fig, out / "bode_exact_vs_lti.png")]
    fig, _ = plot_pole_map(systems, {"his": fleet.modes})
    written.append(save(fig, out / "pole_map.png"))
    print("branches  states  max |error| 0-20 Hz  max phase error")
    for branches in (0, 1, 2, 3, 4):
        a = accuracy(car, (0, 20), n_freq=801, branches=branches)
        print(f"{branches:8d}  {a.n_states:6d}  {100 * a.max_mag:17.3f} %  {a.max_phase_deg:13.3f} deg")
    for path in written:
        print(path)
    return written


if __name__ == "__main__":
    main(*sys.argv[1:2])
