"""Derived quantities of a vehicle (what the numbers in a vehicle file add up
to), its parameters by their file paths, and checks the command line and the
report apply to every result before it is written."""

from __future__ import annotations

import dataclasses
import math

from .hydraulics.network import his_stiffness, total_capacitance
from .modes.equivalents import EQUIVALENTS
from .params import FIELD_UNITS, Branch, Port, Valve, Vehicle

__all__ = ["derived", "derived_unit", "parameter_rows", "DERIVED_UNITS", "EQUIVALENTS",
           "missing_equivalents", "with_missing", "non_finite"]

def derived(v: Vehicle) -> dict:
    """Derived quantities, SI units, as a flat JSON-ready dict.

    Keys: conventional static bounce and roll stiffness of the springs
    (``spring_bounce_stiffness`` [N/m] = k_sl + k_sr, ``spring_roll_stiffness``
    [N m/rad] = b^2 (k_sl + k_sr)); for an HIS car also the piston, annulus and
    rod areas [m^2] per side, each circuit's accumulator capacitance and total
    capacitance [m^3/Pa], and the static stiffness the HIS adds in bounce
    [N/m] and roll [N m/rad] (K_his(0), the quasi-static limit).

    Examples
    --------
    >>> import hisride
    >>> d = derived(hisride.typical())
    >>> round(d["his_roll_stiffness"])      # 2 b^2 (A_p + A_a)^2 / C
    34786
    """
    b = v.body.half_spacing
    ks = v.left.spring_stiffness + v.right.spring_stiffness
    out = {"spring_bounce_stiffness": ks, "spring_roll_stiffness": b ** 2 * ks}
    h = v.hydraulics
    if h is None:
        return out
    for side in ("left", "right"):
        cyl = h.cylinder(side)
        out[f"area_lower_{side}"] = cyl.area_lower
        out[f"area_upper_{side}"] = cyl.area_upper
        out[f"area_rod_{side}"] = cyl.area_rod
    for c in h.circuits:
        acc = sum(e.accumulator.capacitance for e in c.elements if isinstance(e, Branch))
        out[f"circuit_{c.name}_accumulator_capacitance"] = acc
        out[f"circuit_{c.name}_total_capacitance"] = total_capacitance(c, h)
    k0 = his_stiffness(h, b, [0.0])[0].real
    out["his_bounce_stiffness"] = float(k0[2, 2])
    out["his_roll_stiffness"] = float(k0[3, 3])
    out["his_bounce_roll_coupling"] = float(k0[2, 3])
    if ks:
        out["roll_stiffness_ratio_his_to_springs"] = float(k0[3, 3] / (b ** 2 * ks))
    return out


#: SI units of the :func:`derived` quantities, by key prefix.
DERIVED_UNITS = {"spring_bounce_stiffness": "N/m", "spring_roll_stiffness": "N m/rad",
                 "area_": "m^2", "circuit_": "m^3/Pa", "his_bounce_stiffness": "N/m",
                 "his_roll_stiffness": "N m/rad", "his_bounce_roll_coupling": "N/rad",
                 "roll_stiffness_ratio": "-"}


def derived_unit(key: str) -> str:
    """The SI unit of a :func:`derived` key."""
    return next((u for k, u in DERIVED_UNITS.items() if key.startswith(k)), "")


