"""Corner-form vehicle files and the presets.

The corner form (every number SI; ISO 8855 axes: x forward, y left, z up)::

    name = "eom_full_car"
    [body]                      mass, roll_inertia, pitch_inertia
    [[corners]]                 name, x, y, unsprung_mass, tyre_stiffness,
                                tyre_damping, spring_stiffness, damper
    [[anti_roll_bars]]          corners = ["fl", "fr"], stiffness (N/m:
                                1/2 k (e_a - e_b)^2, e = strut extensions)
    [[body_points]]             name, x, y (m): points whose vertical
                                acceleration is a ride output (a seat)
    [hydraulics.fluid]          density, viscosity, bulk_modulus
    [hydraulics.cylinders.<corner>]   bore, rod, volume_lower, volume_upper
    [[hydraulics.circuits]]     name, and either a chain
                                    ports = ["fl.lower", "fr.upper"],
                                    elements = [...]          (as in a half-car file)
                                or a graph
                                    edges = [{between = ["fl.lower", "hub"],
                                              elements = [{type = "valve", ...}, ...]}, ...]
                                    taps = [{node = "hub", accumulator = {...},
                                             elements = [{type = "valve", ...}]}]

A file with ``[left]`` and ``[right]`` tables is a first-wave half-car file
(:mod:`hisride.io`); :func:`load` reads either form.  Errors name the dotted
path of the field, as for half-car files.
"""

from __future__ import annotations

import dataclasses
from importlib import resources

from ..errors import ParameterError
from ..io import (_array, _build, _check_depth, _element, _fmt, _inline, _join, _section, _table,
                  accumulator_inline, hydraulics_tables, parse_toml, read_vehicle_text, vehicle_from_dict,
                  vehicle_to_toml)
from ..params import FIELD_UNITS, Branch, Cylinder, Fluid, Vehicle, _check_name
from .params import (MAX_CORNERS, AntiRollBar, BodyPoint, Car, CarBody, CarCorner,
                     CarHydraulics, Edge, Network, Tap)

__all__ = ["PRESETS", "car_from_dict", "car_to_toml", "from_dict", "from_toml", "load",
           "preset", "preset_text", "to_toml"]

#: Shipped vehicles: name -> one line on what it is.
PRESETS = {
    "typical": "the seed paper's roll-plane HIS half-car (first wave)",
    "full_car_roll_his": "full car, two diagonal star circuits (roll-plane HIS)",
    "full_car_conventional": "full_car_roll_his without HIS, anti-roll bars of the same "
                             "static roll stiffness",
    "full_car_hydragas": "full car, front-rear interconnection per side (Moulton Hydragas)",
}


def _ports_chain(c: dict, p: str) -> Network:
    els = _array(c.get("elements"), f"{p}.elements", "elements")
    elements = tuple(_element(e, f"{p}.elements[{j}]") for j, e in enumerate(els))
    ports = c.get("ports")
    if not (isinstance(ports, list) and len(ports) == 2 and all(isinstance(x, str) for x in ports)):
        raise ParameterError(f"{p}.ports", ports, "must be two strings such as ['fl.lower', "
                                                  "'fr.upper']")
    for key in c:
        if key not in ("name", "ports", "elements"):
            raise ParameterError(_join(p, key), c[key], "unknown key; a chain circuit has name, "
                                                        "ports, elements")
    return Network.chain(c.get("name"), ports[0], ports[1], elements)


def _graph(c: dict, p: str) -> Network:
    for key in c:
        if key not in ("name", "edges", "taps"):
            raise ParameterError(_join(p, key), c[key], "unknown key; a graph circuit has name, "
                                                        "edges, taps")
    edges = []
    for i, e in enumerate(_array(c.get("edges"), f"{p}.edges", "edges")):
        q = f"{p}.edges[{i}]"
        e = _table(e, q)
        for key in e:
            if key not in ("between", "elements"):
                raise ParameterError(_join(q, key), e[key], "unknown key; an edge has between, "
                                                            "elements")
        nodes = e.get("between")
        if not (isinstance(nodes, list) and len(nodes) == 2):
            raise ParameterError(f"{q}.between", nodes, "must be two node names, e.g. "
                                                        "['fl.lower', 'hub']")
        els = _array(e.get("elements"), f"{q}.elements", "elements")
        elements = tuple(_element(x, f"{q}.elements[{j}]") for j, x in enumerate(els))
        for j, x in enumerate(elements):
            if isinstance(x, Branch):
                raise ParameterError(f"{q}.elements[{j}].type", "branch",
                                     "an edge holds valves and pipes; put accumulators in taps")
        try:
            edges.append(Edge(nodes[0], nodes[1], elements))
        except ParameterError as err:
            raise ParameterError(f"{q}.{err.field.split('.', 1)[1]}", err.value,
                                 err.allowed) from None
    taps = []
    for i, t in enumerate(_array(c.get("taps", []), f"{p}.taps", "taps")):
        q = f"{p}.taps[{i}]"
        t = _table(t, q)
        node = t.get("node")
        branch = _element(dict({k: v for k, v in t.items() if k != "node"}, type="branch"), q)
        try:
            taps.append(Tap(node, branch))
        except ParameterError as err:
            raise ParameterError(f"{q}.node", err.value, err.allowed) from None
    return Network(c.get("name"), tuple(edges), tuple(taps))


