"""Derived quantities of a vehicle: what the numbers in a vehicle file add up to."""

from __future__ import annotations

import dataclasses

from .hydraulics.network import his_stiffness, total_capacitance
from .params import FIELD_UNITS, Branch, Port, Vehicle

__all__ = ["derived", "derived_unit", "parameter_rows", "DERIVED_UNITS"]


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
    """(dotted name, value, SI unit) of every parameter of ``v``, in file order."""
    rows = [("name", v.name, "")]

    def walk(prefix, obj):
        for f in dataclasses.fields(obj):
            val = getattr(obj, f.name)
            if isinstance(val, Port):
                continue
            if dataclasses.is_dataclass(val):
                walk(f"{prefix}{f.name}.", val)
            elif isinstance(val, tuple):
                if f.name == "ports":
                    rows.append((f"{prefix}ports", " <-> ".join(map(str, val)), ""))
                    continue
                for i, item in enumerate(val):
                    kind = f" ({type(item).__name__.lower()})" if f.name == "elements" else ""
                    walk(f"{prefix}{f.name}[{i}]{kind}.", item)
            elif isinstance(val, float):
                rows.append((f"{prefix}{f.name}", f"{val:.6g}", FIELD_UNITS.get(f.name, "")))
            else:
                rows.append((f"{prefix}{f.name}", str(val), ""))

    for part in ("body", "left", "right"):
        walk(f"{part}.", getattr(v, part))
    if v.hydraulics is not None:
        walk("hydraulics.", v.hydraulics)
    return rows