def parameter_rows(v: Vehicle) -> list[tuple[str, str, str]]:
    """(dotted path, value, SI unit) of every parameter of ``v``, in file order.

    The paths are those of the vehicle file and of :class:`ParameterError`
    messages: ``hydraulics.cylinders.left.bore``,
    ``hydraulics.circuits[0].elements[1].type`` (the element's kind, as in the
    file), ``hydraulics.circuits[0].elements[1].length``.

    Examples
    --------
    >>> import hisride
    >>> rows = dict((k, val) for k, val, _ in parameter_rows(hisride.typical()))
    >>> rows["hydraulics.cylinders.left.bore"], rows["hydraulics.circuits[0].elements[1].type"]
    ('0.05', 'pipe')
    """
    rows = [("name", v.name, "")]

    def walk(prefix, obj):
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            # None: an optional field not given; init=False: derived (an orifice's R_0 copy)
            if isinstance(val, Port) or val is None or not f.init:
                continue
            if dataclasses.is_dataclass(val):
                walk(f"{prefix}{f.name}.", val)
            elif isinstance(val, tuple):
                if f.name == "ports":
                    rows.append((f"{prefix}ports", " <-> ".join(map(str, val)), ""))
                    continue
                for i, item in enumerate(val):
                    item_prefix = f"{prefix}{f.name}[{i}]."
                    if f.name == "elements":
                        kind = "valve" if isinstance(item, Valve) else type(item).__name__.lower()
                        rows.append((f"{item_prefix}type", kind, ""))
                    walk(item_prefix, item)
            elif isinstance(val, float):
                rows.append((f"{prefix}{f.name}", f"{val:.6g}", FIELD_UNITS.get(f.name, "")))
            else:
                rows.append((f"{prefix}{f.name}", str(val), ""))

    for part in ("body", "left", "right"):
        walk(f"{part}.", getattr(v, part))
    h = v.hydraulics
    if h is not None:
        # The file's layout, not the dataclass's: [hydraulics.cylinders.left]
        walk("hydraulics.fluid.", h.fluid)
        walk("hydraulics.cylinders.left.", h.cylinder_left)
        walk("hydraulics.cylinders.right.", h.cylinder_right)
        for i, c in enumerate(h.circuits):
            walk(f"hydraulics.circuits[{i}].", c)
    return rows


def missing_equivalents(fl) -> dict:
    """{name: one-line reason} of the equivalent cars a fleet lacks.

    Parameters
    ----------
    fl : hisride.Fleet
        A fleet whose ``equivalent_bounce`` / ``equivalent_roll`` may be
        None (an equivalent that cannot exist); the reasons are its
        ``errors``.
    """
    errors = fl.errors
    return {n: errors.get(n, "it could not be built") for n in EQUIVALENTS
            if getattr(fl, n) is None}


def with_missing(per_vehicle: dict, missing: dict) -> dict:
    """A JSON dict keyed by vehicle with each missing equivalent added as ``null``
    and its reason as ``"<name>_error"`` (the form of every ``--json`` output).

    >>> with_missing({"his": 1.0}, {"equivalent_roll": "k_e < 0"})
    {'his': 1.0, 'equivalent_roll': None, 'equivalent_roll_error': 'k_e < 0'}
    """
    out = dict(per_vehicle)
    for name, why in missing.items():
        out[name] = None
        out[f"{name}_error"] = why
    return out


def non_finite(obj, path: str = "") -> str | None:
    """The dotted key path of the first NaN or infinity in a JSON-like tree, or None.

    Dicts are walked by key, lists and tuples by index (``a.b[2].c``);
    ``None``, strings and booleans are not numbers and pass.

    Examples
    --------
    >>> non_finite({"his": {"10": {"x": 1.0, "y": float("nan")}}})
    'his.10.y'
    >>> non_finite({"f": [1.0, float("inf")]}), non_finite({"band": [0, None]})
    ('f[1]', None)
    """
    stack = [(path, obj)]
    while stack:
        where, item = stack.pop()
        if isinstance(item, dict):
            stack.extend(reversed([(f"{where}.{k}" if where else str(k), val)
                                   for k, val in item.items()]))
        elif isinstance(item, (list, tuple)):
            stack.extend(reversed([(f"{where}[{i}]", val) for i, val in enumerate(item)]))
        elif isinstance(item, complex):
            if not (math.isfinite(item.real) and math.isfinite(item.imag)):
                return where
        elif isinstance(item, (float, int)) and not isinstance(item, bool):
            if not math.isfinite(item):
                return where
        elif hasattr(item, "dtype") and getattr(item, "dtype").kind in "fc":   # numpy
            import numpy as np
            if not np.all(np.isfinite(item)):
                flat = np.ravel(item)
                bad = int(np.argmin(np.isfinite(flat)))
                return f"{where}[{bad}]" if np.ndim(item) else where
    return None