def _hydraulics(h, corners) -> CarHydraulics:
    h, cyl, circuits = hydraulics_tables(h)
    cylinders = []
    for name, data in cyl.items():
        if name not in corners:
            raise ParameterError(_join("hydraulics.cylinders", name), "table",
                                 f"must name a corner ({', '.join(corners)})")
        cylinders.append((name, _build(Cylinder, data, _join("hydraulics.cylinders", name))))
    nets = []
    for i, c in enumerate(circuits):
        p = f"hydraulics.circuits[{i}]"
        c = _table(c, p)
        try:
            if "edges" in c:
                nets.append(_graph(c, p))
            else:
                nets.append(_ports_chain(c, p))
        except ParameterError as err:
            if err.field.startswith(("Network", "Edge", "Tap")):
                raise ParameterError(f"{p}.{err.field.split('.', 1)[-1]}", err.value,
                                     err.allowed) from None
            raise
    try:
        return CarHydraulics(_build(Fluid, h["fluid"], "hydraulics.fluid"), tuple(cylinders),
                             tuple(nets))
    except ParameterError as err:
        if err.field.startswith("CarHydraulics."):
            raise ParameterError("hydraulics." + err.field.split(".", 1)[1], err.value,
                                 err.allowed) from None
        raise


def car_from_dict(data: dict) -> Car:
    """Build a :class:`Car` from a parsed corner-form file (module docstring)."""
    data = _table(data, "")
    _check_depth(data)
    allowed = {"name", "body", "corners", "anti_roll_bars", "hydraulics", "body_points"}
    for key in data:
        if key not in allowed:
            raise ParameterError(_join("", key), data[key],
                                 f"unknown key; a corner-form file has {', '.join(sorted(allowed))}")
    for key in ("name", "body", "corners"):
        if key not in data:
            raise ParameterError(key, None, "missing; it is required")
    _check_name("name", data["name"])
    corners = tuple(_build(CarCorner, c, f"corners[{i}]")
                    for i, c in enumerate(_array(data["corners"], "corners", "corners")))
    if len(corners) > MAX_CORNERS:
        raise ParameterError("corners", f"<{len(corners)} corners>",
                             f"must hold at most {MAX_CORNERS}")
    bars = tuple(_build(AntiRollBar, b, f"anti_roll_bars[{i}]",
                        corners=tuple(b.get("corners", ())) if isinstance(b, dict) else ())
                 for i, b in enumerate(_array(data.get("anti_roll_bars", []), "anti_roll_bars",
                                              "anti-roll bars")))
    names = [c.name for c in corners]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ParameterError(f"corners[{i}].name", n, "must be unique")
    hyd = _hydraulics(data["hydraulics"], names) if "hydraulics" in data else None
    points = tuple(_build(BodyPoint, p, f"body_points[{i}]")
                   for i, p in enumerate(_array(data.get("body_points", []), "body_points",
                                                "body points")))
    try:
        return Car(data["name"], _build(CarBody, data["body"], "body"), corners, bars, hyd,
                   points)
    except ParameterError as err:
        field = err.field[4:] if err.field.startswith("Car.") else err.field
        raise ParameterError(field, err.value, err.allowed) from None


def from_dict(data: dict):
    """A :class:`~hisride.Vehicle` (half-car form: ``[left]``/``[right]``) or a
    :class:`Car` (corner form: ``[[corners]]``) from a parsed file."""
    data = _table(data, "")
    if "corners" in data:
        return car_from_dict(data)
    return vehicle_from_dict(data)


def from_toml(text: str, source: str = "<string>"):
    """A Vehicle or a Car from TOML text, whichever form it is in."""
    return from_dict(parse_toml(text, source))


