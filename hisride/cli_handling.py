"""The handling commands of the ``hisride`` command line: ``handling`` (the
static table of :mod:`hisride.handling.static` for the car and its
equivalents) and ``tradeoff`` (:mod:`hisride.handling.tradeoff`)."""

from __future__ import annotations

__all__ = ["add_handling_commands"]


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


def add_handling_commands(sub, common) -> None:
    """Register ``handling`` (and ``tradeoff``) on the subparsers ``sub``."""
    sp = sub.add_parser("handling", help="roll gradient, axle roll stiffness and lateral load "
                                         "transfer of the car and its equivalents")
    common(sp)
    sp.set_defaults(func=_cmd_handling)
