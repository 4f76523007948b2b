"""Vehicle parameters: frozen dataclasses in SI units, validated on creation.

The hierarchy mirrors the hardware::

    Vehicle
    ├── Body          sprung mass, roll inertia, strut spacing, track width
    ├── Corner left   unsprung mass, tyre, conventional spring and damper
    ├── Corner right
    └── Hydraulics    (None for a conventional car)
        ├── Fluid
        ├── Cylinder left, Cylinder right
        └── Circuit ...   port | element | element | ... | port
                          elements: Valve, Pipe, Branch (shunt to an Accumulator)

Every number is SI (kg, m, s, Pa, m^3); the docstrings give each unit.
Every constructor validates its fields and raises
:class:`~hisride.errors.ParameterError` naming the field, the value and what
is allowed.  :func:`hisride.load_vehicle` / :func:`hisride.save_vehicle`
(module :mod:`hisride.io`) read and write the same structure as TOML.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Union

from .errors import ParameterError

__all__ = [
    "Body", "Corner", "Fluid", "Cylinder", "Valve", "Pipe", "Accumulator",
    "Branch", "Port", "Circuit", "Hydraulics", "Vehicle",
    "FRICTION_MODELS", "SIDES", "CHAMBERS", "FIELD_UNITS",
]

FRICTION_MODELS = ("dissipative", "linear", "lossless")

#: SI unit of every numeric field, by field name.
FIELD_UNITS = {
    "mass": "kg", "roll_inertia": "kg m^2", "half_spacing": "m", "track_width": "m",
    "unsprung_mass": "kg", "tyre_stiffness": "N/m", "tyre_damping": "N s/m",
    "spring_stiffness": "N/m", "damper": "N s/m",
    "density": "kg/m^3", "viscosity": "m^2/s", "bulk_modulus": "Pa",
    "bore": "m", "rod": "m", "volume_lower": "m^3", "volume_upper": "m^3",
    "resistance": "Pa s/m^3", "length": "m", "diameter": "m",
    "gas_volume": "m^3", "pressure": "Pa", "polytropic_index": "-",
}
SIDES = ("left", "right")
CHAMBERS = ("lower", "upper")


def _number(obj, name: str, *, unit: str, positive: bool = True,
            allow_zero: bool = False) -> None:
    """Check that ``obj.name`` is a finite real number in range; store it as float."""
    value = getattr(obj, name)
    where = f"{type(obj).__name__}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(where, value, f"must be a real number [{unit}]")
    if not math.isfinite(value):
        raise ParameterError(where, value, f"must be finite [{unit}]")
    if positive and (value < 0 or (value == 0 and not allow_zero)):
        bound = ">= 0" if allow_zero else "> 0"
        raise ParameterError(where, value, f"must be {bound} [{unit}]")
    object.__setattr__(obj, name, float(value))


def _choice(obj, name: str, allowed: tuple[str, ...]) -> None:
    value = getattr(obj, name)
    if value not in allowed:
        raise ParameterError(f"{type(obj).__name__}.{name}", value,
                             f"must be one of {', '.join(map(repr, allowed))}")


def _instance(obj, name: str, cls) -> None:
    value = getattr(obj, name)
    if not isinstance(value, cls):
        names = cls.__name__ if isinstance(cls, type) else " or ".join(c.__name__ for c in cls)
        raise ParameterError(f"{type(obj).__name__}.{name}", value, f"must be a {names}")


@dataclass(frozen=True)
class Body:
    """The sprung mass of the roll-plane half-car.

    Attributes
    ----------
    mass : float
        Sprung mass m_s [kg].
    roll_inertia : float
        Roll moment of inertia I about the body's centre of mass [kg m^2].
    half_spacing : float
        Half the lateral distance between the two struts, b [m]; the left strut
        acts at y + b*theta, the right one at y - b*theta.
    track_width : float
        Lateral distance between the two tyre tracks on the road, B [m]; it sets
        the coherence of the two road inputs.
    """

    mass: float
    roll_inertia: float
    half_spacing: float
    track_width: float

    def __post_init__(self):
        _number(self, "mass", unit="kg")
        _number(self, "roll_inertia", unit="kg m^2")
        _number(self, "half_spacing", unit="m")
        _number(self, "track_width", unit="m")


@dataclass(frozen=True)
class Corner:
    """One wheel station: unsprung mass, tyre and the conventional strut elements.

    Attributes
    ----------
    unsprung_mass : float
        Unsprung (wheel) mass m_u [kg].
    tyre_stiffness : float
        Tyre vertical stiffness k_t [N/m].
    tyre_damping : float
        Tyre vertical damping c_t [N s/m], >= 0.
    spring_stiffness : float
        Conventional suspension spring k_s [N/m], >= 0 (in parallel with the
        hydraulic cylinder, if any).
    damper : float
        Conventional suspension damper c_s [N s/m], >= 0 (default 0: the HIS
        car's damping comes from its valves).
    """

    unsprung_mass: float
    tyre_stiffness: float
    tyre_damping: float
    spring_stiffness: float
    damper: float = 0.0

    def __post_init__(self):
        _number(self, "unsprung_mass", unit="kg")
        _number(self, "tyre_stiffness", unit="N/m")
        _number(self, "tyre_damping", unit="N s/m", allow_zero=True)
        _number(self, "spring_stiffness", unit="N/m", allow_zero=True)
        _number(self, "damper", unit="N s/m", allow_zero=True)


@dataclass(frozen=True)
class Fluid:
    """Hydraulic fluid, linearised about the mean operating point.

    Attributes
    ----------
    density : float
        Mass density rho [kg/m^3].
    viscosity : float
        Kinematic viscosity nu [m^2/s].
    bulk_modulus : float
        Effective bulk modulus beta [Pa] (fluid plus wall compliance).
    """

    density: float
    viscosity: float
    bulk_modulus: float

    def __post_init__(self):
        _number(self, "density", unit="kg/m^3")
        _number(self, "viscosity", unit="m^2/s")
        _number(self, "bulk_modulus", unit="Pa")

    @property
    def wave_speed(self) -> float:
        """Speed of sound c = sqrt(beta / rho) [m/s]."""
        return math.sqrt(self.bulk_modulus / self.density)

    @property
    def dynamic_viscosity(self) -> float:
        """Dynamic viscosity mu = rho * nu [Pa s]."""
        return self.density * self.viscosity


@dataclass(frozen=True)
class Cylinder:
    """Double-acting strut cylinder: barrel on the wheel, rod to the body.

    An extension e grows the full-bore (lower) chamber by A_p*e and shrinks the
    annulus (upper) chamber by A_a*e; the force on the body is
    A_p*p_lower - A_a*p_upper.

    Attributes
    ----------
    bore : float
        Piston (bore) diameter [m].
    rod : float
        Rod diameter [m], 0 < rod < bore.
    volume_lower : float
        Mean volume of the full-bore chamber [m^3].
    volume_upper : float
        Mean volume of the annulus chamber [m^3].
    """

    bore: float
    rod: float
    volume_lower: float
    volume_upper: float

    def __post_init__(self):
        _number(self, "bore", unit="m")
        _number(self, "rod", unit="m")
        _number(self, "volume_lower", unit="m^3")
        _number(self, "volume_upper", unit="m^3")
        if self.rod >= self.bore:
            raise ParameterError("Cylinder.rod", self.rod,
                                 f"must be smaller than the bore ({self.bore} m)")

    @property
    def area_lower(self) -> float:
        """Full-bore piston area A_p = pi bore^2 / 4 [m^2]."""
        return math.pi * self.bore ** 2 / 4

    @property
    def area_rod(self) -> float:
        """Rod area A_rod = pi rod^2 / 4 [m^2]."""
        return math.pi * self.rod ** 2 / 4

    @property
    def area_upper(self) -> float:
        """Annulus area A_a = A_p - A_rod [m^2]."""
        return self.area_lower - self.area_rod

    def area(self, chamber: str) -> float:
        """Effective area of ``chamber`` ("lower" or "upper") [m^2]."""
        return self.area_lower if chamber == "lower" else self.area_upper

    def volume(self, chamber: str) -> float:
        """Mean volume of ``chamber`` ("lower" or "upper") [m^3]."""
        return self.volume_lower if chamber == "lower" else self.volume_upper


@dataclass(frozen=True)
class Valve:
    """Series damper valve, linearised: Delta p = R q.

    Attributes
    ----------
    resistance : float
        Linear hydraulic resistance R [Pa s/m^3].
    """

    resistance: float

    def __post_init__(self):
        _number(self, "resistance", unit="Pa s/m^3")


@dataclass(frozen=True)
class Pipe:
    """A straight circular line of fluid.

    Attributes
    ----------
    length : float
        Length L [m].
    diameter : float
        Inner diameter d [m].
    friction : str
        ``"dissipative"`` (default: laminar flow with frequency-dependent
        friction, the exact Womersley velocity profile), ``"linear"`` (steady
        Poiseuille resistance 128 mu L / (pi d^4) plus the plug-flow inertance)
        or ``"lossless"``.
    """

    length: float
    diameter: float
    friction: str = "dissipative"

    def __post_init__(self):
        _number(self, "length", unit="m")
        _number(self, "diameter", unit="m")
        _choice(self, "friction", FRICTION_MODELS)

    @property
    def radius(self) -> float:
        """Inner radius r0 [m]."""
        return self.diameter / 2

    @property
    def area(self) -> float:
        """Bore area A = pi d^2 / 4 [m^2]."""
        return math.pi * self.diameter ** 2 / 4

    @property
    def volume(self) -> float:
        """Fluid volume A L [m^3]."""
        return self.area * self.length


@dataclass(frozen=True)
class Accumulator:
    """Gas-charged accumulator, linearised about its mean pressure.

    Attributes
    ----------
    gas_volume : float
        Gas volume at the mean pressure V_g [m^3].
    pressure : float
        Mean (absolute) pressure p_m [Pa].
    polytropic_index : float
        Polytropic index n [-], 1 (isothermal) to about 1.4 (adiabatic).
    """

    gas_volume: float
    pressure: float
    polytropic_index: float = 1.4

    def __post_init__(self):
        _number(self, "gas_volume", unit="m^3")
        _number(self, "pressure", unit="Pa")
        _number(self, "polytropic_index", unit="-")
        if not 1.0 <= self.polytropic_index <= 2.0:
            raise ParameterError("Accumulator.polytropic_index", self.polytropic_index,
                                 "must lie in [1, 2] (1 isothermal, 1.4 adiabatic air)")

    @property
    def capacitance(self) -> float:
        """Hydraulic capacitance C_a = V_g / (n p_m) [m^3/Pa]."""
        return self.gas_volume / (self.polytropic_index * self.pressure)


@dataclass(frozen=True)
class Branch:
    """A shunt branch from a junction of the circuit to a gas accumulator.

    Attributes
    ----------
    accumulator : Accumulator
        The accumulator that terminates the branch.
    elements : tuple of Valve or Pipe
        Series elements from the junction to the accumulator, typically one
        damper valve R_a.  May be empty.
    """

    accumulator: Accumulator
    elements: tuple = ()

    def __post_init__(self):
        _instance(self, "accumulator", Accumulator)
        object.__setattr__(self, "elements", tuple(self.elements))
        for i, element in enumerate(self.elements):
            if not isinstance(element, (Valve, Pipe)):
                raise ParameterError(f"Branch.elements[{i}]", element,
                                     "must be a Valve or a Pipe")


Element = Union[Valve, Pipe, Branch]


@dataclass(frozen=True)
class Port:
    """A circuit end: one chamber of one cylinder.

    Attributes
    ----------
    side : str
        ``"left"`` or ``"right"``.
    chamber : str
        ``"lower"`` (full bore) or ``"upper"`` (annulus).
    """

    side: str
    chamber: str

    def __post_init__(self):
        _choice(self, "side", SIDES)
        _choice(self, "chamber", CHAMBERS)

    def __str__(self) -> str:
        return f"{self.side}.{self.chamber}"

    @classmethod
    def parse(cls, text: str) -> "Port":
        """A port from ``"side.chamber"``, e.g. ``"left.lower"``."""
        if not isinstance(text, str) or text.count(".") != 1:
            raise ParameterError("Port", text, "must be 'side.chamber', e.g. 'left.lower'")
        side, chamber = text.split(".")
        return cls(side, chamber)


@dataclass(frozen=True)
class Circuit:
    """One closed fluid circuit: an ordered chain of elements between two ports.

    The chain runs from ``ports[0]`` to ``ports[1]``; each :class:`Branch`
    in it is a shunt to an accumulator at that junction.  The chamber
    compressibility V/beta at each port is added by the model, not listed here.

    Attributes
    ----------
    name : str
        A label (e.g. ``"A"``).
    ports : tuple of Port
        The two chambers the circuit joins.
    elements : tuple of Valve, Pipe or Branch
        The chain, at least one element.
    """

    name: str
    ports: tuple
    elements: tuple

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or not self.name.isprintable():
            raise ParameterError("Circuit.name", self.name, "must be a non-empty printable string")
        ports = tuple(Port.parse(p) if isinstance(p, str) else p for p in self.ports)
        if len(ports) != 2 or not all(isinstance(p, Port) for p in ports):
            raise ParameterError("Circuit.ports", self.ports, "must be two Ports")
        if ports[0] == ports[1]:
            raise ParameterError("Circuit.ports", self.ports, "must be two different chambers")
        object.__setattr__(self, "ports", ports)
        object.__setattr__(self, "elements", tuple(self.elements))
        if not self.elements:
            raise ParameterError("Circuit.elements", self.elements,
                                 "must hold at least one element (an empty circuit is not a circuit)")
        for i, element in enumerate(self.elements):
            if not isinstance(element, (Valve, Pipe, Branch)):
                raise ParameterError(f"Circuit.elements[{i}]", element,
                                     "must be a Valve, a Pipe or a Branch")


@dataclass(frozen=True)
class Hydraulics:
    """The interconnected hydraulic system.

    Attributes
    ----------
    fluid : Fluid
    cylinder_left, cylinder_right : Cylinder
    circuits : tuple of Circuit
        No chamber may belong to two circuits; a chamber in no circuit is
        taken as vented (it carries no pressure and adds no force).
    """

    fluid: Fluid
    cylinder_left: Cylinder
    cylinder_right: Cylinder
    circuits: tuple

    def __post_init__(self):
        _instance(self, "fluid", Fluid)
        _instance(self, "cylinder_left", Cylinder)
        _instance(self, "cylinder_right", Cylinder)
        object.__setattr__(self, "circuits", tuple(self.circuits))
        if not self.circuits:
            raise ParameterError("Hydraulics.circuits", self.circuits,
                                 "must hold at least one circuit")
        seen = {}
        for i, circuit in enumerate(self.circuits):
            if not isinstance(circuit, Circuit):
                raise ParameterError(f"Hydraulics.circuits[{i}]", circuit, "must be a Circuit")
            for port in circuit.ports:
                if port in seen:
                    raise ParameterError(f"Hydraulics.circuits[{i}].ports", str(port),
                                         f"chamber already used by circuit {seen[port]!r}")
                seen[port] = circuit.name

    def cylinder(self, side: str) -> Cylinder:
        """The cylinder on ``side`` ("left" or "right")."""
        return self.cylinder_left if side == "left" else self.cylinder_right

    def map_elements(self, func) -> "Hydraulics":
        """A copy with ``func(element)`` in place of every element of every circuit.

        ``func`` receives each top-level Valve, Pipe or Branch and returns its
        replacement (the element itself to keep it); the result is validated.

        Examples
        --------
        >>> import hisride
        >>> h = hisride.typical().hydraulics
        >>> thin = h.map_elements(lambda e: replace(e, diameter=0.01)
        ...                       if isinstance(e, Pipe) else e)
        >>> thin.circuits[0].elements[1].diameter
        0.01
        """
        circuits = tuple(replace(c, elements=tuple(func(e) for e in c.elements))
                         for c in self.circuits)
        return replace(self, circuits=circuits)


@dataclass(frozen=True)
class Vehicle:
    """A roll-plane half-car, with an HIS (``hydraulics``) or without (None).

    Attributes
    ----------
    name : str
    body : Body
    left, right : Corner
    hydraulics : Hydraulics or None
    """

    name: str
    body: Body
    left: Corner
    right: Corner
    hydraulics: Hydraulics | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or not self.name.isprintable():
            raise ParameterError("Vehicle.name", self.name, "must be a non-empty printable string")
        _instance(self, "body", Body)
        _instance(self, "left", Corner)
        _instance(self, "right", Corner)
        if self.hydraulics is not None:
            _instance(self, "hydraulics", Hydraulics)

    @property
    def is_his(self) -> bool:
        """True when the vehicle carries a hydraulic interconnection."""
        return self.hydraulics is not None

    def corner(self, side: str) -> Corner:
        """The wheel station on ``side``."""
        return self.left if side == "left" else self.right

    @property
    def is_symmetric(self) -> bool:
        """True when the car is its own left-right mirror image."""
        if self.left != self.right:
            return False
        h = self.hydraulics
        if h is None:
            return True
        if h.cylinder_left != h.cylinder_right:
            return False
        # An oriented chain: (port, elements..., port), equal to its reverse read backwards.
        def chains(circuits):
            out = set()
            for c in circuits:
                out.add((c.ports[0], c.elements, c.ports[1]))
                out.add((c.ports[1], c.elements[::-1], c.ports[0]))
            return out

        return chains(h.circuits) == chains(self.mirrored().hydraulics.circuits)

    def mirrored(self) -> "Vehicle":
        """The left-right mirror image: sides swapped, theta reversed."""
        h = self.hydraulics
        if h is not None:
            flip = {"left": "right", "right": "left"}
            circuits = tuple(replace(c, ports=tuple(Port(flip[p.side], p.chamber) for p in c.ports))
                             for c in h.circuits)
            h = Hydraulics(h.fluid, h.cylinder_right, h.cylinder_left, circuits)
        return Vehicle(f"{self.name}-mirrored", self.body, self.right, self.left, h)

    def conventional(self, stiffness: float, damping: float, name: str | None = None) -> "Vehicle":
        """A conventional car: same body, wheels and tyres, the struts replaced
        by a spring ``stiffness`` [N/m] and a damper ``damping`` [N s/m] per side."""
        corners = [replace(c, spring_stiffness=stiffness, damper=damping)
                   for c in (self.left, self.right)]
        return Vehicle(name or f"{self.name}-conventional", self.body, *corners, None)

