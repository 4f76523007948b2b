"""``hisride report`` for a corner-form car (any corners): modes, equivalents,
the stiffness table, FRFs and mode shapes, as files.

Writes, into the output directory (atomically and never over a directory
that is not a previous hisride report: :mod:`hisride.publish`):

* ``index.md`` and ``index.html`` (self-contained, figures embedded);
* figures: ``frf_corners.png`` (displacement FRFs per input corner),
  ``stiffness.png`` (the static stiffness table as bars),
  ``dynamic_stiffness.png``, ``mode_shapes.png``, ``pole_map.png`` (the exact
  roots of every car), ``bode_exact_vs_lti.png`` (the self-sized LTI model
  against the exact one);
* the handling figures (:mod:`hisride.report_handling`): ``roll_frf.png``,
  ``roll_step.png``, and with two axles and tyres ``step_steer.png``,
  ``understeer_split.png``, ``tradeoff.png``;
* ``results.json`` (modes, equivalents, stiffness, ride, handling, the
  vehicle file's text);
* ``.hisride-report``: the marker.

"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from . import __version__
from .car.io import car_to_toml
from .car.model import check_car, frf
from .car.stiffness import STIFFNESS_UNITS, dynamic_stiffness_table, stiffness
from .errors import ModelError, ParameterError
from .modes.car_fleet import car_fleet
from .plots import (plot_bode_overlay, plot_corner_frf, plot_dynamic_stiffness,
                    plot_mode_shapes, plot_root_map, plot_stiffness_bars, save)
from .publish import MARKER, _discard, _prepare_out, _publish, _write_marker
from .report import Report, _Doc, _Progress, agreement_warnings, method_agreement
from .summary import non_finite, with_missing
from .vehicle import check_band

__all__ = ["build_car_report", "car_report_files", "RIDE_METHODS", "ride_summary"]

#: How the report computes ride (its first sentence of the ride results).
RIDE_METHODS = ("Ride is by adaptive quadrature of the exact model on the four-wheel road "
                "(wheelbase delay and lateral coherence) and by band-limited H2 of the LTI "
                "model with the exact axle delay (hisride.car.h2, modal route).")


def ride_summary(agree: dict | None, why: str | None = None) -> str:
    """:data:`RIDE_METHODS` and how far the two methods are apart (``agree``,
    :func:`hisride.report.method_agreement`), or, without an H2 table, why."""
    if agree is None:
        return ("Ride is by adaptive quadrature of the exact model on the four-wheel road "
                "(wheelbase delay and lateral coherence); the H2 route does not apply to "
                f"this car: {why}")
    if agree["vehicle"] is None:
        return RIDE_METHODS + " They agree exactly."
    return (RIDE_METHODS + f" They agree within {100 * agree['max_rel_diff']:.2f} % "
            f"(worst: {agree['signal']} of {agree['vehicle']} at {agree['speed']} m/s).")


def h2_table(cars: dict, road, speeds, band, quadrature: dict, systems=None):
    """The report's H2 ride table and its agreement with ``quadrature``:
    (table, :func:`hisride.report.method_agreement`, None), or (None, None, why)
    where the H2 route does not apply (e.g. wheels on more than two paths:
    quadrature is then the report's one method)."""
    from .car.h2 import car_rms_h2_table
    try:
        h2 = car_rms_h2_table(cars, road, speeds, band, systems=systems)
    except (ParameterError, ModelError) as err:
        return None, None, str(err)
    return h2, method_agreement(quadrature, h2), None


def car_report_files(speeds=(10.0, 30.0), car=None) -> tuple:
    """The names of the files :func:`build_car_report` writes (besides the
    marker); with ``car``, its handling figures too
    (:func:`hisride.report_handling.handling_files`)."""
    from .report_handling import handling_files
    return tuple(sorted({"index.md", "index.html", "results.json", "frf_corners.png",
                         "stiffness.png", "dynamic_stiffness.png", "mode_shapes.png",
                         "pole_map.png", "bode_exact_vs_lti.png", "wheelbase_filtering.png"}
                        | {f"psd_{v:g}ms.png" for v in speeds}
                        | set(handling_files(car) if car is not None else ())))


#: Speeds of the wheelbase-filtering figure [m/s].
FILTERING_SPEEDS = tuple(float(v) for v in np.linspace(2.0, 40.0, 12))


def build_car_report(car, out="hisride-report", band_hz=(0.0, 20.0), quiet: bool = False,
                     vehicle_text: str | None = None, speeds=(10.0, 30.0), road=None) -> Report:
    """Write the report of a corner-form car into ``out`` (module docstring).

    Parameters
    ----------
    car : Car
    out : path-like
        New, empty, or a previous hisride report (replaced atomically).
    band_hz : (float, float)
        Band of the FRF and dynamic-stiffness figures [Hz].
    quiet : bool
        No progress lines on stderr.
    vehicle_text : str, optional
        The vehicle file's text for ``results.json`` (default: the car's TOML).
    speeds : sequence of float
        Speeds of the ride table [m/s].
    road : Road, optional
        Default: the seed paper's average road.

    Returns
    -------
    Report
    """
    t0 = time.perf_counter()
    from .ride import check_road, check_speeds
    from .road import Road
    check_car(car)
    band = check_band(band_hz, finite="for the report")
    speeds = check_speeds(speeds)
    road = check_road(Road() if road is None else road)
    planned = car_report_files(speeds, car)
    shown = Path(out)
    target, tmp = _prepare_out(out, planned)
    try:
        from .report_handling import handling_steps
        progress = _Progress(7 + handling_steps(car), quiet)
        fl = car_fleet(car)
        cars = fl.cars
        subject = next(iter(cars))
        all_modes = fl.all_modes
        progress("exact modes and equivalent cars")
        # keyed as ``hisride stiffness --json``: the subject is "car"
        tables = {("car" if n == subject else n): stiffness(c) for n, c in cars.items()}
        f = np.linspace(0.0, band[1], 401)
        dyn = {n: dynamic_stiffness_table(c, f) for n, c in cars.items()}
        progress("stiffness tables")
        from .car.ride import car_rms_table
        resonances = fl.resonances()
        rms = car_rms_table(cars, road, speeds, band, resonances=resonances)
        progress("RMS by quadrature of the exact model on the four-wheel road")
        from .car.lti import car_lti, car_lti_order
        order = car_lti_order(car, band)
        sys_ = car_lti(car, order.branches or None, order.segments or None, band_hz=band)
        h2, agree, no_h2 = h2_table(cars, road, speeds, band, rms, {subject: sys_})
        progress("RMS by H2 with the exact axle delay")
        figures = []
        fig, _ = plot_corner_frf(f, {n: frf(c, f) for n, c in cars.items()}, car)
        figures.append((save(fig, tmp / "frf_corners.png"),
                        "Displacement FRFs per input corner (exact model)"))
        fig, _ = plot_stiffness_bars(tables)
        figures.append((save(fig, tmp / "stiffness.png"), "Static stiffness table"))
        fig, _ = plot_dynamic_stiffness(f, dyn)
        figures.append((save(fig, tmp / "dynamic_stiffness.png"),
                        "Dynamic stiffness |k(j omega)|"))
        fig, _ = plot_mode_shapes(car, fl.modes)
        figures.append((save(fig, tmp / "mode_shapes.png"), f"Mode shapes of the {subject} car"))
        fig, _ = plot_root_map(all_modes, band[1])
        figures.append((save(fig, tmp / "pole_map.png"), "Exact roots of every car"))
        fb = np.logspace(-1, np.log10(max(50.0, band[1])), 300)
        t_b = frf(car, fb)
        first = car.corner_names[0]
        pairs = [(f"xi_{first}", d) for d in (f"z_{first}",) + car.body_dofs]
        fig, _ = plot_bode_overlay(fb, {subject: sys_},
                                   {subject: {d: t_b[:, i] for i, d in enumerate(car.dofs)}},
                                   pairs, inputs=[f"xi_{c}" for c in car.corner_names])
        figures.append((save(fig, tmp / "bode_exact_vs_lti.png"),
                        f"Bode overlay: exact model vs the {sys_.nstates}-state LTI model "
                        f"({100 * order.max_mag:.2f} % over the band)"))
        progress("figures")
        from .car.ride import car_response_psd, filtering_speeds, rms_against_speed
        from .plots import plot_response_psd, plot_wheelbase_filtering
        marks = filtering_speeds(car, fl.modes)
        if car.has_pitch:
            # a figure's accuracy (each mean square to 0.1 %) keeps this step short
            curves = rms_against_speed(cars, road, FILTERING_SPEEDS, band,
                                       ["bounce_acc_wk", "pitch_acc_we"], resonances, rtol=1e-3)
            fig, _ = plot_wheelbase_filtering(FILTERING_SPEEDS, curves, marks)
            figures.append((save(fig, tmp / "wheelbase_filtering.png"),
                            "Wheelbase filtering: weighted heave and pitch RMS against speed "
                            "(dotted: where the front and rear inputs cancel at a body mode)"))
        fp = np.linspace(max(band[0], band[1] / 2000), band[1], 400)
        first = car.corner_names[0]
        panels = [("bounce_acc_wk", "weighted heave acc. (Wk) [(m/s^2)^2/Hz]"),
                  ("roll_acc_we" if car.has_roll else "bounce_acc",
                   "weighted roll acc. (We) [(rad/s^2)^2/Hz]" if car.has_roll else
                   "heave acc. [(m/s^2)^2/Hz]"),
                  ("pitch_acc_we" if car.has_pitch else "bounce_acc",
                   "weighted pitch acc. (We) [(rad/s^2)^2/Hz]" if car.has_pitch else
                   "heave acc. [(m/s^2)^2/Hz]"),
                  (f"tyre_force_{first}", f"dynamic tyre force, {first} [N^2/Hz]")]
        for v in speeds:
            psds = {n: car_response_psd(c, road, v, fp) for n, c in cars.items()}
            fig, _ = plot_response_psd(fp, psds, v, panels)
            figures.append((save(fig, tmp / f"psd_{v:g}ms.png"),
                            f"Response PSDs at {v:g} m/s (exact model, four-wheel road)"))
        progress("wheelbase filtering and response PSDs")
        from .report_handling import handling_section
        handling = handling_section(cars, tmp, road, progress=progress)
        figures += handling.figures
        results = {
            "hisride_version": __version__,
            "vehicle": car.name,
            "vehicle_toml": vehicle_text if vehicle_text is not None else car_to_toml(car),
            "dofs": list(car.dofs),
            "band_hz": list(band),
            "modes": fl.as_dict(),
            "stiffness": with_missing(tables, fl.errors),
            "stiffness_units": {k: STIFFNESS_UNITS[k] for k in tables["car"]},
            "ride": ride_summary(agree, no_h2),
            "wheelbase_filtering_speeds_m_s": marks,
            "speeds_m_s": list(speeds),
            "road": road.as_dict(),
            "rms": {"quadrature": {"band_hz": list(band),
                                   "vehicles": with_missing(rms, fl.errors)},
                    **({"h2": {"band_hz": list(band), "route": "modal",
                               "vehicles": with_missing(h2, fl.errors)}} if h2 else {})},
            "rms_agreement": agree,
            "warnings": [f"no {n.replace('_', ' ')} car, left out of the report: {why}"
                         for n, why in fl.errors.items()]
            + (agreement_warnings(agree) if agree else [f"no H2 ride table: {no_h2}"]),
            "figures": [p.name for p, _ in figures],
            "lti": {"n_states": sys_.nstates, "branches": order.branches,
                    "segments": order.segments, "max_rel_err_mag": order.max_mag,
                    "max_err_phase_deg": order.max_phase_deg},
            "handling": handling.results,
        }
        bad = non_finite(results)
        if bad is not None:
            raise ModelError(f"non-finite result in {bad} (results.json); nothing was written")
        (tmp / "results.json").write_text(json.dumps(results, indent=2, allow_nan=False),
                                          encoding="utf-8")
        doc = _document(car, fl, all_modes, tables, figures, rms, h2, agree, no_h2,
                        handling)
        (tmp / "index.md").write_text(doc.markdown(), encoding="utf-8")
        (tmp / "index.html").write_text(doc.html(f"hisride report: {car.name}"), encoding="utf-8")
        progress("index.md, index.html, results.json")
        files = tuple(sorted(p.name for p in tmp.iterdir() if p.name != MARKER))
        _write_marker(tmp, files)
        _publish(tmp, target, os.fspath(shown))
    except BaseException:
        _discard(tmp, planned)
        raise
    return Report(shown, files, results, time.perf_counter() - t0)


def _document(car, fl, all_modes, tables, figures, rms, h2, agree, no_h2,
              handling) -> _Doc:
    d = _Doc()
    d.h(1, f"hisride report: {car.name}")
    d.p(f"{len(car.corners)} corners ({', '.join(car.corner_names)}); DOFs "
        f"{', '.join(car.dofs)}; {'hydraulic circuits ' + ', '.join(n.name for n in car.hydraulics.circuits) if car.hydraulics else 'no hydraulics'}"
        f"{'; anti-roll bars ' + ', '.join('-'.join(b.corners) for b in car.anti_roll_bars) if car.anti_roll_bars else ''}.")
    d.p(ride_summary(agree, no_h2))
    d.h(2, "Modes (exact roots of det D(s))")
    labels = fl.modes.labels
    d.table(["mode"] + [f"{n} f_n [Hz] / zeta" for n in all_modes],
            [[lbl] + [(f"{m[lbl].f_hz:.3f} / {m[lbl].zeta:.3f}" if lbl in m.labels else "-")
                      for m in all_modes.values()] for lbl in labels])
    if fl.equivalents:
        d.ul([f"{n}: k_e = {e.k:.1f} N/m, c_e = {e.c:.1f} N s/m per corner"
              + "".join(f", anti-roll bar {'-'.join(b.corners)} {b.stiffness:.1f} N/m"
                        for b in e.bars) for n, e in fl.equivalents.items()])
    for n, why in fl.errors.items():
        d.p(f"No {n.replace('_', ' ')} car: {why}")
    d.h(2, "Stiffness")
    d.p("Static stiffness: a force (or moment) on one body coordinate, the road still, the "
        "wheels on their tyres and every other coordinate free to settle; warp: the road "
        "under one diagonal raised and under the other lowered, the generalised force per "
        "unit articulation.")
    keys = list(next(iter(tables.values())))
    d.table(["car"] + [f"{k} [{STIFFNESS_UNITS[k]}]" for k in keys],
            [[n] + [f"{t[k]:.6g}" for k in keys] for n, t in tables.items()])
    d.h(2, "Ride (RMS by quadrature of the exact model, four-wheel road)")
    keys = list(next(iter(next(iter(rms.values())).values())))
    d.table(["car", "V [m/s]"] + keys,
            [[n, sp] + [f"{vals[k]:.5g}" for k in keys] for n, per in rms.items()
             for sp, vals in per.items()])
    if h2:
        d.h(2, "Ride (RMS by band-limited H2 of the LTI model, exact axle delay)")
        d.table(["car", "V [m/s]"] + keys,
                [[n, sp] + [f"{vals[k]:.5g}" for k in keys] for n, per in h2.items()
                 for sp, vals in per.items()])
    handling.write(d)
    d.h(2, "Figures")
    for path, caption in figures:
        d.img(path, caption)
    return d
