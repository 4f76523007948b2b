"""The "Nonlinear elements" section of the half-car report.

Only for a car with nonlinear elements (orifice valves, precharged
accumulators, stroke-dependent chambers): the equivalent-linear RMS table at
the report's speeds and road (:func:`hisride.nonlinear.equivalent_rms_table`)
beside the linear one, and the validity map (:func:`hisride.nonlinear.validity_map`)
over ISO 8608 classes and speeds (:data:`CAMPAIGN`).  A linear car gets no
section.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .plots import save

__all__ = ["NonlinearSection", "nonlinear_files", "nonlinear_section", "CAMPAIGN"]

#: The validity map's campaign in the report: classes x speeds, seeds x
#: duration [s] per cell (about 45 s of computing at 50x real time per model).
CAMPAIGN = {"classes": "ABCDE", "speeds": (10.0, 20.0, 30.0), "seeds": (1, 2),
            "duration": 20.0}


def has_nonlinear(v) -> bool:
    """True if ``v`` (a half-car) has a nonlinear element."""
    from .nonlinear.model import linearised
    return getattr(v, "hydraulics", None) is not None and linearised(v) is not v


def nonlinear_files(v) -> tuple:
    """The figure files :func:`nonlinear_section` writes for ``v``."""
    return ("validity_map.png",) if has_nonlinear(v) else ()


@dataclass
class NonlinearSection:
    """``results`` (for results.json), ``figures`` [(path, caption)], :meth:`write`."""

    results: dict
    figures: list = field(default_factory=list)
    linear: dict = field(default_factory=dict)

    def findings(self) -> list:
        """Lines for the report's Findings (none for a linear car)."""
        if not self.results:
            return []
        rms = self.results["equivalent_linear"]["rms"]
        ratio = {s: per["bounce_acc_wk"] / self.linear[s]["bounce_acc_wk"] - 1
                 for s, per in rms.items()}
        change = ", ".join(f"{100 * r:+.1f} % at {s} m/s" for s, r in ratio.items())
        vm = self.results["validity_map"]
        cells = [c for c, v in vm["cells"].items() if "failed" not in v]
        held = {m: len(vm["within"][m]["bounce_acc_wk"]) for m in ("linear", "equivalent")}
        return [f"Nonlinear elements: every number above is the car linearised at rest; with "
                f"its orifices at their equivalent-linear resistances for this road the "
                f"weighted bounce acceleration changes by {change}. On ISO 8608 roads the "
                f"linear model holds weighted bounce acceleration within "
                f"{100 * vm['tolerance']:g} % of the nonlinear simulation in {held['linear']} "
                f"of {len(cells)} cells of the validity map, the equivalent-linear one in "
                f"{held['equivalent']}."]

    def write(self, doc) -> None:
        if not self.results:
            return
        doc.h(2, "Nonlinear elements: where the linear answers hold")
        doc.p("Every table above is the car linearised at rest (orifices at R_0, the gas law "
              "and the chambers at the static point). Equivalent-linear: each orifice at "
              "R_eq = R_0 + sqrt(8/pi) K sigma_Q, sigma_Q its RMS flow on this road and speed "
              "(the fixed point of the statistical linearisation).")
        eq = self.results["equivalent_linear"]
        rows = []
        for s, per in eq["rms"].items():
            for k, val in per.items():
                lin = self.linear[s][k]
                rows.append((s, k, f"{lin:.5g}", f"{val:.5g}", f"{100 * (val / lin - 1):+.1f} %"))
        doc.table(["V [m/s]", "signal", "RMS linear", "RMS equivalent-linear", "change"], rows)
        vm = self.results["validity_map"]
        doc.p(f"Validity map: {len(vm['seeds'])} seeded records of {vm['duration_s']:g} s per "
              "cell; error = mean over seeds of RMS(model) / RMS(nonlinear) - 1 on the same "
              "road (results.json also holds the standard errors and the tables' quadrature "
              "values against the Monte-Carlo mean):")
        keys = list(vm["within"]["linear"])
        rows = []
        for cell, v in vm["cells"].items():
            if "failed" in v:
                rows.append([cell] + ["failed"] * len(keys))
                continue
            lin, eq = v["linear"], v["equivalent"]
            rows.append([cell] + [f"{100 * lin[k]:+.1f} % / {100 * eq[k]:+.1f} %" for k in keys])
        doc.table(["class@speed"] + [f"{k}: linear / equivalent-linear" for k in keys], rows)
        rows = []
        for model in ("linear", "equivalent"):
            for k, cells in vm["within"][model].items():
                rows.append(("linear" if model == "linear" else "equivalent-linear", k,
                             ", ".join(cells) or "none"))
        doc.p(f"Cells within {100 * vm['tolerance']:g} %:")
        doc.table(["model", "signal", "class@speed within tolerance"], rows)
        failed = {c: v["failed"] for c, v in vm["cells"].items() if "failed" in v}
        for c, why in failed.items():
            doc.p(f"Cell {c}: no result ({why}).")


def nonlinear_section(v, tmp: Path, road, speeds, band, progress=None,
                      campaign: dict | None = None) -> NonlinearSection:
    """Compute the section for the half-car ``v`` and write its figure into ``tmp``."""
    if not has_nonlinear(v):
        return NonlinearSection({})
    from .nonlinear import equivalent_rms_table, validity_map
    from .nonlinear.model import linearised
    from .ride import rms_table
    table, fixed = equivalent_rms_table({"his": v}, road, speeds, band)
    linear = rms_table({"his": linearised(v)}, road, speeds, band).values["his"]
    if progress:
        progress("nonlinear: equivalent-linear RMS")
    vmap = validity_map(v, band_hz=band, **(campaign or CAMPAIGN))
    fig, _ = vmap.plot()
    figures = [(save(fig, Path(tmp) / "validity_map.png"),
                "Validity map: RMS error of the linear and equivalent-linear models against "
                "nonlinear simulation, by ISO 8608 class and speed")]
    if progress:
        progress("nonlinear: validity map")
    results = {"equivalent_linear": {
        "rms": {f"{s:g}": table.values["his"][s] for s in speeds},
        "fixed_point": {f"{s:g}": fixed["his"][s].as_dict() for s in speeds}},
        "validity_map": vmap.as_dict(), "figures": [p.name for p, _ in figures]}
    return NonlinearSection(results, figures, {f"{s:g}": linear[s] for s in speeds})
