"""The ride/handling compromise: sweep the HIS accumulator gas volume and the
valve resistances, and compare with conventional cars of rising stiffness.

    python examples/design_sweep.py [OUT_DIR]     (default: design-sweep/)

Each design is scored by its static roll stiffness (handling: springs plus
the HIS's quasi-static K_his(0)) and by its ride comfort (Wk-weighted bounce
acceleration RMS at 20 m/s on the paper's road, 0-20 Hz, as a band-limited
H2 norm).  The plot shows every design, the Pareto front (no other design is
both stiffer in roll and more comfortable) and the conventional cars.
"""
import dataclasses
import itertools
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride.hydraulics.network import his_stiffness  # noqa: E402
from hisride.plots import _pyplot, save  # noqa: E402
from hisride.ride import ride_system, rms_h2  # noqa: E402
from hisride.road import Road  # noqa: E402

SPEED = 20.0
ROAD = Road()
GAS_VOLUMES = (0.3e-3, 0.5e-3, 0.8e-3, 1.2e-3, 2.0e-3)      # m^3
CYLINDER_VALVES = (0.5e8, 1.5e8, 4.0e8)                      # Rc, Pa s/m^3
ACCUMULATOR_VALVES = (0.4e8, 1.2e8, 3.0e8)                   # Ra, Pa s/m^3


def design(car, gas_volume, rc, ra):
    """The canonical car with every accumulator and valve replaced."""
    def element(e):
        if isinstance(e, hisride.Valve):
            return hisride.Valve(rc)
        if isinstance(e, hisride.Branch):
            return hisride.Branch(dataclasses.replace(e.accumulator, gas_volume=gas_volume),
                                  (hisride.Valve(ra),))
        return e
    return dataclasses.replace(car, hydraulics=car.hydraulics.map_elements(element))


def roll_stiffness(v):
    """Static roll stiffness [N m/rad]: springs plus the HIS."""
    b = v.body.half_spacing
    k = b ** 2 * (v.left.spring_stiffness + v.right.spring_stiffness)
    if v.hydraulics is not None:
        k += his_stiffness(v.hydraulics, b, [0.0])[0, 3, 3].real
    return k


def comfort(v):
    """Wk-weighted bounce acceleration RMS [m/s^2] at SPEED, 0-20 Hz (H2)."""
    return rms_h2(ride_system(v, ROAD, SPEED), (0.0, 20.0))["bounce_acc_wk"]


def evaluate(car, grid):
    return np.array([(roll_stiffness(d), comfort(d)) for d in (design(car, *g) for g in grid)])


def pareto(points):
    """Indices of the points no other point beats in both (higher k, lower a)."""
    keep = []
    for i, (k, a) in enumerate(points):
        if not np.any((points[:, 0] >= k) & (points[:, 1] <= a)
                      & ((points[:, 0] > k) | (points[:, 1] < a))):
            keep.append(i)
    return np.array(keep)


def main(out="design-sweep"):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    car = hisride.typical()
    grid = list(itertools.product(GAS_VOLUMES, CYLINDER_VALVES, ACCUMULATOR_VALVES))
    his = evaluate(car, grid)
    # conventional cars: stiffer springs, damper at 25 % of critical for the body bounce
    ks = np.linspace(12e3, 60e3, 9)
    conv = np.array([(roll_stiffness(c), comfort(c)) for c in
                     (car.conventional(k, 2 * 0.25 * np.sqrt(k * car.body.mass / 2)) for k in ks)])
    front = pareto(his)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.5), constrained_layout=True)
    ax.scatter(his[:, 0] / 1e3, his[:, 1], s=18, color="C3", alpha=0.5, label="HIS designs")
    order = front[np.argsort(his[front, 0])]
    ax.plot(his[order, 0] / 1e3, his[order, 1], "-o", color="C3", label="HIS Pareto front")
    ax.plot(conv[:, 0] / 1e3, conv[:, 1], "-s", color="C0", label="conventional, k = 12-60 kN/m")
    ax.set_xlabel("static roll stiffness [kN m/rad]")
    ax.set_ylabel(f"Wk-weighted bounce acceleration RMS at {SPEED:g} m/s [m/s^2]")
    ax.set_title("Ride/handling compromise: HIS designs vs conventional springs")
    ax.grid(True, alpha=0.3)
    ax.legend()
    path = save(fig, out / "design_sweep.png")
    best = order[-1]
    print(f"{len(grid)} HIS designs, {front.size} on the Pareto front; stiffest front design: "
          f"Vg = {grid[best][0]:.2g} m^3, Rc = {grid[best][1]:.2g}, Ra = {grid[best][2]:.2g} Pa s/m^3 "
          f"-> {his[best, 0]:.0f} N m/rad, {his[best, 1]:.3f} m/s^2")
    print(path)
    return his, conv, path


if __name__ == "__main__":
    main(*sys.argv[1:2])
