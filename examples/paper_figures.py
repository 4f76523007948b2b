"""Figures 2-4 of the seed paper for the canonical HIS car and its two
equivalent conventional cars.

    python examples/paper_figures.py [OUT_DIR]      (default: paper-figures/)

Figure 2: displacement FRFs for a left road input; Figures 3 and 4: response
PSDs (Wk/We-weighted accelerations, tyre force, deflection) at 10 and 30 m/s
on the paper's average road.  Runs headless.
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride.plots import plot_displacement_frf, plot_response_psd, save  # noqa: E402
from hisride.ride import response_psd  # noqa: E402
from hisride.road import Road  # noqa: E402


def main(out="paper-figures"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fleet = hisride.fleet(hisride.typical())          # HIS car + equivalent bounce/roll cars
    vehicles = fleet.vehicles

    freqs_hz = np.linspace(0.0, 20.0, 801)
    fig, _ = plot_displacement_frf(freqs_hz, {n: hisride.frf(v, freqs_hz) for n, v in vehicles.items()})
    written = [save(fig, out / "figure2_frf.png")]

    road = Road()                                     # c = 50e-8, w = 1.25, one-sided
    f = np.linspace(0.01, 20.0, 800)
    for number, speed in ((3, 10.0), (4, 30.0)):
        psds = {n: response_psd(v, road, speed, f) for n, v in vehicles.items()}
        fig, _ = plot_response_psd(f, psds, speed)
        written.append(save(fig, out / f"figure{number}_psd_{speed:g}ms.png"))
    for path in written:
        print(path)
    return written


if __name__ == "__main__":
    main(*sys.argv[1:2])
