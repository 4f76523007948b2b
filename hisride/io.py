"""Vehicle files: TOML in, TOML out.

The layout (every number SI)::

    name = "typical"
    [body]                     mass, roll_inertia, half_spacing, track_width
    [left] / [right]           unsprung_mass, tyre_stiffness, tyre_damping,
                               spring_stiffness, damper
    [hydraulics.fluid]         density, viscosity, bulk_modulus
    [hydraulics.cylinders.left] / [hydraulics.cylinders.right]
                               bore, rod, volume_lower, volume_upper
    [[hydraulics.circuits]]    name, ports = ["left.lower", "right.upper"],
                               elements = [ {type = "valve", ...},
                                            {type = "pipe", ...},
                                            {type = "branch", accumulator = {...},
                                             elements = [...]}, ... ]

A conventional car has no ``[hydraulics]`` table.  Unknown keys, missing
keys and wrong types are :class:`~hisride.errors.ParameterError` naming the
dotted path of the field.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from importlib import resources
from pathlib import Path

from .errors import ParameterError
from .params import (FIELD_UNITS, Accumulator, Body, Branch, Circuit, Corner, Cylinder, Fluid,
                     Hydraulics, Pipe, Valve, Vehicle, _check_name)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["load_vehicle", "save_vehicle", "vehicle_from_dict", "vehicle_to_toml",
           "typical"]

_COMMENTS = {"half_spacing": "(b)", "track_width": "(B)", "viscosity": "(kinematic)",
             "bulk_modulus": "(effective)", "volume_lower": "(full-bore chamber)",
             "volume_upper": "(annulus chamber)"}


def _table(data, path: str) -> dict:
    if not isinstance(data, dict):
        raise ParameterError(path or "<file>", data, "must be a table")
    return data


def _build(cls, data, path: str, **children):
    """Instantiate the dataclass ``cls`` from table ``data`` found at ``path``."""
    data = _table(data, path)
    known = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in known:
            raise ParameterError(f"{path}.{key}", data[key],
                                 f"unknown key; {cls.__name__} takes {', '.join(sorted(known))}")
    kwargs = dict(data)
    kwargs.update(children)
    for f in dataclasses.fields(cls):
        if f.name not in kwargs and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            raise ParameterError(f"{path}.{f.name}", None, "missing; it is required")
    try:
        return cls(**kwargs)
    except ParameterError as err:
        # The dataclass names itself ("Body.mass"); the file path is more useful.
        leaf = err.field.split(".", 1)[1] if "." in err.field else err.field
        raise ParameterError(f"{path}.{leaf}", err.value, err.allowed) from None


def _element(data, path: str):
    data = _table(data, path)
    kind = data.get("type")
    rest = {k: v for k, v in data.items() if k != "type"}
    if kind == "valve":
        return _build(Valve, rest, path)
    if kind == "pipe":
        return _build(Pipe, rest, path)
    if kind == "branch":
        acc = _build(Accumulator, rest.get("accumulator"), f"{path}.accumulator")
        sub = rest.get("elements", [])
        if not isinstance(sub, list):
            raise ParameterError(f"{path}.elements", sub, "must be an array of elements")
        elements = tuple(_element(e, f"{path}.elements[{i}]") for i, e in enumerate(sub))
        for i, e in enumerate(elements):
            if isinstance(e, Branch):
                raise ParameterError(f"{path}.elements[{i}].type", "branch",
                                     "a branch may hold only 'valve' and 'pipe' elements")
        return _build(Branch, {k: v for k, v in rest.items() if k not in ("accumulator", "elements")},
                      path, accumulator=acc, elements=elements)
    raise ParameterError(f"{path}.type", kind, "must be 'valve', 'pipe' or 'branch'")


def vehicle_from_dict(data: dict) -> Vehicle:
    """Build a :class:`Vehicle` from the parsed TOML structure (see module doc)."""
    data = _table(data, "")
    allowed = {"name", "body", "left", "right", "hydraulics"}
    for key in data:
        if key not in allowed:
            raise ParameterError(key, data[key], f"unknown key; a vehicle file has {', '.join(sorted(allowed))}")
    for key in ("name", "body", "left", "right"):
        if key not in data:
            raise ParameterError(key, None, "missing; it is required")
    hyd = None
    if "hydraulics" in data:
        h = _table(data["hydraulics"], "hydraulics")
        for key in h:
            if key not in ("fluid", "cylinders", "circuits"):
                raise ParameterError(f"hydraulics.{key}", h[key],
                                     "unknown key; hydraulics has fluid, cylinders, circuits")
        for key in ("fluid", "cylinders", "circuits"):
            if key not in h:
                raise ParameterError(f"hydraulics.{key}", None, "missing; it is required")
        cyl = _table(h["cylinders"], "hydraulics.cylinders")
        if set(cyl) != {"left", "right"}:
            raise ParameterError("hydraulics.cylinders", sorted(cyl),
                                 "must have exactly the tables 'left' and 'right'")
        circuits = h["circuits"]
        if not isinstance(circuits, list) or not circuits:
            raise ParameterError("hydraulics.circuits", circuits,
                                 "must be a non-empty array of [[hydraulics.circuits]] tables")
        built = []
        for i, c in enumerate(circuits):
            p = f"hydraulics.circuits[{i}]"
            c = _table(c, p)
            els = c.get("elements")
            if not isinstance(els, list):
                raise ParameterError(f"{p}.elements", els, "must be an array of elements")
            elements = tuple(_element(e, f"{p}.elements[{j}]") for j, e in enumerate(els))
            ports = c.get("ports")
            if not isinstance(ports, list) or not all(isinstance(x, str) for x in ports):
                raise ParameterError(f"{p}.ports", ports,
                                     "must be two strings such as ['left.lower', 'right.upper']")
            rest = {k: v for k, v in c.items() if k not in ("elements", "ports")}
            built.append(_build(Circuit, rest, p, ports=tuple(ports), elements=elements))
        try:
            hyd = Hydraulics(_build(Fluid, h["fluid"], "hydraulics.fluid"),
                             _build(Cylinder, cyl["left"], "hydraulics.cylinders.left"),
                             _build(Cylinder, cyl["right"], "hydraulics.cylinders.right"),
                             tuple(built))
        except ParameterError as err:
            if err.field.startswith("Hydraulics."):
                raise ParameterError("hydraulics." + err.field.split(".", 1)[1],
                                     err.value, err.allowed) from None
            raise
    name = data["name"]
    _check_name("name", name)
    return Vehicle(name, _build(Body, data["body"], "body"),
                   _build(Corner, data["left"], "left"),
                   _build(Corner, data["right"], "right"), hyd)


def load_vehicle(path) -> Vehicle:
    """Read a vehicle from a TOML file.

    Parameters
    ----------
    path : str or path-like
        The file (layout in the module docstring).

    Raises
    ------
    ParameterError
        The file is missing, is not valid TOML, or a field is unknown, missing,
        of the wrong type or out of range.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ParameterError("vehicle file", str(path), f"cannot be read ({err.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError("vehicle file", str(path), f"is not valid TOML ({err})") from None
    return vehicle_from_dict(data)


def _fmt(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ParameterError("value", value, "must be finite to be written")
        text = f"{value:.15g}"
        if float(text) != value:
            text = repr(value)
        return text if any(ch in text for ch in ".e") else text + ".0"
    return repr(value)


def _inline(obj) -> str:
    if isinstance(obj, Branch):
        acc = ", ".join(f"{f.name} = {_fmt(getattr(obj.accumulator, f.name))}"
                        for f in dataclasses.fields(Accumulator))
        sub = ", ".join(_inline(e) for e in obj.elements)
        return f'{{type = "branch", accumulator = {{{acc}}}, elements = [{sub}]}}'
    kind = "valve" if isinstance(obj, Valve) else "pipe"
    body = ", ".join(f"{f.name} = {_fmt(getattr(obj, f.name))}" for f in dataclasses.fields(obj))
    return f'{{type = "{kind}", {body}}}'


def _section(lines: list, header: str, obj, comments: bool) -> None:
    lines.append("")
    lines.append(f"[{header}]")
    for f in dataclasses.fields(obj):
        unit = FIELD_UNITS.get(f.name) if comments else None
        comment = f"  # {unit} {_COMMENTS.get(f.name, '')}".rstrip() if unit else ""
        lines.append(f"{f.name} = {_fmt(getattr(obj, f.name))}{comment}")


def vehicle_to_toml(vehicle: Vehicle, comments: bool = True) -> str:
    """The TOML text of ``vehicle`` (the inverse of :func:`vehicle_from_dict`).

    Parameters
    ----------
    vehicle : Vehicle
    comments : bool
        Annotate every number with its SI unit (default True).

    Returns
    -------
    str
    """
    lines = []
    if comments:
        lines += ["# hisride vehicle file. Every number is SI: kg, m, s, Pa, m^3.",
                  "# Signs: heights up-positive, roll positive = left side up.",
                  "# Valve resistance in Pa s/m^3; accumulator gas volume at the mean",
                  "# pressure [m^3], mean pressure [Pa], polytropic index [-]."]
    lines.append(f"name = {_fmt(vehicle.name)}")
    _section(lines, "body", vehicle.body, comments)
    _section(lines, "left", vehicle.left, comments)
    _section(lines, "right", vehicle.right, comments)
    h = vehicle.hydraulics
    if h is not None:
        _section(lines, "hydraulics.fluid", h.fluid, comments)
        _section(lines, "hydraulics.cylinders.left", h.cylinder_left, comments)
        _section(lines, "hydraulics.cylinders.right", h.cylinder_right, comments)
        for c in h.circuits:
            lines.append("")
            if comments:
                lines.append("# A circuit: the chain of elements from ports[0] to ports[1];")
                lines.append("# a 'branch' is a shunt from that junction to an accumulator.")
            lines.append("[[hydraulics.circuits]]")
            lines.append(f"name = {_fmt(c.name)}")
            lines.append("ports = [" + ", ".join(_fmt(str(p)) for p in c.ports) + "]")
            lines.append("elements = [")
            lines += [f"  {_inline(e)}," for e in c.elements]
            lines.append("]")
    return "\n".join(lines) + "\n"


def save_vehicle(vehicle: Vehicle, path, comments: bool = True) -> Path:
    """Write ``vehicle`` to the TOML file ``path``.

    Parameters
    ----------
    vehicle : Vehicle
    path : str or path-like
    comments : bool
        Annotate every number with its SI unit (default True).

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        If the file cannot be written.
    """
    path = Path(path)
    try:
        path.write_text(vehicle_to_toml(vehicle, comments), encoding="utf-8")
    except OSError as err:
        raise ParameterError("output file", str(path), f"cannot be written ({err.strerror})") from None
    return path


@functools.lru_cache(maxsize=1)
def typical() -> Vehicle:
    """The canonical HIS half-car (shipped as ``hisride/presets/typical.toml``).

    600 kg body, 250 kg m^2 roll inertia, 45 kg wheels, kt = 150 kN/m,
    ct = 100 N s/m, ks = 16 kN/m per side, b = 0.75 m, track 1.5 m; a
    roll-plane (anti-oppositional) HIS with two circuits, each
    chamber | Rc | 1 m pipe | (Ra + accumulator) | 1 m pipe | Rc | chamber.

    >>> import hisride
    >>> hisride.typical().body.mass
    600.0
    """
    text = resources.files("hisride").joinpath("presets/typical.toml").read_text("utf-8")
    return vehicle_from_dict(tomllib.loads(text))
