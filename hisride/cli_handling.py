"""The handling commands of the ``hisride`` command line: ``handling`` (the
static table of :mod:`hisride.handling.static` for the car and its
equivalents) and ``tradeoff`` (:mod:`hisride.handling.tradeoff`)."""

from __future__ import annotations

from pathlib import Path

from .errors import ParameterError

__all__ = ["add_handling_commands"]

_PNG = b"\x89PNG\r\n\x1a\n"


def _figure_path(text: str) -> Path:
    """``--out``: a new .png file, or a PNG file to replace; anything else of
    the user's is refused, never overwritten."""
    path = Path(text)
    if path.suffix.lower() != ".png":
        raise ParameterError("--out", text, "must name a .png file")
    if path.exists() or path.is_symlink():
        if not path.is_file() or path.is_symlink():
            raise ParameterError("--out", text, "exists and is not a regular file")
        with open(path, "rb") as fh:
            if fh.read(8) != _PNG:
                raise ParameterError("--out", text, "exists and is not a PNG image: "
                                                    "refusing to overwrite it")
    elif not path.parent.is_dir():
        raise ParameterError("--out", text, "is in a directory that does not exist")
    return path


def _handling_row(car) -> dict:
    from .handling import as_car, handling_table, understeer_gradient
    row = handling_table(car).as_dict()
    c = as_car(car)
    if c.has_pitch and all(x.cornering_stiffness is not None for x in c.corners):
        row["understeer_gradient_deg_per_g"] = understeer_gradient(c, 0.4)
    return row


def _cmd_handling(args) -> int:
    from .cli import _any_vehicle, _check_finite, _dump, _fleet_cars
    data = {name: _handling_row(car) for name, car in _fleet_cars(_any_vehicle(args)).items()}
    _check_finite(data, "handling")
    if args.json:
        _dump(data)
        return 0
    keys = list(data["car"])
    width = max(len(k) for k in keys)
    print(f"{'':<{width}} " + " ".join(f"{n:>22}" for n in data))
    for k in keys:
        print(f"{k:<{width}} " + " ".join(f"{row.get(k, float('nan')):22.6g}"
                                          for row in data.values()))
    return 0


def _cmd_tradeoff(args) -> int:
    from .cli import _any_vehicle, _check_finite, _dump, _speeds
    from .handling.tradeoff import tradeoff
    from .plots import save
    speeds = _speeds([args.speed])
    if len(speeds) != 1:
        raise ParameterError("--speed", args.speed, "must be one speed [m/s]")
    path = None if args.out is None else _figure_path(args.out)
    trade = tradeoff(_any_vehicle(args), speed=speeds[0])
    data = trade.as_dict()
    _check_finite(data, "trade-off")
    if path is not None:
        import matplotlib
        matplotlib.use("Agg")
        save(trade.plot()[0], path)
    if args.json:
        _dump(data)
        return 0
    from .report_handling import _tradeoff_text
    print(f"{'family':<13} {'design':<36} {'roll [deg/g]':>12} {'Wk [m/s^2]':>11} "
          f"{'tyre [N]':>9}  front")
    fronts = {f: {d.label for d in trade.pareto(f)} for f in ("his", "conventional")}
    for d in trade.designs:
        if d.error is not None:
            print(f"{d.family:<13} {d.label:<36} failed: {d.error}")
            continue
        print(f"{d.family:<13} {d.label:<36} {d.roll_gradient_deg_per_g:12.3f} "
              f"{d.bounce_acc_wk:11.4f} {d.tyre_force:9.1f}  "
              f"{'*' if d.label in fronts[d.family] else ''}")
    print(_tradeoff_text(trade))
    if path is not None:
        print(f"figure: {path}")
    return 0


def add_handling_commands(sub, common) -> None:
    """Register ``handling`` (and ``tradeoff``) on the subparsers ``sub``."""
    sp = sub.add_parser("handling", help="roll gradient, axle roll stiffness and lateral load "
                                         "transfer of the car and its equivalents")
    common(sp)
    sp.set_defaults(func=_cmd_handling)

    sp = sub.add_parser("tradeoff", help="the ride-handling trade-off: HIS and conventional "
                                         "design families on roll gradient against ride")
    common(sp)
    sp.add_argument("--speed", default="20", metavar="V", help="speed [m/s] (default 20)")
    sp.add_argument("--out", default=None, metavar="FIGURE.png",
                    help="also write the figure (a new file or one to replace)")
    sp.set_defaults(func=_cmd_tradeoff)
