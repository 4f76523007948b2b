"""``hisride report``: the whole study of one vehicle as files.

Writes, into the output directory (atomically: everything goes into a
temporary sibling directory that replaces the target only when complete;
the target must be new, empty or a previous report, see the notes at
:data:`MARKER`):

* ``index.md`` and ``index.html`` (self-contained, figures embedded);
* figures: ``figure2_frf.png``, ``psd_<V>ms.png`` per speed (the paper's
  Figures 3 and 4), ``bode_exact_vs_lti.png``, ``pole_map.png``,
  ``rms_bars.png``;
* ``results.json`` (all of it as data, with the hisride version and the
  vehicle file's text) and ``rms.csv``;
* ``.hisride-report``: the marker naming the files above.

An equivalent car that cannot exist is stated in the findings and left out
of every table and figure; in ``results.json`` it is ``null`` with a sibling
``"<name>_error"`` and a line in ``"warnings"``.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, accuracy, mode_errors
from .errors import ModelError, ParameterError
from .io import vehicle_to_toml
from .modes import fleet
from .params import Vehicle
from .plots import (plot_bode_overlay, plot_displacement_frf, plot_pole_map, plot_response_psd,
                    plot_rms_bars, save)
from .ride import RMS_KEYS, response_psd, rms_table
from .road import Road, check_speed
from .statespace import lti
from .summary import (derived, derived_unit, missing_equivalents, non_finite, parameter_rows,
                      with_missing)
from .vehicle import check_band, frf, named_frf
from .publish import MARKER, _discard, _prepare_out, _publish, _write_marker

__all__ = ["build_report", "Report", "UNITS", "reading", "report_files", "MARKER"]

#: SI unit of each RMS signal.
UNITS = {"bounce_acc_wk": "m/s^2", "roll_acc_we": "rad/s^2", "tyre_force_left": "N",
         "tyre_force_right": "N", "deflection_left": "m", "deflection_right": "m",
         "bounce_acc": "m/s^2", "roll_acc": "rad/s^2"}
_INDEX_NAMES = {"bounce_acc_wk": "ride comfort, bounce (Wk-weighted bounce acceleration)",
                "roll_acc_we": "ride comfort, roll (We-weighted roll acceleration)",
                "tyre_force_left": "road holding (dynamic tyre force)",
                "deflection_left": "working space (suspension deflection)"}
_NAMES = {"his": "HIS", "equivalent_bounce": "equivalent bounce",
          "equivalent_roll": "equivalent roll"}


@dataclass
class _Doc:
    """Blocks rendered to both Markdown and HTML."""

    blocks: list = field(default_factory=list)

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def ul(self, items):
        self.blocks.append(("ul", list(items)))

    def table(self, header, rows):
        self.blocks.append(("table", list(header), [list(map(str, r)) for r in rows]))

    def img(self, path, caption):
        self.blocks.append(("img", path, caption))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "ul":
                out.append("\n".join(f"- {x}" for x in b[1]))
            elif b[0] == "table":
                out.append("| " + " | ".join(b[1]) + " |")
                out[-1] += "\n|" + "---|" * len(b[1])
                out[-1] += "".join("\n| " + " | ".join(r) + " |" for r in b[2])
            elif b[0] == "img":
                out.append(f"![{b[2]}]({b[1].name})\n\n*{b[2]}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        e = html.escape
        out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>",
               "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;"
               "line-height:1.4}table{border-collapse:collapse;margin:1em 0}"
               "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
               "th{background:#eee}img{max-width:100%}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{e(b[1])}</p>")
            elif b[0] == "ul":
                out.append("<ul>" + "".join(f"<li>{e(x)}</li>" for x in b[1]) + "</ul>")
            elif b[0] == "table":
                out.append("<table><tr>" + "".join(f"<th>{e(x)}</th>" for x in b[1]) + "</tr>"
                           + "".join("<tr>" + "".join(f"<td>{e(x)}</td>" for x in r) + "</tr>"
                                     for r in b[2]) + "</table>")
            elif b[0] == "img":
                data = base64.b64encode(b[1].read_bytes()).decode("ascii")
                out.append(f"<figure><img alt='{e(b[2])}' src='data:image/png;base64,{data}'>"
                           f"<figcaption>{e(b[2])}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


@dataclass(frozen=True)
class Report:
    """What :func:`build_report` wrote.

    Attributes
    ----------
    out : Path
        The report directory.
    files : tuple of str
        File names inside it.
    results : dict
        The content of ``results.json``.
    seconds : float
        Wall time [s].
    """

    out: Path
    files: tuple
    results: dict
    seconds: float


class _Progress:
    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.k = total, quiet, 0
        self.t0 = time.perf_counter()

    def __call__(self, text: str):
        self.k += 1
        if not self.quiet:
            print(f"hisride report: [{self.k}/{self.total}] {text} "
                  f"({time.perf_counter() - self.t0:.1f} s)", file=sys.stderr, flush=True)


def _pct(a: float, b: float) -> float:
    return 100.0 * (a / b - 1.0)


def reading(rms: dict, speeds, derived_q: dict, subject: str = "HIS car",
            sides=("left",), missing: dict | None = None) -> list[str]:
    """Plain-language findings computed from the RMS table (no fixed text).

    Parameters
    ----------
    rms : dict
        {vehicle: {speed: {signal: RMS}}} (quadrature); the equivalent cars
        that exist.
    speeds : sequence of float
    derived_q : dict
        :func:`hisride.summary.derived` of the HIS car.
    subject : str
        How to name the subject car ("HIS car", or "car" for a conventional one).
    sides : sequence of {"left", "right"}
        Sides whose tyre force and deflection are read (both for an
        asymmetric car).
    missing : dict, optional
        {equivalent name: reason} of the equivalent cars that cannot exist;
        each is stated, and the comparisons use only the cars in ``rms``.
    """
    lines = []
    names = {k: v for k, v in _INDEX_NAMES.items() if not k.endswith("_left")}
    for side in sides:
        names[f"tyre_force_{side}"] = f"road holding (dynamic tyre force, {side})"
        names[f"deflection_{side}"] = f"working space (suspension deflection, {side})"
    if "his_roll_stiffness" in derived_q:
        lines.append(
            f"The HIS adds {derived_q['his_roll_stiffness']:.0f} N m/rad of static roll stiffness "
            f"({derived_q.get('roll_stiffness_ratio_his_to_springs', float('nan')):.2f} times "
            f"that of the springs) but only {derived_q['his_bounce_stiffness']:.0f} N/m in bounce.")
    for name, why in (missing or {}).items():
        lines.append(f"No {_NAMES.get(name, name)} car exists for this {subject}: {why}. It is "
                     "left out of the comparisons, the tables and the figures.")
    for key, label in names.items():
        for s in speeds:
            vals = {n: rms[n][s][key] for n in rms}
            head = f"{label[0].upper() + label[1:]} at {s:g} m/s"
            others = [n for n in vals if n != "his"]
            if "his" not in vals or not others:
                only = ", ".join(f"{_NAMES.get(n, n)} {vals[n]:.4g} {UNITS[key]}" for n in vals)
                lines.append(f"{head}: {only}; no other car to compare with.")
                continue
            best = min(vals, key=vals.get)
            worst = max(vals, key=vals.get)
            rel = ", ".join(f"{_pct(vals['his'], vals[n]):+.1f} % vs {_NAMES.get(n, n)}"
                            for n in others)
            lines.append(f"{head}: best {_NAMES.get(best, best)}, worst {_NAMES.get(worst, worst)}; "
                         f"the {subject} is {rel}.")
    if "his" in rms:
        s0 = speeds[0]
        his = rms["his"][s0]
        parts, verdict = [], None
        if "equivalent_roll" in rms:
            stiff = rms["equivalent_roll"][s0]
            d_ride = _pct(his["bounce_acc_wk"], stiff["bounce_acc_wk"])
            d_tyre = _pct(his["tyre_force_left"], stiff["tyre_force_left"])
            parts.append(f"against the conventional car with the same roll mode (equivalent "
                         f"roll), the {subject} changes weighted bounce acceleration by "
                         f"{d_ride:+.1f} % and tyre force by {d_tyre:+.1f} % at {s0:g} m/s")
            verdict = ("buys its roll stiffness with a smaller ride penalty than a stiffer "
                       "conventional suspension" if d_ride < 0 else
                       "does not ride better than a conventional car of the same roll mode")
        if "equivalent_bounce" in rms:
            d_soft = _pct(his["bounce_acc_wk"], rms["equivalent_bounce"][s0]["bounce_acc_wk"])
            parts.append(f"against the soft car with the same bounce mode its weighted bounce "
                         f"acceleration differs by {d_soft:+.1f} %"
                         + ("" if verdict else f" at {s0:g} m/s"))
        if parts:
            text = "; ".join(parts) + "."
            text = text[0].upper() + text[1:]
            if verdict:
                text += f" On these numbers the {subject} {verdict}."
            lines.append(text)
    return lines


def report_files(speeds, vehicle=None) -> tuple:
    """The names of the files :func:`build_report` writes for ``speeds`` (besides
    :data:`MARKER`); with ``vehicle``, its handling figures too."""
    from .report_handling import handling_files
    from .report_nonlinear import nonlinear_files
    return tuple(sorted({"index.md", "index.html", "results.json", "rms.csv",
                         "figure2_frf.png", "bode_exact_vs_lti.png", "pole_map.png",
                         "rms_bars.png"} | {f"psd_{s:g}ms.png" for s in speeds}
                        | set(handling_files(vehicle) if vehicle is not None else ())
                        | set(nonlinear_files(vehicle) if vehicle is not None else ())))



def build_report(v: Vehicle, out="hisride-report", speeds=(10.0, 30.0), band_hz=(0.0, 20.0),
                 road: Road | None = None, quiet: bool = False,
                 vehicle_text: str | None = None) -> Report:
    """Run the study of ``v`` and write the report into ``out``.

    Parameters
    ----------
    v : Vehicle
        The HIS car (its equivalent conventional cars are derived; one that
        cannot exist is stated and left out).
    out : path-like
        Output directory: new, empty, or a previous hisride report (recognised
        by its :data:`MARKER`), which is replaced atomically when the new
        report is complete.  Anything else is refused.
    speeds : sequence of float
        Vehicle speeds [m/s].
    band_hz : (float, float)
        Band of the RMS values and PSD figures [Hz].
    road : Road, optional
        Default: the seed paper's average road (one-sided).
    quiet : bool
        No progress lines on stderr.
    vehicle_text : str, optional
        The vehicle file's text, stored in ``results.json`` (default: the
        TOML that :func:`hisride.save_vehicle` would write).

    Returns
    -------
    Report

    Raises
    ------
    ParameterError
        Bad speeds or band, or an ``out`` that is not a directory hisride
        may write (a non-empty directory that is not a previous report, or a
        report holding files hisride did not write).
    ModelError
        A result is not finite, or no LTI model meets the accuracy bound.
    """
    t0 = time.perf_counter()
    road = road or Road()
    speeds = tuple(check_speed(s) for s in speeds)
    if not speeds or len(set(speeds)) != len(speeds):
        raise ParameterError("speeds", speeds, "must be one or more distinct speeds [m/s]")
    band = check_band(band_hz, finite="for the report")
    planned = report_files(speeds, v)
    shown = Path(out)
    target, tmp = _prepare_out(out, planned)
    try:
        from .report_handling import handling_steps
        from .report_nonlinear import nonlinear_files
        # the handling section reports once (roll), twice (with yaw) or three times (and the
        # HIS trade-off)
        steps = 7 + handling_steps(v) + 2 * len(nonlinear_files(v))
        progress = _Progress(steps, quiet)
        fl = fleet(v)
        missing = missing_equivalents(fl)
        vehicles = fl.vehicles
        d = derived(v)
        progress("exact modes and equivalent cars")

        systems = {n: lti(veh, band_hz=band) for n, veh in vehicles.items()}
        ss_fl = fleet(v, method="ss", systems=systems)
        acc = {n: accuracy(veh, band, sys=systems[n]) for n, veh in vehicles.items()}
        progress("LTI models, poles and accuracy against the exact model")

        f2 = np.linspace(0.0, band[1], 801)
        fig, _ = plot_displacement_frf(f2, {n: frf(veh, f2) for n, veh in vehicles.items()})
        figures = [(save(fig, tmp / "figure2_frf.png"),
                    "Figure 2: displacement FRFs for a left road input (exact model)")]
        fb = np.logspace(-1, np.log10(max(50.0, band[1])), 400)
        fig, _ = plot_bode_overlay(fb, systems, {n: named_frf(veh, fb) for n, veh in vehicles.items()})
        figures.append((save(fig, tmp / "bode_exact_vs_lti.png"),
                        "Bode overlay: exact impedance model vs rational LTI model"))
        fig, _ = plot_pole_map(systems, {"his": fl.modes})
        figures.append((save(fig, tmp / "pole_map.png"), "Poles of the LTI models"))
        progress("Figure 2, Bode overlay and pole map")

        quad = rms_table(vehicles, road, speeds, band, method="quadrature",
                         resonances=fl.resonances())
        progress("RMS by adaptive quadrature of the exact PSDs")
        h2 = rms_table(vehicles, road, speeds, band, method="h2", systems=systems)
        progress("RMS as band-limited H2 norms of the LTI models")

        fp = np.linspace(max(band[0], band[1] / 2000), band[1], 800)
        for k, s in enumerate(speeds):
            psds = {n: response_psd(veh, road, s, fp) for n, veh in vehicles.items()}
            fig, _ = plot_response_psd(fp, psds, s)
            tag = {0: "Figure 3", 1: "Figure 4"}.get(k, "Response PSDs")
            figures.append((save(fig, tmp / f"psd_{s:g}ms.png"),
                            f"{tag}: response PSDs at {s:g} m/s (exact model)"))
        fig, _ = plot_rms_bars(quad.values, speeds)
        figures.append((save(fig, tmp / "rms_bars.png"),
                        "RMS of the four indices relative to the HIS car"))
        progress("Figures 3 and 4 (response PSDs) and the RMS bar chart")
        from .report_handling import handling_section
        handling = handling_section(fl.vehicles, tmp, road, progress=progress)
        figures += handling.figures
        from .report_nonlinear import nonlinear_section
        nonlinear = nonlinear_section(v, tmp, road, speeds, band, progress=progress)
        figures += nonlinear.figures

        filters = _filter_summary(road, v.body.track_width)
        lines = reading(quad.values, speeds, d, "HIS car" if v.is_his else "car",
                        ("left",) if v.is_symmetric else ("left", "right"), missing)
        lines += nonlinear.findings()
        warn = [f"no {n.replace('_', ' ')} car, left out of the report: {why}"
                for n, why in missing.items()]
        agree = method_agreement(quad, h2)
        warn += agreement_warnings(agree)
        results = {
            "hisride_version": __version__,
            "vehicle": v.name,
            "vehicle_toml": vehicle_text if vehicle_text is not None else vehicle_to_toml(v),
            "speeds_m_s": list(speeds),
            "band_hz": list(band),
            "road": road.as_dict(),
            "derived": d,
            "modes": {"exact": fl.as_dict(), "ss": ss_fl.as_dict()},
            "accuracy": {
                "bounds": {"mag": MAG_BOUND, "phase_deg": PHASE_BOUND_DEG},
                "vehicles": with_missing(
                    {n: {"n_states": a.n_states, "max_rel_err_mag": a.max_mag,
                         "max_err_phase_deg": a.max_phase_deg} for n, a in acc.items()},
                    missing),
                "modes_ss_vs_exact": mode_errors(ss_fl.modes, fl.modes),
            },
            "rms": {m: dict(t.as_dict(), vehicles=with_missing(t.as_dict()["vehicles"], missing))
                    for m, t in (("quadrature", quad), ("h2", h2))},
            "rms_agreement": agree,
            "road_filters": filters,
            "reading": lines,
            "warnings": warn,
            "handling": handling.results,
            **({"nonlinear": nonlinear.results} if nonlinear.results else {}),
            "figures": [p.name for p, _ in figures],
        }
        bad = non_finite(results)
        if bad is not None:
            raise ModelError(f"non-finite result in {bad} (results.json); nothing was written")
        _write_tables(tmp, quad, h2, speeds)
        (tmp / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False),
                                          encoding="utf-8")
        doc = _document(v, d, fl, ss_fl, acc, quad, h2, speeds, band, road, lines, figures,
                        filters, missing, handling, nonlinear)
        (tmp / "index.md").write_text(doc.markdown(), encoding="utf-8")
        (tmp / "index.html").write_text(doc.html(f"hisride report: {v.name}"), encoding="utf-8")
        progress("index.md, index.html, results.json, rms.csv")
        files = tuple(sorted(p.name for p in tmp.iterdir() if p.name != MARKER))
        _write_marker(tmp, files)   # exactly what is there
        _publish(tmp, target, os.fspath(shown))
    except BaseException:
        # Any failure, Ctrl-C or SIGTERM (raised by the CLI's handler): remove
        # the temporary directory, then let the exception go on.
        _discard(tmp, planned)
        raise
    return Report(shown, files, results, time.perf_counter() - t0)


#: Largest relative difference between H2 and quadrature RMS the report accepts
#: silently: the LTI model's 1 % FRF bound, squared into a mean square, plus
#: the road filters' fit.
H2_AGREEMENT = 0.02


def method_agreement(quad, h2) -> dict:
    """The worst relative difference |h2 / quadrature - 1| over every vehicle,
    speed and signal: {"max_rel_diff", "vehicle", "speed", "signal"}; tables
    are :class:`hisride.ride.RideRMS` or {vehicle: {speed: {signal: RMS}}}."""
    quad, h2 = (t if isinstance(t, dict) else t.values for t in (quad, h2))
    worst = {"max_rel_diff": 0.0, "vehicle": None, "speed": None, "signal": None}
    for name, per in quad.items():
        for speed, vals in per.items():
            for key, q in vals.items():
                diff = abs(h2[name][speed][key] / q - 1) if q > 0 else 0.0
                if diff > worst["max_rel_diff"]:
                    worst = {"max_rel_diff": diff, "vehicle": name, "speed": speed,
                             "signal": key}
    return worst


def agreement_warnings(agree: dict) -> list:
    """The report's warning when H2 and quadrature differ by more than
    :data:`H2_AGREEMENT` (none otherwise)."""
    if agree["max_rel_diff"] <= H2_AGREEMENT:
        return []
    speed = agree["speed"]
    speed = f"{speed:g}" if isinstance(speed, float) else speed
    return [f"H2 and quadrature RMS differ by {100 * agree['max_rel_diff']:.1f} % "
            f"({agree['signal']} of {agree['vehicle']} at {speed} m/s, "
            f"more than {100 * H2_AGREEMENT:g} %): trust the quadrature of the exact model"]


def _filter_summary(road: Road, track_width: float) -> dict:
    from .road import road_filters
    f_in, f_anti = road_filters(road, float(track_width))
    return {"band_cycles_per_m": list(f_in.band), "in_phase_max_error_db": f_in.max_error_db,
            "anti_phase_max_error_db": f_anti.max_error_db,
            "states": int(f_in.poles.size + f_anti.poles.size)}


def _write_tables(tmp: Path, quad, h2, speeds) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["vehicle", "speed_m_s", "signal", "unit", "rms_quadrature", "rms_h2",
                "change_vs_his_percent"])
    for n, per in quad.values.items():
        for s in speeds:
            for k in RMS_KEYS:
                q = per[s][k]
                w.writerow([n, f"{s:g}", k, UNITS[k], f"{q:.8g}", f"{h2.values[n][s][k]:.8g}",
                            f"{_pct(q, quad.values['his'][s][k]):.4f}" if "his" in quad.values
                            else ""])
    (tmp / "rms.csv").write_text(buf.getvalue(), encoding="utf-8")


def _document(v, d, fl, ss_fl, acc, quad, h2, speeds, band, road, lines, figures,
              fs, missing, handling=None, nonlinear=None) -> _Doc:
    doc = _Doc()
    present = [n for n in fl.vehicles if n != "his"]
    if present:
        compared = ("its two equivalent conventional cars" if not missing else
                    "its equivalent conventional car (" + ", ".join(_NAMES[n] for n in present)
                    + "; " + ", ".join(f"no {_NAMES[n]} car exists" for n in missing) + ")")
    else:
        compared = "no equivalent conventional car (neither can exist for this car)"
    doc.h(1, f"hisride report: {v.name}")
    doc.p(f"hisride {__version__}. Roll-plane half-car with a hydraulically interconnected "
          f"suspension compared with {compared}. Road: "
          f"S(kappa) = {road.c:g} kappa^-{2 * road.w:g} ({road.sided}-sided), speeds "
          f"{', '.join(f'{s:g}' for s in speeds)} m/s, band {band[0]:g}-{band[1]:g} Hz. SI units.")
    doc.h(2, "Findings")
    doc.ul(lines)
    doc.h(2, "Vehicle parameters")
    doc.table(["parameter", "value", "unit"], parameter_rows(v))
    doc.h(2, "Derived quantities")
    doc.table(["quantity", "value", "unit"],
              [(k, f"{val:.6g}", derived_unit(k)) for k, val in d.items()])
    doc.h(2, "Modes")
    rows = []
    ss_modes = ss_fl.all_modes
    for name, ex in fl.all_modes.items():
        ss = ss_modes.get(name)
        for a in ex:
            b = ss[a.label] if ss is not None else None
            rows.append((_NAMES.get(name, name), a.label, f"{a.f_hz:.4f}", f"{a.zeta:.4f}",
                         f"{b.f_hz:.4f}" if b else "-", f"{b.zeta:.4f}" if b else "-"))
    doc.table(["vehicle", "mode", "f_n exact [Hz]", "zeta exact", "f_n LTI [Hz]", "zeta LTI"], rows)
    for name, why in missing_equivalents(ss_fl).items():
        if name not in missing:
            doc.p(f"From the LTI poles no {_NAMES[name]} car exists ({why}): its LTI columns "
                  "are empty.")
    doc.h(2, "Equivalent conventional cars")
    if present:
        doc.table(["car", "k_e [N/m]", "c_e [N s/m]", "eigenvalue residual"],
                  [(_NAMES[n], f"{getattr(fl, n).k:.1f}", f"{getattr(fl, n).c:.1f}",
                    f"{getattr(fl, n).residual:.1e}") for n in present])
    for name, why in missing.items():
        doc.p(f"No {_NAMES[name]} car exists: {why}. It is left out of every table and figure "
              "of this report.")
    doc.h(2, "RMS ride indices")
    doc.p("Quadrature: adaptive Gauss-Kronrod integration of the exact response PSDs. H2: "
          "band-limited H2 norm of road filters + LTI model + ISO 2631-1 weightings; the road "
          f"shaping filters ({fs['states']} states) fit the in-phase and anti-phase road PSDs to "
          f"{fs['in_phase_max_error_db']:.3f} dB and {fs['anti_phase_max_error_db']:.3f} dB over "
          f"{fs['band_cycles_per_m'][0]:g}-{fs['band_cycles_per_m'][1]:g} cycles/m. Change: "
          "quadrature RMS against the HIS car at the same speed.")
    rows = []
    for s in speeds:
        for k in RMS_KEYS:
            for n in quad.values:
                q, hh = quad.values[n][s][k], h2.values[n][s][k]
                change = (f"{_pct(q, quad.values['his'][s][k]):+.1f} %" if "his" in quad.values
                          else "-")
                rows.append((f"{s:g}", k, UNITS[k], _NAMES.get(n, n), f"{q:.5g}", f"{hh:.5g}",
                             change))
    doc.table(["V [m/s]", "signal", "unit", "vehicle", "RMS quadrature", "RMS H2",
               "change vs HIS"], rows)
    doc.h(2, "Exact model vs LTI model")
    doc.table(["vehicle", "states", "max magnitude error", "max phase error [deg]", "within bounds"],
              [(_NAMES.get(n, n), a.n_states, f"{100 * a.max_mag:.3f} %", f"{a.max_phase_deg:.3f}",
                "yes" if a.within() else "NO") for n, a in acc.items()])
    if handling is not None:
        handling.write(doc)
    if nonlinear is not None:
        nonlinear.write(doc)
    doc.h(2, "Figures")
    for path, caption in figures:
        doc.img(path, caption)
    return doc
