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
keys, wrong types and values outside the plausibility bounds
(:data:`hisride.params.FIELD_BOUNDS`) are
:class:`~hisride.errors.ParameterError` naming the dotted path of the field.

A vehicle file must be a regular file of at most :data:`MAX_FILE_BYTES`
bytes of UTF-8 text (a leading byte-order mark is allowed), with tables and
arrays nested at most :data:`MAX_DEPTH` deep and dotted keys of at most
:data:`MAX_DEPTH` parts; anything else is a ParameterError before the TOML
parser sees it.  :func:`save_vehicle` writes only to a new or a regular file.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import re
import stat
import sys
from importlib import resources
from pathlib import Path

from .errors import ParameterError
from .params import (FIELD_UNITS, MAX_ELEMENTS, Accumulator, Body, Branch, Circuit, Corner,
                     Cylinder, Fluid, Hydraulics, OrificeValve, Pipe, Valve, Vehicle, _check_name)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["load_vehicle", "save_vehicle", "vehicle_from_dict", "vehicle_from_toml",
           "vehicle_to_toml", "read_vehicle_text", "typical", "MAX_FILE_BYTES", "MAX_DEPTH"]

#: Largest vehicle file read [bytes] (4 MiB; the canonical file is 3 kB).
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Deepest nesting of tables and arrays, and most parts of a dotted key, in a
#: vehicle file or dict (the layout needs 8 levels).
MAX_DEPTH = 32

_COMMENTS = {"half_spacing": "(b)", "track_width": "(B)", "viscosity": "(kinematic)",
             "bulk_modulus": "(effective)", "volume_lower": "(full-bore chamber)",
             "volume_upper": "(annulus chamber)"}


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _join(path: str, key) -> str:
    """The dotted field ``path.key``, the key quoted as in TOML unless it is bare."""
    key = str(key)
    key = key if _BARE_KEY.fullmatch(key) else json.dumps(key, ensure_ascii=False)
    return f"{path}.{key}" if path else key


def _table(data, path: str) -> dict:
    if not isinstance(data, dict):
        raise ParameterError(path or "<file>", data, "must be a table")
    return data


