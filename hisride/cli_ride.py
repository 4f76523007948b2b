"""The ride commands of the ``hisride`` command line: ``rms`` (RMS ride
indices by quadrature or H2, half-cars and corner-form cars, or with
equivalent-linear orifice valves for half-cars) and
``weighting`` (ISO 2631-1 weighting magnitudes)."""

from __future__ import annotations

import dataclasses
import math

from .cli import _any_vehicle, _band, _check_finite, _dump, _fleet, _freqs, _speeds
from .errors import ModelError, ParameterError
from .params import Vehicle
from .summary import missing_equivalents, non_finite, with_missing

__all__ = ["add_ride_commands"]

_ROAD_FLAGS = {"c": "--road-c", "w": "--road-w", "sided": "--sided"}


def _road(args):
    from .road import Road
    given = [flag for key, flag in _ROAD_FLAGS.items()
             if getattr(args, f"road_{key}" if key != "sided" else "sided") is not None]
    if args.iso_class is not None:
        if given:
            raise ParameterError("--iso-class", args.iso_class,
                                 f"cannot be combined with {', '.join(given)} (an ISO 8608 "
                                 "class fixes c, w = 1 and a one-sided PSD); give one or the "
                                 "other")
        road = Road.iso8608(args.iso_class)
    else:
        kw = {"c": args.road_c, "w": args.road_w, "sided": args.sided}
        kw = {k: v for k, v in kw.items() if v is not None}
        try:
            road = Road(**kw)
        except ParameterError as err:   # "Road.c = ..." -> "--road-c = ..."
            key = err.field.rsplit(".", 1)[-1]
            raise ParameterError(_ROAD_FLAGS.get(key, err.field), err.value,
                                 err.allowed) from None
    # the coherence of the two tracks combines with either description of the road
    return dataclasses.replace(road, coherence=args.coherence)


def _rms_error(args, road, speed, path) -> str:
    """A one-line error for a non-finite RMS, naming the inputs that drove it."""
    where = f"vehicles.{path.split('.')[0]}.{speed:g}.{path.split('.', 1)[1]}"
    return (f"non-finite RMS in {where} at --speed {speed:g} with road c = {road.c:g}, "
            f"w = {road.w:g}, --band {args.band}: these inputs are out of the range the model "
            "can represent")


def _print_rms(data, band, method, road) -> None:
    print(f"RMS over {band[0]:g}-{band[1]:g} Hz by {method}; road c = {road.c:g}, "
          f"w = {road.w:g}, {road.sided}-sided")
    keys = list(next(iter(next(iter(data["vehicles"].values())).values())))
    print(f"{'vehicle':<22} {'V [m/s]':>7} " + " ".join(f"{k:>16}" for k in keys))
    for name, per in data["vehicles"].items():
        for sp, vals in per.items():
            print(f"{name:<22} {sp:>7} " + " ".join(f"{vals[k]:16.5g}" for k in keys))


def _car_rms(args, car, road, speeds, band) -> int:
    from .car.ride import car_rms_table
    if not math.isfinite(band[1]):
        raise ParameterError("--band", args.band, "must be finite for a corner-form car")
    fl = _fleet(car)
    if args.method == "h2":
        from .car.h2 import car_rms_h2_table
        vehicles = car_rms_h2_table(fl.cars, road, speeds, band)
    else:
        vehicles = car_rms_table(fl.cars, road, speeds, band, resonances=fl.resonances())
    data = {"band_hz": list(band), "method": args.method, "road": road.as_dict(),
            "vehicles": vehicles}
    _check_finite(data, "RMS")
    if args.json:
        _dump(dict(data, vehicles=with_missing(vehicles, fl.errors)))
        return 0
    _print_rms(data, band, args.method, road)
    return 0