def load(path):
    """Read a vehicle file of either form: a :class:`~hisride.Vehicle` for a
    half-car file, a :class:`Car` for a corner-form file."""
    import os
    return from_toml(read_vehicle_text(path), os.fspath(path))


def _network_lines(net: Network) -> list:
    lines = ["", "[[hydraulics.circuits]]", f"name = {_fmt(net.name)}", "edges = ["]
    for e in net.edges:
        lines.append(f"  {{between = [{_fmt(e.a)}, {_fmt(e.b)}], elements = ["
                     + ", ".join(_inline(x) for x in e.elements) + "]},")
    lines.append("]")
    if net.taps:
        lines.append("taps = [")
        for t in net.taps:
            acc = accumulator_inline(t.branch.accumulator)
            sub = ", ".join(_inline(x) for x in t.branch.elements)
            lines.append(f"  {{node = {_fmt(t.node)}, accumulator = {{{acc}}}, "
                         f"elements = [{sub}]}},")
        lines.append("]")
    return lines


def car_to_toml(car: Car, comments: bool = True) -> str:
    """The corner-form TOML text of ``car`` (the inverse of :func:`car_from_dict`)."""
    if not isinstance(car, Car):
        raise ParameterError("car", car, "must be a hisride Car")
    lines = []
    if comments:
        lines += ["# hisride vehicle file, corner form. Every number is SI: kg, m, s, Pa, m^3.",
                  "# Axes (ISO 8855): x forward, y left, z up, from the body's centre of mass;",
                  "# roll theta > 0 left side up, pitch phi > 0 nose down."]
    lines.append(f"name = {_fmt(car.name)}")
    lines += ["", "[body]", f"mass = {_fmt(car.body.mass)}" + ("  # kg" if comments else "")]
    for f in ("roll_inertia", "pitch_inertia", "cg_height", "yaw_inertia"):
        if getattr(car.body, f) is not None:
            lines.append(f"{f} = {_fmt(getattr(car.body, f))}"
                         + (f"  # {FIELD_UNITS[f]}" if comments else ""))
    for c in car.corners:
        lines += ["", "[[corners]]"]
        for f in dataclasses.fields(c):
            if getattr(c, f.name) is None:          # an optional field not given
                continue
            unit = {"x": "m, forward of the CG", "y": "m, left of the CG"}.get(f.name)
            if unit is None and f.name != "name":
                unit = FIELD_UNITS[f.name]
            lines.append(f"{f.name} = {_fmt(getattr(c, f.name))}"
                         + (f"  # {unit}" if comments and unit else ""))
    for bar in car.anti_roll_bars:
        lines += ["", "[[anti_roll_bars]]",
                  "corners = [" + ", ".join(_fmt(x) for x in bar.corners) + "]",
                  f"stiffness = {_fmt(bar.stiffness)}" + ("  # N/m per m of e_a - e_b"
                                                          if comments else "")]
    for pt in car.body_points:
        lines += ["", "[[body_points]]", f"name = {_fmt(pt.name)}",
                  f"x = {_fmt(pt.x)}" + ("  # m, forward of the CG" if comments else ""),
                  f"y = {_fmt(pt.y)}" + ("  # m, left of the CG" if comments else "")]
    h = car.hydraulics
    if h is not None:
        _section(lines, "hydraulics.fluid", h.fluid, comments)
        for name, cyl in h.cylinders:
            _section(lines, f"hydraulics.cylinders.{name}", cyl, comments)
        for net in h.circuits:
            lines += _network_lines(net)
    return "\n".join(lines) + "\n"


def to_toml(vehicle, comments: bool = True) -> str:
    """TOML text of a Vehicle (half-car form) or a Car (corner form)."""
    if isinstance(vehicle, Vehicle):
        return vehicle_to_toml(vehicle, comments)
    return car_to_toml(vehicle, comments)


def preset_text(name: str) -> str:
    """The TOML text of the preset ``name`` (see :data:`PRESETS`)."""
    if name not in PRESETS:
        raise ParameterError("preset", name, f"must be one of {', '.join(PRESETS)}")
    return resources.files("hisride").joinpath(f"presets/{name}.toml").read_text("utf-8")


def preset(name: str = "typical"):
    """A shipped vehicle: ``typical`` (a :class:`~hisride.Vehicle`) or a full
    car (a :class:`Car`); :data:`PRESETS` lists them."""
    return from_toml(preset_text(name), f"hisride/presets/{name}.toml")
