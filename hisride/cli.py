"""The ``hisride`` command line: a thin layer over the library.

Every command but ``weighting`` and ``vehicle`` takes ``--vehicle FILE.toml``
(a half-car file or a corner-form file; default: the embedded canonical car)
and most take ``--json``.  The contract of :func:`main`:

* bad input, an unusable model or a non-finite result: one line on stderr
  (``hisride: error: ...``, naming the flag, the value and what is allowed),
  nothing on stdout, exit status 2;
* warnings (python, numpy, python-control, hisride): one line each,
  ``hisride: warning: ...``; an equivalent car that cannot exist is such a
  warning, and the command reports the cars that do exist;
* Ctrl-C: ``hisride: interrupted``, status 130; SIGTERM: ``hisride:
  terminated``, status 143 (``report`` removes its temporary directory);
* an unexpected exception: ``hisride: internal error: ...``, status 2.

Every number is checked finite before it is printed (stdout is buffered and
written only when the command has succeeded).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import sys
import warnings

import numpy as np

from . import __version__
from .errors import HisrideError, ModelError, ParameterError
from .io import typical
from .params import Vehicle
from .mechanics import DOFS
from .statespace import MAX_BRANCHES
from .modes import Fleet, fleet
from .summary import EQUIVALENTS, missing_equivalents, non_finite, with_missing
from .vehicle import INPUTS, check_band, check_freqs_hz, frf

__all__ = ["main", "build_parser", "FREQ_RANGE", "BAND_RANGE", "MAX_BRANCHES"]

#: Frequencies ``--freqs`` accepts besides 0 [Hz]: beyond them the exact
#: model's determinants leave floating-point range (1e-300 or 1e12 Hz).
FREQ_RANGE = (1e-6, 1e6)
#: Band edges ``--band`` accepts besides 0 (and an infinite upper edge for
#: ``rms --method h2``) [Hz]: ride lies well inside; a band of 1e-100 Hz or
#: 1e300 Hz has no meaning and no quadrature.
BAND_RANGE = (1e-3, 1e3)
#: Exit statuses.
EXIT_ERROR, EXIT_INTERRUPTED, EXIT_TERMINATED = 2, 130, 143

_IGNORED_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, FutureWarning,
                     ImportWarning, ResourceWarning)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise _UsageError(f"{self.prog}: error: {message}")


class _UsageError(Exception):
    pass


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that ``finally`` blocks run."""


def _one_line(text) -> str:
    return " ".join(str(text).split())