def _build(cls, data, path: str, **children):
    """Instantiate the dataclass ``cls`` from table ``data`` found at ``path``."""
    data = _table(data, path)
    known = {f.name for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in known:
            raise ParameterError(_join(path, key), data[key],
                                 f"unknown key; {cls.__name__} takes {', '.join(sorted(known))}")
    kwargs = dict(data)
    kwargs.update(children)
    for f in dataclasses.fields(cls):
        if f.init and f.name not in kwargs and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            raise ParameterError(f"{path}.{f.name}", None, "missing; it is required")
    try:
        return cls(**kwargs)
    except ParameterError as err:
        # The dataclass names itself ("Body.mass"); the file path is more useful.
        leaf = err.field.split(".", 1)[1] if "." in err.field else err.field
        raise ParameterError(f"{path}.{leaf}", err.value, err.allowed) from None


_VALVE_KINDS = {"linear": Valve, "orifice": OrificeValve}


def _element(data, path: str):
    data = _table(data, path)
    kind = data.get("type")
    rest = {k: v for k, v in data.items() if k != "type"}
    if kind == "valve":
        law = rest.pop("kind", "linear")
        if law not in _VALVE_KINDS:
            raise ParameterError(f"{path}.kind", law, "must be 'linear' (the default: "
                                 "resistance) or 'orifice' (laminar_resistance and coefficient, "
                                 "or discharge_coefficient and area)")
        return _build(_VALVE_KINDS[law], rest, path)
    if kind == "pipe":
        return _build(Pipe, rest, path)
    if kind == "branch":
        acc = rest.get("accumulator")
        if isinstance(acc, dict) and "gas_volume" not in acc and \
                ("precharge_pressure" in acc or "precharge_volume" in acc):
            acc = dict(acc, gas_volume=None)      # the precharge gives the gas volume
        acc = _build(Accumulator, acc, f"{path}.accumulator")
        sub = _array(rest.get("elements", []), f"{path}.elements", "elements")
        elements = tuple(_element(e, f"{path}.elements[{i}]") for i, e in enumerate(sub))
        for i, e in enumerate(elements):
            if isinstance(e, Branch):
                raise ParameterError(f"{path}.elements[{i}].type", "branch",
                                     "a branch may hold only 'valve' and 'pipe' elements")
        return _build(Branch, {k: v for k, v in rest.items() if k not in ("accumulator", "elements")},
                      path, accumulator=acc, elements=elements)
    raise ParameterError(f"{path}.type", kind, "must be 'valve', 'pipe' or 'branch'")


def _check_depth(data) -> None:
    """A ParameterError when tables/arrays nest deeper than MAX_DEPTH (iterative:
    no recursion, so a self-referencing or 100,000-deep structure is safe)."""
    stack = [(data, 1, "")]
    while stack:
        obj, depth, path = stack.pop()
        if depth > MAX_DEPTH:
            raise ParameterError(path or "<file>", f"<a {type(obj).__name__}>",
                                 f"is nested too deeply (at most {MAX_DEPTH} levels of "
                                 "tables and arrays)")
        if isinstance(obj, dict):
            stack.extend((v, depth + 1, _join(path, k))
                         for k, v in obj.items() if isinstance(v, (dict, list, tuple)))
        else:
            stack.extend((v, depth + 1, f"{path}[{i}]") for i, v in enumerate(obj)
                         if isinstance(v, (dict, list, tuple)))


def _array(value, path: str, what: str) -> list:
    if not isinstance(value, list):
        raise ParameterError(path, value, f"must be an array of {what}")
    if len(value) > MAX_ELEMENTS:
        raise ParameterError(path, f"<array of {len(value)}>",
                             f"must hold at most {MAX_ELEMENTS} {what}")
    return value


def hydraulics_tables(h) -> tuple[dict, dict, list]:
    """The ``[hydraulics]`` table, its ``cylinders`` table and its circuits
    array, the keys checked (fluid, cylinders, circuits; nothing else) and the
    array non-empty, for either file form."""
    h = _table(h, "hydraulics")
    for key in h:
        if key not in ("fluid", "cylinders", "circuits"):
            raise ParameterError(_join("hydraulics", key), h[key],
                                 "unknown key; hydraulics has fluid, cylinders, circuits")
    for key in ("fluid", "cylinders", "circuits"):
        if key not in h:
            raise ParameterError(f"hydraulics.{key}", None, "missing; it is required")
    circuits = h["circuits"]
    if not isinstance(circuits, list) or not circuits:
        raise ParameterError("hydraulics.circuits", circuits,
                             "must be a non-empty array of [[hydraulics.circuits]] tables")
    return h, _table(h["cylinders"], "hydraulics.cylinders"), circuits


def vehicle_from_dict(data: dict) -> Vehicle:
    """Build a :class:`Vehicle` from the parsed TOML structure (see module doc).

    Parameters
    ----------
    data : dict
        Tables as dicts, arrays as lists, numbers in SI units.

    Returns
    -------
    Vehicle

    Raises
    ------
    ParameterError
        A field is unknown, missing, of the wrong type or out of its bounds,
        or the structure nests more than :data:`MAX_DEPTH` deep; the error
        names the dotted path, e.g. ``hydraulics.circuits[1].name``.
    """
    data = _table(data, "")
    _check_depth(data)
    allowed = {"name", "body", "left", "right", "hydraulics"}
    for key in data:
        if key not in allowed:
            raise ParameterError(_join("", key), data[key],
                                 f"unknown key; a vehicle file has {', '.join(sorted(allowed))}")
    for key in ("name", "body", "left", "right"):
        if key not in data:
            raise ParameterError(key, None, "missing; it is required")
    hyd = None
    if "hydraulics" in data:
        h, cyl, circuits = hydraulics_tables(data["hydraulics"])
        if set(cyl) != {"left", "right"}:
            raise ParameterError("hydraulics.cylinders", sorted(cyl),
                                 "must have exactly the tables 'left' and 'right'")
        built = []
        for i, c in enumerate(circuits):
            p = f"hydraulics.circuits[{i}]"
            c = _table(c, p)
            els = _array(c.get("elements"), f"{p}.elements", "elements")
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


def _path(path, field: str, allowed: str) -> str:
    """``path`` as a non-empty ``str`` file name, or a ParameterError."""
    name = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    if not isinstance(name, str) or not name or "\0" in name:
        raise ParameterError(field, path, allowed)
    return name


def _kind(mode: int) -> str:
    """What a non-regular file is, for messages."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


_NOT_REGULAR = "must be a regular file, not {}"
_O_NONBLOCK = getattr(os, "O_NONBLOCK", 0)   # opening a FIFO must never wait for a writer
_O_BINARY = getattr(os, "O_BINARY", 0)


def read_vehicle_text(path) -> str:
    """The text of the vehicle file ``path``, checked before any parsing.

    Parameters
    ----------
    path : str or path-like
        A regular file of at most :data:`MAX_FILE_BYTES` bytes of UTF-8 text.

    Returns
    -------
    str
        The text, without a leading byte-order mark.

    Raises
    ------
    ParameterError
        ``path`` is empty or not a path, the file is missing or unreadable,
        is not a regular file (a directory, a FIFO, a device such as
        ``/dev/zero``), is too large, or is not UTF-8.
    """
    field = "vehicle file"
    name = _path(path, field, "must be a path to a TOML file")
    try:
        st = os.stat(name)
    except OSError as err:
        raise ParameterError(field, name, f"cannot be read ({err.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(field, name, _NOT_REGULAR.format(_kind(st.st_mode)))
    too_big = f"must be at most {MAX_FILE_BYTES} bytes (4 MiB) of TOML"
    if st.st_size > MAX_FILE_BYTES:
        raise ParameterError(field, name, f"{too_big}; it has {st.st_size} bytes")
    try:
        fd = os.open(name, os.O_RDONLY | _O_NONBLOCK | _O_BINARY)
        with os.fdopen(fd, "rb") as f:
            mode = os.fstat(f.fileno()).st_mode
            if not stat.S_ISREG(mode):      # replaced since the stat above
                raise ParameterError(field, name, _NOT_REGULAR.format(_kind(mode)))
            raw = f.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ParameterError(field, name, f"cannot be read ({err.strerror})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ParameterError(field, name, too_big)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ParameterError(field, name, f"is not UTF-8 text (byte {err.start}: "
                                          f"{err.reason})") from None
    return text[1:] if text.startswith("\ufeff") else text


# Strings (the four TOML kinds), comments, brackets, dots and the tokens that
# end a key; what lies in strings and comments does not count as structure.
_TOKENS = re.compile("|".join([
    r'"""(?:[^\\]|\\.)*?""""{0,2}',     # multi-line basic string (a closing run of up to 5 ")
    r"'''.*?''''{0,2}",                 # multi-line literal string
    r'"(?:[^"\\\n]|\\.)*"',             # basic string
    r"'[^'\n]*'",                       # literal string
    r"#[^\n]*",                         # comment
    r"[\[\]{}.=,\n]",                   # structure
]), re.S)


def _check_structure(text: str, source: str) -> None:
    """A ParameterError when ``text`` nests brackets or dotted keys more than
    MAX_DEPTH deep (the TOML parser would recurse or take quadratic time)."""
    depth = dots = 0
    for m in _TOKENS.finditer(text):
        tok = m.group()
        if tok == "[" or tok == "{":
            depth += 1
            if depth > MAX_DEPTH:
                break
        elif tok == "]" or tok == "}":
            depth -= 1
        elif tok == ".":
            dots += 1
            if dots >= MAX_DEPTH:
                break
            continue
        elif tok[0] in "\"'#":     # a string (a quoted key part) or a comment
            continue
        dots = 0
    else:
        return
    raise ParameterError("vehicle file", source,
                         f"is nested too deeply (at most {MAX_DEPTH} levels of tables and "
                         f"arrays, and {MAX_DEPTH} parts in a dotted key)")


def vehicle_from_toml(text: str, source: str = "<string>") -> Vehicle:
    """Build a :class:`Vehicle` from TOML text (layout in the module docstring).

    Parameters
    ----------
    text : str
        The TOML document.
    source : str
        Where the text came from, for error messages (a file name).

    Returns
    -------
    Vehicle

    Raises
    ------
    ParameterError
        The text nests too deeply, is not valid TOML, or a field is unknown,
        missing, of the wrong type or out of range.
    """
    return vehicle_from_dict(parse_toml(text, source))


def parse_toml(text: str, source: str = "<string>") -> dict:
    """The parsed structure of a vehicle file's text (either form), after the
    structure checks; a ParameterError naming ``source`` when it is not TOML."""
    if not isinstance(text, str):
        raise ParameterError("vehicle file", source, "must be TOML text (a str)")
    _check_structure(text, source)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParameterError("vehicle file", source, f"is not valid TOML ({err})") from None
    except ValueError:          # Python's limit on int(str) (4300 digits by default)
        raise ParameterError("vehicle file", source, "holds an integer too long to read "
                             "(thousands of digits); no parameter needs one") from None


def load_vehicle(path) -> Vehicle:
    """Read a vehicle from a TOML file.

    Parameters
    ----------
    path : str or path-like
        The file (layout in the module docstring): a regular file of at most
        :data:`MAX_FILE_BYTES` bytes of UTF-8 text.  A corner-form file
        (``[[corners]]``, :mod:`hisride.car.io`) gives a
        :class:`~hisride.car.Car`.

    Returns
    -------
    Vehicle or Car

    Raises
    ------
    ParameterError
        ``path`` is empty, the file is missing, unreadable, not a regular
        file, too large, not UTF-8, nested too deeply or not valid TOML, or a
        field is unknown, missing, of the wrong type or out of range.
    """
    from .car.io import from_toml
    return from_toml(read_vehicle_text(path), os.fspath(path))


def _fmt(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ParameterError("value", value, "must be finite to be written")
        text = f"{value:.15g}"
        if float(text) != value:
            text = repr(value)
        return text if any(ch in text for ch in ".e") else text + ".0"
    return repr(value)


def _given(obj) -> list:
    """(name, value) of the fields of ``obj`` a file holds: its arguments, less
    the optional ones not given (None), so a file without them reads and
    writes as it always did."""
    out = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if not f.init or value is None:
            continue
        out.append((f.name, value))
    return out


def accumulator_inline(acc: Accumulator) -> str:
    """The inline-table body of an accumulator (its given fields)."""
    return ", ".join(f"{name} = {_fmt(value)}" for name, value in _given(acc))


def _inline(obj) -> str:
    if isinstance(obj, Branch):
        acc = accumulator_inline(obj.accumulator)
        sub = ", ".join(_inline(e) for e in obj.elements)
        return f'{{type = "branch", accumulator = {{{acc}}}, elements = [{sub}]}}'
    kind = "valve" if isinstance(obj, Valve) else "pipe"
    fields = _given(obj)
    if isinstance(obj, Valve) and obj.kind != "linear":
        fields.insert(0, ("kind", obj.kind))
    body = ", ".join(f"{name} = {_fmt(value)}" for name, value in fields)
    return f'{{type = "{kind}", {body}}}'


def _section(lines: list, header: str, obj, comments: bool) -> None:
    lines.append("")
    lines.append(f"[{header}]")
    for name, value in _given(obj):               # optional fields not given are left out
        unit = FIELD_UNITS.get(name) if comments else None
        comment = f"  # {unit} {_COMMENTS.get(name, '')}".rstrip() if unit else ""
        lines.append(f"{name} = {_fmt(value)}{comment}")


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

    Raises
    ------
    ParameterError
        If ``vehicle`` is not a :class:`Vehicle`.
    """
    if not isinstance(vehicle, Vehicle):
        raise ParameterError("vehicle", vehicle, "must be a hisride.Vehicle")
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
        A new file, or an existing regular file (overwritten).  Anything
        else (a directory, a FIFO, a device) is left alone.
    comments : bool
        Annotate every number with its SI unit (default True).

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        If ``vehicle`` is not a Vehicle, ``path`` is empty or not a path, it
        names something other than a regular file, or the file cannot be
        written.
    """
    return _write_text(vehicle_to_toml(vehicle, comments).encode("utf-8"), path)


def _write_text(text: bytes, path) -> Path:
    """Write ``text`` to ``path``: a new or an existing regular file, never anything else."""
    field = "output file"
    name = _path(path, field, "must be a path to a file to write")
    try:
        st = os.stat(name)
    except FileNotFoundError:
        st = None
    except OSError as err:
        raise ParameterError(field, name, f"cannot be written ({err.strerror})") from None
    refuse = "; it is not overwritten"
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise ParameterError(field, name, _NOT_REGULAR.format(_kind(st.st_mode)) + refuse)
    try:
        fd = os.open(name, os.O_WRONLY | os.O_CREAT | _O_NONBLOCK | _O_BINARY, 0o666)
        try:
            mode = os.fstat(fd).st_mode
            if not stat.S_ISREG(mode):      # replaced since the stat above
                raise ParameterError(field, name, _NOT_REGULAR.format(_kind(mode)) + refuse)
            os.ftruncate(fd, 0)
            view = memoryview(text)
            while view:
                view = view[os.write(fd, view):]
        finally:
            os.close(fd)
    except OSError as err:
        raise ParameterError(field, name, f"cannot be written ({err.strerror})") from None
    return Path(name)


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
    return vehicle_from_toml(text, "hisride/presets/typical.toml")
