"""The ``hisride`` command line: a thin layer over the library.

Every command takes ``--vehicle FILE.toml`` (default: the embedded canonical
car) and most take ``--json``.  Bad input prints one line to stderr and exits
with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import __version__
from .errors import HisrideError, ParameterError
from .hydraulics.rational import DEFAULT_BRANCHES
from .io import load_vehicle, typical
from .mechanics import DOFS
from .modes import fleet
from .vehicle import INPUTS, check_band, check_freqs_hz, frf

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error and exit status 2."""

    def error(self, message):  # noqa: D401 - argparse API
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def _floats(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ParameterError(name, text, "must be comma-separated numbers, e.g. 0.5,1,2") from None


def _vehicle(args):
    return load_vehicle(args.vehicle) if args.vehicle else typical()


def _dump(obj) -> None:
    print(json.dumps(obj, indent=2, allow_nan=False))  # strict JSON: no NaN or Infinity


def modal_table(fl) -> str:
    """The modal table of the three vehicles as text."""
    lines = [f"{'vehicle':<18} {'mode':<11} {'f_n [Hz]':>9} {'zeta [-]':>9}"]
    rows = [("his", fl.modes)] + [(n, getattr(fl, n).modes)
                                  for n in ("equivalent_bounce", "equivalent_roll")]
    for name, modes in rows:
        for m in modes:
            lines.append(f"{name:<18} {m.label:<11} {m.f_hz:9.4f} {m.zeta:9.4f}")
    for n in ("equivalent_bounce", "equivalent_roll"):
        eq = getattr(fl, n)
        lines.append(f"{n}: k_e = {eq.k:.1f} N/m, c_e = {eq.c:.1f} N s/m per side "
                     f"(eigenvalue residual {eq.residual:.1e})")
    return "\n".join(lines)


def _cmd_modes(args) -> int:
    fl = fleet(_vehicle(args), method=args.method)
    if args.json:
        _dump(fl.as_dict())
    else:
        print(modal_table(fl))
    return 0


def _cmd_frf(args) -> int:
    freqs = check_freqs_hz(_floats(args.freqs, "--freqs"), "--freqs")
    fl = fleet(_vehicle(args))
    vehicles = {}
    for name, veh in fl.vehicles.items():
        t = frf(veh, freqs, method=args.method)
        vehicles[name] = {inp: {dof: {"abs": np.abs(t[:, i, j]).tolist(),
                                      "phase_deg": np.degrees(np.angle(t[:, i, j])).tolist()}
                                for i, dof in enumerate(DOFS)}
                          for j, inp in enumerate(INPUTS)}
    if args.json:
        _dump({"freqs_hz": freqs.tolist(), "vehicles": vehicles})
        return 0
    for name, data in vehicles.items():
        for inp in INPUTS:
            print(f"{name}, {inp} road input: |T| (phase deg)")
            print(f"{'f [Hz]':>8} " + " ".join(f"{d:>20}" for d in DOFS))
            for k, f in enumerate(freqs):
                cells = [f"{data[inp][d]['abs'][k]:10.4g} ({data[inp][d]['phase_deg'][k]:6.1f})"
                         for d in DOFS]
                print(f"{f:8.3f} " + " ".join(f"{c:>20}" for c in cells))
            print()
    return 0


def _band(text: str, name: str = "--band") -> tuple[float, float]:
    vals = _floats(text, name)
    if len(vals) != 2 or not np.isfinite(vals[0]):
        raise ParameterError(name, text, "must be 'low,high' with 0 <= low < high [Hz], e.g. 0,20 "
                                         "(high may be inf for --method h2)")
    return check_band(vals, name)


def _cmd_check(args) -> int:
    from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, accuracy, mode_errors
    from .modes import lti_modes
    from .statespace import lti
    band = _band(args.band)
    fl = fleet(_vehicle(args))
    per, wide, n_states = {}, {}, {}
    for name, veh in fl.vehicles.items():
        sys = lti(veh, branches=args.branches)
        n_states[name] = sys.nstates
        per[name] = accuracy(veh, band, sys=sys)
        wide[name] = accuracy(veh, (band[0], max(50.0, band[1])), sys=sys)
    mag = max(a.max_mag for a in per.values())
    phase = max(a.max_phase_deg for a in per.values())
    ok = mag <= MAG_BOUND and phase <= PHASE_BOUND_DEG
    result = {
        "band_hz": list(band),
        "max_rel_err_mag": mag,
        "max_err_phase_deg": phase,
        "n_states": n_states,
        "modes_ss_vs_exact": mode_errors(lti_modes(fl.his, branches=args.branches), fl.modes),
        "bounds": {"mag": MAG_BOUND, "phase_deg": PHASE_BOUND_DEG},
        "within_bounds": ok,
        "vehicles": {n: {"max_rel_err_mag": a.max_mag, "max_err_phase_deg": a.max_phase_deg}
                     for n, a in per.items()},
        "up_to_50hz": {"band_hz": list(next(iter(wide.values())).band_hz),
                       "max_rel_err_mag": max(a.max_mag for a in wide.values()),
                       "max_err_phase_deg": max(a.max_phase_deg for a in wide.values())},
    }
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


def _road(args):
    from .road import Road
    if args.iso_class:
        return Road.iso8608(args.iso_class)
    return Road(c=args.road_c, w=args.road_w, sided=args.sided)


def _speeds(values) -> list[float]:
    from .road import check_speed
    return [check_speed(v, "--speed") for text in values or ["10", "30"]
            for v in _floats(text, "--speed")]


def _cmd_rms(args) -> int:
    from .ride import rms_table
    band = _band(args.band)
    speeds = _speeds(args.speed)
    road = _road(args)
    fl = fleet(_vehicle(args))
    table = rms_table(fl.vehicles, road, speeds, band, method=args.method,
                      resonances=fl.resonances())
    data = table.as_dict()
    if args.json:
        _dump(data)
        return 0
    print(f"RMS over {band[0]:g}-{band[1]:g} Hz by {args.method}; road c = {road.c:g}, "
          f"w = {road.w:g}, {road.sided}-sided")
    keys = list(next(iter(next(iter(data["vehicles"].values())).values())))
    print(f"{'vehicle':<18} {'V [m/s]':>7} " + " ".join(f"{k:>16}" for k in keys))
    for name, per in data["vehicles"].items():
        for sp, vals in per.items():
            print(f"{name:<18} {sp:>7} " + " ".join(f"{vals[k]:16.5g}" for k in keys))
    return 0


def _cmd_weighting(args) -> int:
    from .iso2631 import weighting_abs
    freqs = check_freqs_hz(_floats(args.freqs, "--freqs"), "--freqs")
    mags = weighting_abs(args.name, freqs)
    if args.json:
        _dump({"freqs_hz": freqs.tolist(), "abs": mags.tolist()})
    else:
        print(f"{'f [Hz]':>10} {'|' + args.name + '|':>10}")
        for f, m in zip(freqs, mags):
            print(f"{f:10.4g} {m:10.4f}")
    return 0


def _cmd_report(args) -> int:
    from .report import build_report
    speeds = _speeds([args.speeds])
    band = _band(args.band)
    if args.vehicle:
        from pathlib import Path
        vehicle = load_vehicle(args.vehicle)
        text = Path(args.vehicle).read_text(encoding="utf-8")
    else:
        vehicle, text = typical(), None
    rep = build_report(vehicle, args.out, speeds, band, quiet=args.quiet, vehicle_text=text)
    if not args.quiet:
        print(f"hisride report: wrote {len(rep.files)} files to {rep.out}/ in {rep.seconds:.1f} s",
              file=sys.stderr)
    for line in rep.results["reading"]:
        print(line)
    print(f"report: {rep.out / 'index.html'}")
    return 0


def _cmd_vehicle(args) -> int:
    from .io import save_vehicle
    from .summary import derived, derived_unit, parameter_rows
    if args.write:
        path = save_vehicle(typical(), args.write)
        print(f"wrote the canonical vehicle to {path}")
        return 0
    v = load_vehicle(args.show)
    rows = parameter_rows(v)
    width = max(len(k) for k, _, _ in rows)
    print(f"{args.show}: valid")
    for k, val, unit in rows:
        print(f"  {k:<{width}}  {val} {unit}".rstrip())
    print("derived quantities:")
    for k, val in derived(v).items():
        print(f"  {k:<{width}}  {val:.6g} {derived_unit(k)}".rstrip())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``hisride`` command."""
    p = _Parser(prog="hisride", description="Ride analysis of half-cars with hydraulically "
                                            "interconnected suspensions.")
    p.add_argument("--version", action="version", version=f"hisride {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def common(sp, json_flag=True):
        sp.add_argument("--vehicle", metavar="FILE.toml",
                        help="vehicle file (default: the embedded canonical car)")
        if json_flag:
            sp.add_argument("--json", action="store_true", help="print JSON instead of tables")

    sp = sub.add_parser("modes", help="modes of the HIS car and its two equivalent cars")
    common(sp)
    sp.add_argument("--method", choices=["exact", "ss"], default="exact",
                    help="exact roots of det D(s) (default) or poles of the LTI model")
    sp.set_defaults(func=_cmd_modes)

    sp = sub.add_parser("check", help="accuracy of the LTI models against the exact model")
    common(sp)
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--branches", type=int, default=DEFAULT_BRANCHES, metavar="N",
                    help=f"radial-mode branches per pipe (default {DEFAULT_BRANCHES})")
    sp.set_defaults(func=_cmd_check)

    sp = sub.add_parser("frf", help="displacement FRFs at chosen frequencies")
    common(sp)
    sp.add_argument("--freqs", required=True, metavar="F1,F2,..", help="frequencies [Hz]")
    sp.add_argument("--method", choices=["exact", "ss"], default="exact",
                    help="exact impedance model (default) or the LTI model")
    sp.set_defaults(func=_cmd_frf)

    sp = sub.add_parser("rms", help="RMS ride indices under a random road")
    common(sp)
    sp.add_argument("--speed", action="append", metavar="V",
                    help="speed [m/s]; repeat or comma-separate (default 10 and 30)")
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--method", choices=["quadrature", "h2"], default="quadrature",
                    help="quadrature of the exact PSDs (default) or H2 norms of the LTI model")
    sp.add_argument("--road-c", type=float, default=50e-8, metavar="C",
                    help="roughness coefficient of S = c kappa^-2w (default 50e-8)")
    sp.add_argument("--road-w", type=float, default=1.25, metavar="W", help="waviness (default 1.25)")
    sp.add_argument("--sided", choices=["one", "two"], default="one",
                    help="read c as a one-sided (default) or two-sided PSD")
    sp.add_argument("--iso-class", choices=list("ABCDEFGH"), help="ISO 8608 road class instead")
    sp.set_defaults(func=_cmd_rms)

    sp = sub.add_parser("weighting", help="ISO 2631-1 frequency weighting magnitudes")
    sp.add_argument("name", choices=["Wk", "We", "Wd"])
    sp.add_argument("--freqs", required=True, metavar="F1,F2,..", help="frequencies [Hz]")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=_cmd_weighting)

    sp = sub.add_parser("report", help="the whole study as a report directory")
    common(sp, json_flag=False)
    sp.add_argument("--speeds", default="10,30", metavar="V1,V2,..", help="speeds [m/s]")
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--out", default="hisride-report", metavar="DIR",
                    help="output directory (default hisride-report)")
    sp.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    sp.set_defaults(func=_cmd_report)

    sp = sub.add_parser("vehicle", help="write the canonical vehicle file, or check one")
    group = sp.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", metavar="FILE.toml", help="write the canonical car, commented")
    group.add_argument("--show", metavar="FILE.toml", help="validate and print a vehicle file")
    sp.set_defaults(func=_cmd_vehicle)
    return p


def main(argv=None) -> int:
    """Entry point of the ``hisride`` console script; returns the exit status."""
    import matplotlib
    matplotlib.use("Agg")  # the CLI only writes files; never open a window
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.func(args)
    except _UsageError as err:
        print(str(err), file=sys.stderr)
        return 2
    except (HisrideError, ValueError) as err:
        print(f"hisride: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"hisride: error: {err.strerror or err}: {err.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
