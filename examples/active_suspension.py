"""Active and semi-active suspension of the canonical HIS half-car, evaluated honestly.

    python examples/active_suspension.py [out_dir]

Designs skyhook, groundhook, the H2 active suspension by control.h2syn and by
control.lqr + control.lqe, and the clipped-optimal semi-active law; prints the
ride table at 20 m/s on the paper's road (exact-model quadrature and LTI H2
for the linear laws, simulation for the clipped one), how far apart the
exact and LTI evaluations are on every key, and writes active_suspension.png
(weighted bounce PSD) to out_dir (default a temp dir).  The H2 design uses the
default hisride.controllers.H2Weights, whose quasi-static strut-travel weight
(low-pass at 0.05 Hz) makes the body follow the road's long waves; pass
H2Weights(travel_quasistatic=0) to see the old design fight them (exact
travel and force ~60 % above the LTI model's).
"""
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hisride  # noqa: E402
from hisride import controllers as hc  # noqa: E402

KEYS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left", "force_left",
        "power_left")


def main(out_dir=None):
    out = Path(out_dir or tempfile.mkdtemp(prefix="hisride-control-"))
    out.mkdir(parents=True, exist_ok=True)
    car, road, speed = hisride.typical(), hisride.Road(), 20.0
    plant = hisride.lti(car, actuators=True)
    gp = hc.design_plant(car, road, speed, sys=plant)
    t0 = time.perf_counter()
    h2 = hc.h2_design(car, road, speed, method="h2syn", sys=plant, plant=gp)
    t1 = time.perf_counter()
    lqg = hc.h2_design(car, road, speed, method="lqg", sys=plant, plant=gp)
    t2 = time.perf_counter()
    print(f"cost J: h2syn {h2.cost:.6f} ({t1 - t0:.2f} s), lqr+lqe {lqg.cost:.6f} "
          f"({t2 - t1:.2f} s), ratio {h2.cost / lqg.cost - 1:+.2e}; "
          f"closed loops stable: {h2.stable}, {lqg.stable}; controller states "
          f"{h2.controller.nstates}")
    laws = {"passive": hc.zero_controller(), "skyhook 2000": hc.skyhook(2000.0),
            "groundhook 1000": hc.groundhook(1000.0), "H2 (h2syn)": h2.controller,
            "LQG (lqr+lqe)": lqg.controller}
    rows = {}
    print(f"\n{'law':<16} {'method':<10} " + " ".join(f"{k:>15}" for k in KEYS))
    for name, k in laws.items():
        for method in ("quadrature", "h2"):
            v = hc.closed_loop_rms(car, k, road, [speed], method=method, sys=plant).values[speed]
            rows[(name, method)] = v
            print(f"{name:<16} {method:<10} " + " ".join(f"{v[key]:15.4g}" for key in KEYS))
    sim = hc.simulate_clipped(car, lqg, road, speed, 60.0, 1000.0, np.random.default_rng(1),
                              sys=plant)
    lin = hc.simulate_clipped(car, lqg, road, speed, 60.0, 1000.0, np.random.default_rng(1),
                              clip=False, sys=plant)
    for name, s in (("clipped LQG", sim), ("LQG (sim)", lin)):
        v = s.rms()
        print(f"{name:<16} {'simulated':<10} " + " ".join(f"{v[key]:15.4g}" for key in KEYS))
    print("\nexact vs LTI, largest relative difference over every key (power: relative "
          "to max(|P|, 1 W)):")
    for name in laws:
        ex, lt = rows[(name, "quadrature")], rows[(name, "h2")]
        worst = max((abs(lt[key] - ex[key]) / max(abs(ex[key]), 1.0 if key.startswith("power")
                                                   else 1e-300), key)
                    for key in ex if ex[key] != 0 or lt[key] != 0)
        print(f"  {name:<16} {worst[0]:.2%} ({worst[1]})")
    base = rows[("passive", "quadrature")]
    print("\nrelative to passive (exact model):")
    for name in laws:
        v = rows[(name, "quadrature")]
        print(f"  {name:<16} bounce Wk {v['bounce_acc_wk'] / base['bounce_acc_wk'] - 1:+.1%}, "
              f"roll We {v['roll_acc_we'] / base['roll_acc_we'] - 1:+.1%}, "
              f"force {v['force_left']:.0f} N")
    v = sim.rms()
    print(f"  {'clipped (sim)':<16} bounce Wk {v['bounce_acc_wk'] / base['bounce_acc_wk'] - 1:+.1%}, "
          f"roll We {v['roll_acc_we'] / base['roll_acc_we'] - 1:+.1%}, force {v['force_left']:.0f} N")

    fig, ax = plt.subplots(figsize=(7, 4))
    from scipy import signal
    for name, s in (("clipped LQG (sim)", sim), ("LQG (sim)", lin)):
        fw, p = signal.welch(s.outputs["bounce_acc_wk"], fs=s.fs, nperseg=8192)
        ax.semilogy(fw, p, label=name)
    ax.set_xlim(0, 20)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("Wk bounce acc. PSD [(m/s^2)^2/Hz]")
    ax.legend()
    fig.tight_layout()
    path = out / "active_suspension.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"\nwrote {path}")
    return rows


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