def _floats(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ParameterError(name, text, "must be comma-separated numbers, e.g. 0.5,1,2") from None


def _freqs(text: str, name: str = "--freqs"):
    freqs = check_freqs_hz(_floats(text, name), name)
    lo, hi = FREQ_RANGE
    for f in freqs:
        if f != 0 and not lo <= f <= hi:
            raise ParameterError(name, float(f), f"each frequency must be 0 or "
                                 f"{lo:g} <= f <= {hi:g} [Hz]")
    return freqs


def _any_vehicle(args):
    """The --vehicle file in either form: a half-car Vehicle or a corner-form Car."""
    # An explicit --vehicle, even "", goes to the loader (which refuses "",
    # directories, FIFOs and devices); only an absent flag means the canonical car.
    from .car.io import load
    return typical() if args.vehicle is None else load(args.vehicle)


def _check_finite(obj, what: str = "result") -> None:
    """The CLI's last line of defence: no NaN or infinity is ever printed."""
    path = non_finite(obj)
    if path is not None:
        raise ModelError(f"non-finite {what} in {path}")


def _dump(obj) -> None:
    _check_finite(obj)
    print(json.dumps(obj, indent=2, allow_nan=False))  # strict JSON: no NaN or Infinity


def _warn(text: str) -> None:
    warnings.warn(_CliWarning(text), stacklevel=2)


class _CliWarning(UserWarning):
    """A warning of the command line itself (e.g. a car left out)."""


def _missing(fl) -> dict:
    """{name: reason} of the equivalents a Fleet or a CarFleet lacks."""
    return missing_equivalents(fl) if isinstance(fl, Fleet) else dict(fl.errors)


def _warn_missing(fl) -> None:
    for name, why in _missing(fl).items():
        _warn(f"no {name.replace('_', ' ')} car, left out of the results: {why}")


def modal_table(fl) -> str:
    """The modal table of the vehicles of a fleet as text (missing cars named)."""
    lines = [f"{'vehicle':<18} {'mode':<11} {'f_n [Hz]':>9} {'zeta [-]':>9}"]
    for name, modes in fl.all_modes.items():
        for m in modes:
            lines.append(f"{name:<18} {m.label:<11} {m.f_hz:9.4f} {m.zeta:9.4f}")
    for n in EQUIVALENTS:
        eq = getattr(fl, n)
        if eq is not None:
            lines.append(f"{n}: k_e = {eq.k:.1f} N/m, c_e = {eq.c:.1f} N s/m per side "
                         f"(eigenvalue residual {eq.residual:.1e})")
    for n, why in missing_equivalents(fl).items():
        lines.append(f"{n}: none ({why})")
    return "\n".join(lines)


def _fleet(v, **kw):
    """The fleet of ``v`` (a Fleet for a half-car, a CarFleet for a corner-form
    car), each missing equivalent warned in one line."""
    if isinstance(v, Vehicle):
        fl = fleet(v, **kw)
    else:
        from .modes.car_fleet import car_fleet
        fl = car_fleet(v, **kw)
    _warn_missing(fl)
    return fl


def _car_modes(args, car) -> int:
    fl = _fleet(car, method=args.method)
    data = fl.as_dict()
    _check_finite(data, "mode")
    if args.json:
        _dump(data)
        return 0
    print(f"{'vehicle':<22} {'mode':<12} {'f_n [Hz]':>9} {'zeta [-]':>9}")
    for name, modes in fl.all_modes.items():
        for m in modes:
            print(f"{name:<22} {m.label:<12} {m.f_hz:9.4f} {m.zeta:9.4f}")
    for n, e in fl.equivalents.items():
        bars = "".join(f", bar {'-'.join(b.corners)} {b.stiffness:.1f} N/m" for b in e.bars)
        print(f"{n}: k_e = {e.k:.1f} N/m, c_e = {e.c:.1f} N s/m per corner{bars}")
    return 0


def _cmd_modes(args) -> int:
    v = _any_vehicle(args)
    if not isinstance(v, Vehicle):
        return _car_modes(args, v)
    fl = _fleet(v, method=args.method)
    data = fl.as_dict()
    _check_finite(data, "mode")
    if args.json:
        _dump(data)
    else:
        print(modal_table(fl))
    return 0


def _frf_table(t, dofs, inputs) -> dict:
    return {inp: {dof: {"abs": np.abs(t[:, i, j]).tolist(),
                        "phase_deg": np.degrees(np.angle(t[:, i, j])).tolist()}
                  for i, dof in enumerate(dofs)}
            for j, inp in enumerate(inputs)}


def _cmd_frf(args) -> int:
    freqs = _freqs(args.freqs)
    v = _any_vehicle(args)
    fl = _fleet(v)
    missing = _missing(fl)
    if isinstance(v, Vehicle):
        dofs, inputs = DOFS, INPUTS
        vehicles = {name: _frf_table(frf(veh, freqs, method=args.method), DOFS, INPUTS)
                    for name, veh in fl.vehicles.items()}
    else:
        from .car.lti import car_lti, lti_frf
        from .car.model import frf as car_frf
        dofs, inputs = v.dofs, v.corner_names

        def one(c):
            return car_frf(c, freqs) if args.method == "exact" else \
                lti_frf(c, car_lti(c), freqs)
        vehicles = {name: _frf_table(one(c), dofs, inputs) for name, c in fl.cars.items()}
    data = {"freqs_hz": freqs.tolist(), "vehicles": vehicles}
    _check_finite(data, f"FRF (--freqs {args.freqs})")
    if args.json:
        _dump(dict(data, vehicles=with_missing(vehicles, missing)))
        return 0
    for name, per in vehicles.items():
        for inp in inputs:
            print(f"{name}, {inp} road input: |T| (phase deg)")
            print(f"{'f [Hz]':>8} " + " ".join(f"{d:>20}" for d in dofs))
            for k, f in enumerate(freqs):
                cells = [f"{per[inp][d]['abs'][k]:10.4g} ({per[inp][d]['phase_deg'][k]:6.1f})"
                         for d in dofs]
                print(f"{f:8.3f} " + " ".join(f"{c:>20}" for c in cells))
            print()
    return 0


def _band(text: str, name: str = "--band") -> tuple[float, float]:
    lo, hi = BAND_RANGE
    allowed = (f"must be 'low,high' with 0 <= low < high <= {hi:g} [Hz], each edge 0 or "
               f">= {lo:g}, e.g. 0,20 (high may be inf for rms --method h2)")
    vals = _floats(text, name)
    if len(vals) != 2 or not all(v == 0 or lo <= v <= hi or v == math.inf for v in vals) \
            or vals[0] == math.inf or not vals[0] < vals[1]:
        raise ParameterError(name, text, allowed)
    return check_band(vals, name)


def _branches(text: str) -> int:
    """argparse type of ``--branches``: an integer 0..MAX_BRANCHES."""
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or not 0 <= n <= MAX_BRANCHES:
        raise argparse.ArgumentTypeError(
            f"--branches = {text!r}: must be an integer 0 <= N <= {MAX_BRANCHES} "
            "(radial-mode branches per pipe; omit it to let hisride choose the order)")
    return n


def _car_check(args, car, band) -> int:
    from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, mode_errors
    from .car.lti import car_accuracy, car_lti, car_lti_order
    from .hydraulics.rational import DEFAULT_SEGMENTS
    from .modes import exact_modes, lti_modes
    if args.branches is None:
        acc = car_lti_order(car, band)
    else:
        acc = car_accuracy(car, args.branches, DEFAULT_SEGMENTS, band)
    sys_ = car_lti(car, acc.branches or None, acc.segments or None, band_hz=band)
    ok = acc.within()
    key = "his" if car.is_his else "car"
    result = {
        "band_hz": list(band),
        "max_rel_err_mag": acc.max_mag,
        "max_err_phase_deg": acc.max_phase_deg,
        "n_states": {key: sys_.nstates},
        "order": {"branches": acc.branches, "segments": acc.segments},
        "modes_ss_vs_exact": mode_errors(lti_modes(car, sys_), exact_modes(car)),
        "bounds": {"mag": MAG_BOUND, "phase_deg": PHASE_BOUND_DEG},
        "within_bounds": ok,
    }
    _check_finite(result, "accuracy")
    if args.json:
        _dump(result)
    else:
        print(f"LTI vs exact over {band[0]:g}-{band[1]:g} Hz (bounds {100 * MAG_BOUND:g} %, "
              f"{PHASE_BOUND_DEG:g} deg): {sys_.nstates} states ({acc.branches} branches, "
              f"{acc.segments} segments per pipe), mag {100 * acc.max_mag:.4f} %, phase "
              f"{acc.max_phase_deg:.4f} deg")
        for lbl, e in result["modes_ss_vs_exact"].items():
            print(f"  mode {lbl:<12} f {100 * e['f_rel_err']:.4f} %  "
                  f"zeta {100 * e['zeta_rel_err']:.4f} %")
        print("within bounds" if ok else "OUT OF BOUNDS")
    return 0 if ok else 1


def _cmd_check(args) -> int:
    from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, accuracy, mode_errors
    from .modes import lti_modes
    from .statespace import lti
    band = _band(args.band)
    if not math.isfinite(band[1]):
        raise ParameterError("--band", args.band, "must be finite for check (the FRFs are "
                             "compared on a grid over the band)")
    v = _any_vehicle(args)
    if not isinstance(v, Vehicle):
        return _car_check(args, v, band)
    fl = _fleet(v)
    order = {} if args.branches is None else {"branches": args.branches}
    per, wide, n_states, systems = {}, {}, {}, {}
    with warnings.catch_warnings(record=True) as missed:
        warnings.simplefilter("always")
        for name, veh in fl.vehicles.items():
            systems[name] = lti(veh, band_hz=band, **order)
    for w in missed:   # pass them on to main(), which prints them
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    for name, veh in fl.vehicles.items():
        sys_ = systems[name]
        n_states[name] = sys_.nstates
        per[name] = accuracy(veh, band, sys=sys_)
        wide[name] = accuracy(veh, (band[0], max(50.0, band[1])), sys=sys_)
    mag = max(a.max_mag for a in per.values())
    phase = max(a.max_phase_deg for a in per.values())
    # An explicit order that misses the bound is announced by lti() as a
    # hisride warning: then the status is 1 whatever the band here says.
    missed_bound = any(_is_hisride(w) for w in missed)
    ok = mag <= MAG_BOUND and phase <= PHASE_BOUND_DEG and not missed_bound
    missing = missing_equivalents(fl)
    result = {
        "band_hz": list(band),
        "max_rel_err_mag": mag,
        "max_err_phase_deg": phase,
        "n_states": with_missing(n_states, missing),
        "modes_ss_vs_exact": mode_errors(lti_modes(fl.his, systems["his"],
                                                   branches=args.branches), fl.modes),
        "bounds": {"mag": MAG_BOUND, "phase_deg": PHASE_BOUND_DEG},
        "within_bounds": ok,
        "vehicles": with_missing({n: {"max_rel_err_mag": a.max_mag,
                                      "max_err_phase_deg": a.max_phase_deg}
                                  for n, a in per.items()}, missing),
        "up_to_50hz": {"band_hz": list(next(iter(wide.values())).band_hz),
                       "max_rel_err_mag": max(a.max_mag for a in wide.values()),
                       "max_err_phase_deg": max(a.max_phase_deg for a in wide.values())},
    }
    _check_finite(result, "accuracy")
    if args.json:
        _dump(result)
    else:
        print(f"LTI vs exact over {band[0]:g}-{band[1]:g} Hz (bounds {100 * MAG_BOUND:g} %, "
              f"{PHASE_BOUND_DEG:g} deg):")
        for n, a in per.items():
            print(f"  {n:<18} {n_states[n]:3d} states  mag {100 * a.max_mag:7.4f} %  "
                  f"phase {a.max_phase_deg:7.4f} deg")
        w = result["up_to_50hz"]
        print(f"  up to {w['band_hz'][1]:g} Hz: mag {100 * w['max_rel_err_mag']:.4f} %, "
              f"phase {w['max_err_phase_deg']:.4f} deg")
        for lbl, e in result["modes_ss_vs_exact"].items():
            print(f"  mode {lbl:<11} f {100 * e['f_rel_err']:.4f} %  zeta {100 * e['zeta_rel_err']:.4f} %")
        print("within bounds" if ok else "OUT OF BOUNDS")
    return 0 if ok else 1


def _speeds(values, flag: str = "--speed", default=("10", "30")) -> list[float]:
    from .road import check_speed   # the plausible range, road.SPEED_RANGE
    out = [check_speed(v, flag) for text in values or default for v in _floats(text, flag)]
    if not out:
        raise ParameterError(flag, ",".join(values), "must give at least one speed [m/s]")
    return out


def _cmd_report(args) -> int:
    from .report import build_report
    speeds = _speeds([args.speeds], "--speeds")
    if len(set(speeds)) != len(speeds):
        raise ParameterError("--speeds", args.speeds, "must be distinct speeds [m/s]")
    band = _band(args.band)
    if not math.isfinite(band[1]):
        raise ParameterError("--band", args.band, "must be finite for the report")
    if not args.out:
        raise ParameterError("--out", args.out, "must name a directory, e.g. hisride-report")
    if args.vehicle is not None:   # read once: the text stored is the car analysed
        from .car.io import from_toml
        from .io import read_vehicle_text
        text = read_vehicle_text(args.vehicle)
        vehicle = from_toml(text, args.vehicle)
    else:
        vehicle, text = typical(), None
    if not isinstance(vehicle, Vehicle):
        from .report_car import build_car_report
        rep = build_car_report(vehicle, args.out, band, quiet=args.quiet, vehicle_text=text,
                               speeds=speeds)
        for line in rep.results["warnings"]:
            _warn(line)
        print(rep.results["ride"])
        print(f"report: {rep.out / 'index.html'}")
        return 0
    rep = build_report(vehicle, args.out, speeds, band, quiet=args.quiet, vehicle_text=text)
    for line in rep.results.get("warnings", []):
        _warn(line)
    if not args.quiet:
        print(f"hisride report: wrote {len(rep.files)} files to {rep.out}/ in {rep.seconds:.1f} s",
              file=sys.stderr)
    for line in rep.results["reading"]:
        print(line)
    print(f"report: {rep.out / 'index.html'}")
    return 0


def _fleet_cars(v) -> dict:
    """{"car": v, <equivalent name>: its car, ...}: a conventional corner-form
    car has no equivalents, so its mode search is skipped."""
    if isinstance(v, Vehicle):
        return {"car": v, **{n: e.vehicle for n, e in _fleet(v).equivalents.items()}}
    cars = {"car": v}
    if v.is_his:
        cars.update({n: e.car for n, e in _fleet(v).equivalents.items()})
    return cars


def _cmd_stiffness(args) -> int:
    from .car.stiffness import STIFFNESS_UNITS, stiffness
    cars = _fleet_cars(_any_vehicle(args))
    data = {name: stiffness(car) for name, car in cars.items()}
    _check_finite(data, "stiffness")
    if args.json:
        _dump(data)
        return 0
    keys = list(data["car"])
    print(f"{'vehicle':<22} " + " ".join(f"{k + ' [' + STIFFNESS_UNITS[k] + ']':>20}"
                                         for k in keys))
    for name, row in data.items():
        print(f"{name:<22} " + " ".join(f"{row[k]:20.6g}" for k in keys))
    return 0


def _write_file(text: str, path: str):
    from .io import _write_text
    return _write_text(text.encode("utf-8"), path)


def _cmd_vehicle(args) -> int:
    from .car.io import PRESETS, preset_text
    from .summary import derived, derived_unit, parameter_rows
    if args.list_presets:
        for name, what in PRESETS.items():
            print(f"{name:<24} {what}")
        return 0
    if args.write is not None:
        if not args.write:
            raise ParameterError("--write", args.write, "must be a file name, e.g. my_car.toml")
        name = args.preset or "typical"
        if args.nonlinear and name != "typical":
            raise ParameterError("--nonlinear", name, "is for the half-car preset typical "
                                 "(the nonlinear model of a corner-form car is not built yet)")
        if name == "typical":
            from .io import save_vehicle
            v = typical()
            if args.nonlinear:
                from .nonlinear.model import example_car
                v, name = example_car(v), "typical (nonlinear elements)"
            path = save_vehicle(v, args.write)
        else:
            path = _write_file(preset_text(name), args.write)
        print(f"wrote the {name} vehicle to {path}")
        return 0
    if args.show is None:
        raise ParameterError("--preset", args.preset, "needs --write FILE.toml")
    from .car.io import load
    v = load(args.show)
    if not isinstance(v, Vehicle):
        print(f"{args.show}: valid (corner form: {len(v.corners)} corners, DOFs "
              f"{', '.join(v.dofs)})")
        for c in v.corners:
            print(f"  {c.name:<6} x = {c.x:g} m, y = {c.y:g} m, m_u = {c.unsprung_mass:g} kg, "
                  f"k_t = {c.tyre_stiffness:g} N/m, k_s = {c.spring_stiffness:g} N/m, "
                  f"c_s = {c.damper:g} N s/m")
        for b in v.anti_roll_bars:
            print(f"  anti-roll bar {'-'.join(b.corners)}: {b.stiffness:g} N/m")
        if v.hydraulics is not None:
            for net in v.hydraulics.circuits:
                print(f"  circuit {net.name}: ports {', '.join(net.ports)}; "
                      f"{len(net.edges)} edges, {len(net.taps)} accumulators")
        return 0
    rows = parameter_rows(v)
    d = derived(v)
    _check_finite(d, "derived quantity")
    width = max(len(k) for k, _, _ in rows)
    print(f"{args.show}: valid")
    for k, val, unit in rows:
        print(f"  {k:<{width}}  {val} {unit}".rstrip())
    print("derived quantities:")
    for k, val in d.items():
        print(f"  {k:<{width}}  {val:.6g} {derived_unit(k)}".rstrip())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hisride`` command."""
    p = _Parser(prog="hisride", description="Ride analysis of vehicles (half-cars and cars of "
                                            "any corners) with hydraulically interconnected "
                                            "suspensions.")
    p.add_argument("--version", action="version", version=f"hisride {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def common(sp, json_flag=True):
        sp.add_argument("--vehicle", metavar="FILE.toml",
                        help="vehicle file (default: the embedded canonical car)")
        if json_flag:
            sp.add_argument("--json", action="store_true", help="print JSON instead of tables")

    from .road import SPEED_RANGE
    speed_help = f"{SPEED_RANGE[0]:g} <= V <= {SPEED_RANGE[1]:g}"
    sp = sub.add_parser("modes", help="modes of the HIS car and its equivalent cars")
    common(sp)
    sp.add_argument("--method", choices=["exact", "ss"], default="exact",
                    help="exact roots of det D(s) (default) or poles of the LTI model")
    sp.set_defaults(func=_cmd_modes)

    sp = sub.add_parser("check", help="accuracy of the LTI models against the exact model")
    common(sp)
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--branches", type=_branches, default=None, metavar="N",
                    help=f"an explicit order: radial-mode branches per pipe, 0..{MAX_BRANCHES} "
                         "(default: the order hisride chooses to meet the bound)")
    sp.set_defaults(func=_cmd_check)

    sp = sub.add_parser("frf", help="displacement FRFs at chosen frequencies")
    common(sp)
    sp.add_argument("--freqs", required=True, metavar="F1,F2,..", help="frequencies [Hz]")
    sp.add_argument("--method", choices=["exact", "ss"], default="exact",
                    help="exact impedance model (default) or the LTI model")
    sp.set_defaults(func=_cmd_frf)

    from .cli_ride import add_ride_commands
    add_ride_commands(sub, common, speed_help)

    sp = sub.add_parser("report", help="the whole study as a report directory")
    common(sp, json_flag=False)
    sp.add_argument("--speeds", default="10,30", metavar="V1,V2,..",
                    help=f"speeds [m/s], {speed_help} (default 10,30)")
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--out", default="hisride-report", metavar="DIR",
                    help="output directory (default hisride-report): new, empty or a previous "
                         "hisride report, which is replaced atomically")
    sp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sp.set_defaults(func=_cmd_report)

    sp = sub.add_parser("stiffness", help="bounce / pitch / roll / warp stiffness of the car "
                                          "and its equivalents")
    common(sp)
    sp.set_defaults(func=_cmd_stiffness)

    from .cli_handling import add_handling_commands
    add_handling_commands(sub, common)
    from .cli_sweep import add_sweep_commands
    add_sweep_commands(sub, common)
    from .cli_nonlinear import add_nonlinear_commands
    add_nonlinear_commands(sub, common, speed_help)

    sp = sub.add_parser("vehicle", help="write a preset vehicle file, or check one")
    group = sp.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE.toml",
                       help="write a preset (default: the canonical car), commented")
    group.add_argument("--show", metavar="FILE.toml", help="validate and print a vehicle file")
    group.add_argument("--list-presets", action="store_true", help="list the presets")
    from .car.io import PRESETS
    sp.add_argument("--preset", choices=list(PRESETS), default=None,
                    help="the preset --write writes (default typical)")
    sp.add_argument("--nonlinear", action="store_true",
                    help="with --write: the half-car with orifice valves, precharged "
                         "accumulators and stroke-dependent chambers that linearises to it "
                         "(hisride.nonlinear.example_car)")
    sp.set_defaults(func=_cmd_vehicle)
    return p


# --- warnings and signals ----------------------------------------------------------

_NUMERIC = ("overflow", "invalid value", "divide by zero", "underflow")


def _origin(w) -> str:
    """Which package a recorded warning came from: 'hisride', 'control', 'numpy', ..."""
    mod = getattr(w.category, "__module__", "") or ""
    if mod.split(".")[0] == "hisride":
        return "hisride"
    path = os.path.normpath(w.filename or "")
    for pkg, name in (("hisride", "hisride"), ("control", "python-control"), ("scipy", "scipy"),
                      ("numpy", "numpy"), ("matplotlib", "matplotlib")):
        if f"{os.sep}{pkg}{os.sep}" in path:
            return name
    return ""


def _is_hisride(w) -> bool:
    return _origin(w) == "hisride" and not issubclass(w.category, _CliWarning)


def _is_numeric(w) -> bool:
    return issubclass(w.category, RuntimeWarning) and any(k in str(w.message) for k in _NUMERIC)


def _warning_line(w) -> str:
    msg = _one_line(w.message)
    origin = _origin(w)
    if issubclass(w.category, _CliWarning) or origin == "hisride":
        return msg
    where = f" ({os.path.basename(w.filename)}:{w.lineno})" if w.filename else ""
    return f"{origin + ': ' if origin else ''}{msg}{where}"


def _warning_lines(caught) -> list[str]:
    lines = []
    for w in caught:
        if issubclass(w.category, _IGNORED_WARNINGS):
            continue
        line = _warning_line(w)
        if line not in lines:
            lines.append(line)
    return lines


@contextlib.contextmanager
def _sigterm_raises():
    """While the command runs, SIGTERM raises :class:`_Terminated` (so that the
    report's cleanup runs); the previous handler is restored afterwards."""
    def handler(signum, frame):
        raise _Terminated()
    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError, AttributeError):   # not the main thread / no SIGTERM
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _error_line(err, caught) -> str:
    if isinstance(err, _UsageError):
        return _one_line(err)
    if isinstance(err, OSError) and not isinstance(err, HisrideError):
        text = f"{err.strerror or err}: {err.filename or ''}".rstrip(": ")
        return f"hisride: error: {_one_line(text)}"
    line = f"hisride: error: {_one_line(err)}"
    if isinstance(err, ArithmeticError):
        numeric = [w for w in caught if _is_numeric(w)]
        if numeric:   # the numeric warning that preceded the broken result
            line += f" ({_warning_line(numeric[0])})"
    return line


def main(argv=None) -> int:
    """Entry point of the ``hisride`` console script; returns the exit status."""
    try:
        return _main(argv)
    except KeyboardInterrupt:      # Ctrl-C, anywhere in a command: never swallowed
        print("hisride: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:            # SIGTERM, after the command's own cleanup ran
        print("hisride: terminated", file=sys.stderr)
        return EXIT_TERMINATED


def _main(argv) -> int:
    import matplotlib
    matplotlib.use("Agg")  # the CLI only writes files; never open a window
    out = io.StringIO()
    error = None
    with warnings.catch_warnings(record=True) as caught, _sigterm_raises():
        warnings.simplefilter("always")
        try:
            args = build_parser().parse_args(argv)
            with contextlib.redirect_stdout(out):
                code = args.func(args)
        except SystemExit as exc:   # argparse --help / --version (printed already)
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
        except (_UsageError, HisrideError, ValueError, ArithmeticError, OSError) as err:
            error = _error_line(err, caught)
        except Exception as err:  # noqa: BLE001 - the last resort: one line, never a traceback
            error = (f"hisride: internal error: {type(err).__name__}: {_one_line(err)} "
                     "(please report)")
    if error is not None:
        print(error, file=sys.stderr)
        return EXIT_ERROR
    for line in _warning_lines(caught):
        print(f"hisride: warning: {line}", file=sys.stderr)
    try:
        sys.stdout.write(out.getvalue())
        sys.stdout.flush()
    except BrokenPipeError:   # e.g. `hisride frf ... | head -1`: the reader has gone
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