def _cmd_rms(args) -> int:
    from .ride import rms_table
    band = _band(args.band)
    if args.method != "h2" and not math.isfinite(band[1]):
        raise ParameterError("--band", args.band, "must be finite for --method quadrature "
                             "(an infinite upper edge needs --method h2)")
    speeds = _speeds(args.speed)
    if len(set(speeds)) != len(speeds):
        raise ParameterError("--speed", ",".join(f"{s:g}" for s in speeds),
                             "must be distinct speeds [m/s]")
    road = _road(args)
    v = _any_vehicle(args)
    if not isinstance(v, Vehicle):
        if args.method == "equivalent-linear":
            raise ParameterError("--method", args.method, "is for half-cars (the nonlinear "
                                 "model of a corner-form car is not built yet); use "
                                 "quadrature or h2")
        return _car_rms(args, v, road, speeds, band)
    fl = _fleet(v)
    fixed = None
    if args.method == "equivalent-linear":
        from .nonlinear.equivalent import equivalent_rms_table
        table, fixed = equivalent_rms_table(fl.vehicles, road, speeds, band,
                                            resonances=fl.resonances())
    else:
        table = rms_table(fl.vehicles, road, speeds, band, method=args.method,
                          resonances=fl.resonances())
    data = table.as_dict()
    if fixed is not None:
        # the fixed point of every car with orifice valves (the others are their own)
        data["equivalent_linear"] = {name: {f"{s:g}": eq.as_dict() for s, eq in per.items()}
                                     for name, per in fixed.items()
                                     if any(eq.iterations for eq in per.values())}
    for s in speeds:
        per = {n: v[f"{s:g}"] for n, v in data["vehicles"].items()}
        bad = non_finite(per)
        if bad is not None:
            raise ModelError(_rms_error(args, road, s, bad))
    _check_finite(data, "RMS")
    if args.json:
        _dump(dict(data, vehicles=with_missing(data["vehicles"], missing_equivalents(fl))))
        return 0
    _print_rms(data, band, args.method, road)
    return 0


def _cmd_weighting(args) -> int:
    from .iso2631 import weighting_abs
    freqs = _freqs(args.freqs)
    mags = weighting_abs(args.name, freqs)
    data = {"freqs_hz": freqs.tolist(), "abs": mags.tolist()}
    _check_finite(data, f"weighting (--freqs {args.freqs})")
    if args.json:
        _dump(data)
    else:
        print(f"{'f [Hz]':>10} {'|' + args.name + '|':>10}")
        for f, m in zip(freqs, mags):
            print(f"{f:10.4g} {m:10.4f}")
    return 0



def add_ride_commands(sub, common, speed_help: str) -> None:
    """Register ``rms`` and ``weighting`` on the subparsers ``sub``."""
    sp = sub.add_parser("rms", help="RMS ride indices under a random road")
    common(sp)
    sp.add_argument("--speed", action="append", metavar="V",
                    help=f"speed [m/s], {speed_help}; repeat or comma-separate "
                         "(default 10 and 30)")
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH", help="band [Hz] (default 0,20)")
    sp.add_argument("--method", choices=["quadrature", "h2", "equivalent-linear"],
                    default="quadrature",
                    help="quadrature of the exact PSDs (default), H2 norms of the LTI model, "
                         "or quadrature with each orifice valve at its equivalent (statistical) "
                         "linearisation for this road and speed")
    add_road_arguments(sp)
    sp.set_defaults(func=_cmd_rms)

    sp = sub.add_parser("weighting", help="ISO 2631-1 frequency weighting magnitudes")
    sp.add_argument("name", choices=["Wk", "We", "Wd"])
    sp.add_argument("--freqs", required=True, metavar="F1,F2,..", help="frequencies [Hz]")
    sp.add_argument("--json", action="store_true", help="print JSON")
    sp.set_defaults(func=_cmd_weighting)


def add_road_arguments(sp) -> None:
    """The road flags (read back by :func:`_road`)."""
    # default=None: the road flags given explicitly are known (--iso-class refuses them)
    sp.add_argument("--road-c", type=float, default=None, metavar="C",
                    help="roughness coefficient of S = c kappa^-2w (default 50e-8)")
    sp.add_argument("--road-w", type=float, default=None, metavar="W",
                    help="waviness (default 1.25)")
    sp.add_argument("--sided", choices=["one", "two"], default=None,
                    help="read c as a one-sided (default) or two-sided PSD")
    sp.add_argument("--iso-class", choices=list("ABCDEFGH"),
                    help="ISO 8608 road class instead of --road-c/--road-w/--sided")
    sp.add_argument("--coherence", choices=["isotropic", "full", "none"], default="isotropic",
                    help="the two tracks: one isotropic surface (default), identical, or "
                         "independent")

