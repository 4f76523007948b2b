"""Dotted paths into a vehicle file: what a sweep's ``[[parameters]]`` name.

A path follows the file's tables and arrays, ``[i]`` indexing an array and
``[*]`` every item of one (a list of paths sets all their fields): ``body.mass``, ``left.spring_stiffness``,
``hydraulics.circuits[*].elements[2].accumulator.gas_volume``.  It must end
on a number of the file (a field the file gives; a field left to its default
is not in the file, so write it out first with ``hisride vehicle --write``).
"""

from __future__ import annotations

import copy
import re

from ..errors import ParameterError

__all__ = ["vehicle_dict", "expand", "apply", "build"]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)\Z")


def vehicle_dict(vehicle) -> dict:
    """The parsed file (a dict) of a Vehicle or a Car, as its TOML text reads."""
    from ..car.io import to_toml
    from ..io import parse_toml
    return parse_toml(to_toml(vehicle, comments=False))


def _steps(path: str) -> list:
    if not isinstance(path, str) or not path or len(path) > 300:
        raise ParameterError("parameters.path", path, "must be a dotted path such as "
                                                      "'left.spring_stiffness'")
    steps = []
    for part in path.split("."):
        m = _PART.match(part)
        if not m:
            raise ParameterError("parameters.path", path,
                                 f"has a malformed part {part!r} (name, then [i] or [*])")
        steps.append(m.group(1))
        steps += [x[1:-1] for x in re.findall(r"\[(?:\d+|\*)\]", m.group(2))]
    return steps


def expand(data: dict, path) -> tuple:
    """The concrete paths (``[*]`` expanded) that ``path`` names in ``data``;
    ``path`` may also be a list of paths (one parameter setting several
    fields, e.g. ``["left.spring_stiffness", "right.spring_stiffness"]``),
    whose expansions are joined in order.

    Raises
    ------
    ParameterError
        Naming the path when a step does not exist, ``[*]`` meets no array or
        an empty one, or the path does not end on a number.
    """
    if isinstance(path, (list, tuple)):
        if not path or len(path) > 64:
            raise ParameterError("parameters.path", path, "must be a path or a list of 1 to "
                                                          "64 paths")
        joined = []
        for item in path:
            joined += [c for c in expand(data, item) if c not in joined]
        return tuple(joined)
    out = []

    def walk(node, steps, done):
        if not steps:
            if isinstance(node, bool) or not isinstance(node, (int, float)):
                raise ParameterError("parameters.path", path,
                                     f"must end on a number of the vehicle file; {done} is "
                                     f"{type(node).__name__}")
            out.append(done)
            return
        step, rest = steps[0], steps[1:]
        if step == "*" or step.isdigit():
            if not isinstance(node, list):
                raise ParameterError("parameters.path", path, f"indexes {done}, which is not "
                                                              "an array")
            if step == "*":
                if not node:
                    raise ParameterError("parameters.path", path, f"{done} is empty")
                for i, item in enumerate(node):
                    walk(item, rest, f"{done}[{i}]")
                return
            i = int(step)
            if i >= len(node):
                raise ParameterError("parameters.path", path,
                                     f"{done} has {len(node)} items, no [{i}]")
            walk(node[i], rest, f"{done}[{i}]")
            return
        if not isinstance(node, dict) or step not in node:
            keys = ", ".join(sorted(node)) if isinstance(node, dict) else "none"
            raise ParameterError("parameters.path", path,
                                 f"has no {step!r} under {done or 'the file'} (keys: {keys})")
        walk(node[step], rest, f"{done}.{step}" if done else step)

    walk(data, _steps(path), "")
    return tuple(out)


def _set(data, concrete: str, value: float) -> None:
    steps = _steps(concrete)
    node = data
    for step in steps[:-1]:
        node = node[int(step)] if step.isdigit() else node[step]
    last = steps[-1]
    if last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value


def apply(data: dict, paths, row) -> dict:
    """A deep copy of ``data`` with every path of ``paths`` (each over all
    its expansions) set to the matching value of ``row``."""
    out = copy.deepcopy(data)
    for path, value in zip(paths, row):
        for concrete in expand(data, path):
            _set(out, concrete, float(value))
    return out


def build(data: dict):
    """The Vehicle or Car of a parsed file (validated; ParameterError if not)."""
    from ..car.io import from_dict
    return from_dict(data)
