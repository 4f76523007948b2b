"""Random plausible cars, the population of issue 8's campaigns.

Every parameter of the canonical car is scaled by a log-uniform factor in
[0.3, 3], the same factor on both sides (a designer's car is a left/right
design: a 0.1 m bore on one side and 0.025 m on the other is not a
plausible car), then every leaf by its own asymmetry factor, log-uniform in
[0.8, 1.25], so nothing is exactly symmetric.  The polytropic index is drawn
in its physical range [1, 1.4] and the rod stays below the bore.

Randomness only through a seeded ``numpy.random.Generator``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

import hisride
from hisride.params import BODY_HANDLING_FIELDS, CORNER_HANDLING_FIELDS

LOW, HIGH = 0.3, 3.0
ASYM = 1.25
_SIDE_NAMES = {"left", "right", "cylinder_left", "cylinder_right"}


def _log_uniform(rng, lo, hi) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


_HANDLING = BODY_HANDLING_FIELDS + CORNER_HANDLING_FIELDS


def _scaled(obj, rng, factors: dict, key: tuple):
    """A copy of the dataclass tree ``obj``, every float scaled; ``key`` is the
    side-free path, so mirrored fields share their design factor."""
    if isinstance(obj, tuple):
        # circuits are mirrored pairs: element k of every circuit shares a factor
        return tuple(_scaled(o, rng, factors, key + (i if not isinstance(o, hisride.Circuit) else "c",))
                     for i, o in enumerate(obj))
    if not dataclasses.is_dataclass(obj):
        return obj
    changes = {}
    for f in dataclasses.fields(obj):
        val = getattr(obj, f.name)
        sub = key + (("side",) if f.name in _SIDE_NAMES else (f.name,))
        if f.name in _HANDLING:
            continue            # ride populations stay as they were; handling draws its own
        if isinstance(val, float):
            if f.name == "polytropic_index":
                changes[f.name] = float(rng.uniform(1.0, 1.4))
                continue
            if sub not in factors:
                factors[sub] = _log_uniform(rng, LOW, HIGH)
            changes[f.name] = val * factors[sub] * _log_uniform(rng, 1 / ASYM, ASYM)
        elif dataclasses.is_dataclass(val) or isinstance(val, tuple):
            changes[f.name] = _scaled(val, rng, factors, sub)
    if "rod" in changes and changes["rod"] >= 0.9 * changes["bore"]:
        changes["rod"] = changes["bore"] * float(rng.uniform(0.2, 0.8))
    return dataclasses.replace(obj, **changes)


def plausible_car(rng: np.random.Generator, base=None, name: str = "plausible"):
    """A random plausible HIS half-car drawn with ``rng`` (module docstring)."""
    base = hisride.typical() if base is None else base
    return dataclasses.replace(_scaled(base, rng, {}, ()), name=name)


def plausible_cars(n: int, seed: int = 2026):
    """``n`` plausible cars from one seed (the campaign population)."""
    rng = np.random.default_rng(seed)
    return [plausible_car(rng, name=f"plausible-{i}") for i in range(n)]


def plausible_full_car(rng: np.random.Generator, base=None, name: str = "plausible-full"):
    """A random plausible full car drawn with ``rng``: every parameter of ``base``
    (default the preset ``full_car_roll_his``) scaled by a design factor,
    log-uniform in [0.3, 3] and shared by the corners (and by the same element of
    every circuit), then per leaf by an asymmetry factor in [0.8, 1.25]; the
    geometry scaled less (each axle's x and the half-track y by [0.7, 1.4]): a
    car's wheelbase and track do not vary tenfold.  Rod below bore."""
    from hisride.car.io import preset
    car = preset("full_car_roll_his") if base is None else base
    factors: dict = {}

    def scale(value, key, lo=LOW, hi=HIGH):
        if key not in factors:
            factors[key] = _log_uniform(rng, lo, hi)
        return value * factors[key] * _log_uniform(rng, 1 / ASYM, ASYM)

    def leaf(obj, prefix):
        changes = {}
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            if f.name in _HANDLING:
                continue
            if f.name == "polytropic_index":
                changes[f.name] = float(rng.uniform(1.0, 1.4))
            elif isinstance(val, float):
                changes[f.name] = scale(val, prefix + (f.name,))
            elif dataclasses.is_dataclass(val):
                changes[f.name] = leaf(val, prefix + (f.name,))
            elif isinstance(val, tuple) and val and dataclasses.is_dataclass(val[0]):
                changes[f.name] = tuple(leaf(x, prefix + (f.name, i)) for i, x in enumerate(val))
        if "rod" in changes and changes["rod"] >= 0.9 * changes["bore"]:
            changes["rod"] = changes["bore"] * float(rng.uniform(0.2, 0.8))
        return dataclasses.replace(obj, **changes)

    corners = []
    for c in car.corners:
        moved = dataclasses.replace(c, x=scale(c.x, ("x", c.x > 0), 0.7, 1.4) / 1.0,
                                    y=scale(c.y, ("y",), 0.7, 1.4))
        fields = {f: scale(getattr(c, f), ("corner", f)) for f in
                  ("unsprung_mass", "tyre_stiffness", "tyre_damping", "spring_stiffness",
                   "damper")}
        corners.append(dataclasses.replace(moved, **fields))
    body = leaf(car.body, ("body",))
    hyd = car.hydraulics
    if hyd is not None:
        cyl = tuple((n, leaf(c, ("cylinder",))) for n, c in hyd.cylinders)
        nets = tuple(dataclasses.replace(net, edges=tuple(dataclasses.replace(
            e, elements=tuple(leaf(x, ("edge", k, j)) for j, x in enumerate(e.elements)))
            for k, e in enumerate(net.edges)), taps=tuple(dataclasses.replace(
                t, branch=leaf(t.branch, ("tap", k))) for k, t in enumerate(net.taps)))
            for net in hyd.circuits)
        hyd = dataclasses.replace(hyd, fluid=leaf(hyd.fluid, ("fluid",)), cylinders=cyl,
                                  circuits=nets)
    return dataclasses.replace(car, name=name, body=body, corners=tuple(corners),
                               hydraulics=hyd)
