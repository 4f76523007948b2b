"""The nonlinear commands of the ``hisride`` command line: ``simulate`` (a
time-domain ride record of a half-car by its nonlinear, linear or
equivalent-linear model, :func:`hisride.nonlinear.ride_record`)."""

from __future__ import annotations



from .errors import ParameterError

__all__ = ["add_nonlinear_commands"]


def _cmd_simulate(args) -> int:
    import numpy as np
    from .cli import _any_vehicle, _band, _check_finite, _dump, _speeds
    from .cli_handling import _figure_path
    from .cli_ride import _road
    from .nonlinear.record import ride_record
    from .params import Vehicle
    speeds = _speeds([args.speed])
    if len(speeds) != 1:
        raise ParameterError("--speed", args.speed, "must be one speed [m/s]")
    if not 0 < args.duration <= 3600:
        raise ParameterError("--duration", args.duration, "must be in (0, 3600] s")
    if args.seed < 0:
        raise ParameterError("--seed", args.seed, "must be an integer >= 0")
    path = None if args.out is None else _figure_path(args.out)
    road = _road(args)
    v = _any_vehicle(args)
    if not isinstance(v, Vehicle):
        raise ParameterError("--vehicle", args.vehicle, "must be a half-car (the nonlinear "
                             "model of a corner-form car is not built yet)")
    band = _band(args.band)
    progress = not args.quiet and args.duration >= 10
    kw = dict(fs=args.fs, event=args.event, band_hz=band, smooth=args.smooth)
    rec = ride_record(v, road, speeds[0], args.duration, np.random.default_rng(args.seed),
                      model=args.model, progress=progress, **kw)
    data = rec.as_dict()
    _check_finite(data, "simulation")
    if path is not None:
        import matplotlib
        matplotlib.use("Agg")
        from .plots import save
        other = None
        if args.model != "linear":
            # the linear model on the same road, for comparison
            other = ride_record(v, road, speeds[0], args.duration,
                                np.random.default_rng(args.seed), model="linear", **kw)
        save(rec.plot(other)[0], path)
    if args.json:
        _dump(data)
        return 0
    print(f"{rec.model} model, {rec.duration:g} s at {rec.speed:g} m/s "
          f"({rec.realtime_factor:.1f}x real time); RMS over {band[0]:g}-{band[1]:g} Hz:")
    for k, val in data["rms"].items():
        print(f"  {k:<22} {val:12.5g}")
    print("peaks:")
    for k, val in data["peak"].items():
        print(f"  {k:<22} {val:12.5g}")
    if path is not None:
        print(f"figure: {path}")
    return 0


def add_nonlinear_commands(sub, common, speed_help: str) -> None:
    """Register ``simulate`` on the subparsers ``sub``."""
    from .cli_ride import add_road_arguments
    sp = sub.add_parser("simulate", help="a time-domain ride record on a seeded random road "
                                         "(nonlinear, linear or equivalent-linear model)")
    common(sp)
    sp.add_argument("--speed", default="20", metavar="V",
                    help=f"speed [m/s], {speed_help} (default 20)")
    sp.add_argument("--duration", type=float, default=60.0, metavar="S",
                    help="record length [s] (default 60; 2 s of road are played first)")
    sp.add_argument("--seed", type=int, default=1, help="seed of the road (default 1)")
    sp.add_argument("--model", choices=["nonlinear", "linear", "equivalent-linear"],
                    default="nonlinear", help="the model (default nonlinear)")
    sp.add_argument("--event", default=None, metavar="KIND:HEIGHT[:LENGTH[:TRACKS]]",
                    help="a bump or pothole 0.5 s into the record, e.g. bump:0.05, "
                         "pothole:0.03:0.4:left")
    sp.add_argument("--smooth", action="store_true", help="no random road (the event alone)")
    sp.add_argument("--fs", type=float, default=1000.0, metavar="HZ",
                    help="output rate [Hz] (default 1000)")
    sp.add_argument("--band", default="0,20", metavar="LOW,HIGH",
                    help="road content and RMS band [Hz] (default 0,20)")
    sp.add_argument("--out", default=None, metavar="FIGURE.png",
                    help="also write the figure (time traces and PSDs, against the linear "
                         "model on the same road)")
    sp.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    add_road_arguments(sp)
    sp.set_defaults(func=_cmd_simulate)



