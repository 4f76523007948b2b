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

Plausibility bounds
-------------------
Every number must be a finite real (``bool`` is not a number) within the
closed range below (machine-readable: :data:`FIELD_BOUNDS`).  The ranges hold
the canonical car (``hisride/presets/typical.toml``; ``pitch_inertia`` from the
full car ``full_car_roll_his.toml``) with any parameter scaled
anywhere from 0.01 to 100 times, with room to spare, and reject values no car
can have and that would overflow the models' numerics (a 1e300 m pipe, a
1e-6 kg body).  The polytropic index keeps its physical range instead.

==================  ==========  =======  =======  =============
field               unit        min      max      canonical
==================  ==========  =======  =======  =============
mass                kg          1e-3     1e6      600
roll_inertia        kg m^2      1e-6     1e8      250
pitch_inertia       kg m^2      1e-6     1e8      1920
half_spacing        m           1e-3     1e3      0.75
track_width         m           1e-3     1e3      1.5
unsprung_mass       kg          1e-3     1e6      45
tyre_stiffness      N/m         1        1e14     1.5e5
tyre_damping        N s/m       0        1e12     100
spring_stiffness    N/m         0        1e14     1.6e4
damper              N s/m       0        1e12     0
density             kg/m^3      1e-2     1e6      870
viscosity           m^2/s       1e-9     10       3e-5
bulk_modulus        Pa          1e3      1e13     1.5e9
bore                m           1e-4     10       0.05
rod                 m           1e-5     10       0.025
volume_lower        m^3         1e-9     10       2e-4
volume_upper        m^3         1e-9     10       1.5e-4
resistance          Pa s/m^3    1        1e15     1.5e8, 1.2e8
length              m           1e-4     1e3      1
diameter            m           1e-5     10       0.025
gas_volume          m^3         1e-9     10       8e-4
pressure            Pa          1e2      1e10     1.5e6
polytropic_index    -           1        2        1.4
cg_height           m           1e-3     100      0.55
yaw_inertia         kg m^2      1e-6     1e8      2300
roll_centre_height  m           -10      10       0.05
cornering_stiffness N/rad       1        1e8      6e4
load_sensitivity    1/N         0        1e-2     1e-4
unsprung_cg_height  m           0        100      0.3
laminar_resistance  Pa s/m^3    1        1e15     1.5e8
coefficient         Pa s^2/m^6  1        1e24     1e12
discharge_coefficient -         0.01     1        0.7
area                m^2         1e-10    1        3e-5
precharge_pressure  Pa          1e2      1e10     9e5
precharge_volume    m^3         1e-9     10       1.15e-3
linearisation_flow  m^3/s       0        1        3e-5
==================  ==========  =======  =======  =============

The last six (handling) are optional (``None``: not given; canonical values
from the full-car presets); only the handling analyses
(:mod:`hisride.handling`) read them, so they never change a ride number.

The last seven (nonlinear elements, issue 15) are optional too: an orifice
valve (:class:`OrificeValve`: ``laminar_resistance`` R_0 and either the
orifice ``coefficient`` K or a ``discharge_coefficient`` Cd with an
``area`` A, K = rho / (2 Cd^2 A^2), and optionally the RMS
``linearisation_flow`` its linear models assume) and an accumulator's precharge
(:class:`Accumulator` ``precharge_pressure`` p_0 and ``precharge_volume``
V_0, in place of ``gas_volume``); canonical values from
:func:`hisride.nonlinear.example_car`.  The discharge coefficient keeps its
physical range.  A cylinder may also be ``stroke_dependent`` (a bool: its
chambers hold V_0 + A e in the nonlinear model).  Every linear model of such
a car is its linearisation about the static equilibrium: an orifice is the
linear valve R_0 (zero mean flow; R_0 + sqrt(8/pi) K sigma_Q with a
``linearisation_flow`` sigma_Q), a precharged accumulator has the gas
volume V_m = V_0 (p_0 / p_m)^(1/n) at the static pressure p_m, and a
stroke-dependent chamber its volume V_0 at e = 0.

Relations checked as well: rod < bore; the two ports of a circuit differ and
no chamber belongs to two circuits (so there are at most two circuits);
circuit names are unique, also after :func:`safe_name`; a chain holds at most
:data:`MAX_ELEMENTS` elements.  The strut half-spacing b and the track width
B share one range but no ratio is imposed (parameter sweeps vary them
independently).

Names (the vehicle's and each circuit's) are non-empty printable strings of
at most :data:`MAX_NAME_LENGTH` characters; :func:`safe_name` turns one into
an identifier python-control accepts as a system or signal name.
"""

from __future__ import annotations

import math
import numbers
import re
from dataclasses import dataclass, field, replace
from typing import Union

from .errors import ParameterError

__all__ = [
    "Body", "Corner", "Fluid", "Cylinder", "Valve", "OrificeValve", "Pipe", "Accumulator",
    "Branch", "Port", "Circuit", "Hydraulics", "Vehicle",
    "FRICTION_MODELS", "SIDES", "CHAMBERS", "FIELD_UNITS", "FIELD_BOUNDS",
    "MAX_NAME_LENGTH", "MAX_ELEMENTS", "safe_name",
]

FRICTION_MODELS = ("dissipative", "linear", "lossless")

#: SI unit of every numeric field, by field name.
FIELD_UNITS = {
    "mass": "kg", "roll_inertia": "kg m^2", "pitch_inertia": "kg m^2",
    "half_spacing": "m", "track_width": "m",
    "unsprung_mass": "kg", "tyre_stiffness": "N/m", "tyre_damping": "N s/m",
    "spring_stiffness": "N/m", "damper": "N s/m",
    "density": "kg/m^3", "viscosity": "m^2/s", "bulk_modulus": "Pa",
    "bore": "m", "rod": "m", "volume_lower": "m^3", "volume_upper": "m^3",
    "resistance": "Pa s/m^3", "length": "m", "diameter": "m",
    "gas_volume": "m^3", "pressure": "Pa", "polytropic_index": "-",
    "cg_height": "m", "yaw_inertia": "kg m^2", "roll_centre_height": "m",
    "cornering_stiffness": "N/rad", "load_sensitivity": "1/N", "unsprung_cg_height": "m",
    "laminar_resistance": "Pa s/m^3", "coefficient": "Pa s^2/m^6", "discharge_coefficient": "-",
    "area": "m^2", "precharge_pressure": "Pa", "precharge_volume": "m^3",
    "linearisation_flow": "m^3/s",
}

#: Closed plausibility range (min, max) of every numeric field, in the unit
#: of :data:`FIELD_UNITS`; a min of 0 means zero is allowed.  See the table in
#: the module docstring.
FIELD_BOUNDS = {
    "mass": (1e-3, 1e6), "roll_inertia": (1e-6, 1e8), "pitch_inertia": (1e-6, 1e8),
    "half_spacing": (1e-3, 1e3), "track_width": (1e-3, 1e3),
    "unsprung_mass": (1e-3, 1e6), "tyre_stiffness": (1.0, 1e14),
    "tyre_damping": (0.0, 1e12), "spring_stiffness": (0.0, 1e14), "damper": (0.0, 1e12),
    "density": (1e-2, 1e6), "viscosity": (1e-9, 10.0), "bulk_modulus": (1e3, 1e13),
    "bore": (1e-4, 10.0), "rod": (1e-5, 10.0),
    "volume_lower": (1e-9, 10.0), "volume_upper": (1e-9, 10.0),
    "resistance": (1.0, 1e15), "length": (1e-4, 1e3), "diameter": (1e-5, 10.0),
    "gas_volume": (1e-9, 10.0), "pressure": (1e2, 1e10), "polytropic_index": (1.0, 2.0),
    "cg_height": (1e-3, 100.0), "yaw_inertia": (1e-6, 1e8), "roll_centre_height": (-10.0, 10.0),
    "cornering_stiffness": (1.0, 1e8), "load_sensitivity": (0.0, 1e-2),
    "unsprung_cg_height": (0.0, 100.0),
    "laminar_resistance": (1.0, 1e15), "coefficient": (1.0, 1e24),
    "discharge_coefficient": (0.01, 1.0), "area": (1e-10, 1.0),
    "precharge_pressure": (1e2, 1e10), "precharge_volume": (1e-9, 10.0),
    "linearisation_flow": (0.0, 1.0),
}

#: The optional handling fields of a body and of a corner (``None``: not given).
BODY_HANDLING_FIELDS = ("cg_height", "yaw_inertia")
CORNER_HANDLING_FIELDS = ("roll_centre_height", "cornering_stiffness", "load_sensitivity",
                          "unsprung_cg_height")


def _optional(obj, names) -> None:
    """Check each of ``names`` on ``obj`` that is not None (see :func:`_number`)."""
    for name in names:
        if getattr(obj, name) is not None:
            _number(obj, name)

_BOUND_NOTES = {"polytropic_index": " (1 isothermal, 1.4 adiabatic air)",
                "discharge_coefficient": " (an orifice's Cd, at most 1)"}

#: Longest vehicle or circuit name [characters].
MAX_NAME_LENGTH = 64
#: Most elements in one chain (a circuit's, or a branch's) [-].
MAX_ELEMENTS = 100

SIDES = ("left", "right")
CHAMBERS = ("lower", "upper")
_PORT_TEXT = ("must be a Port or 'side.chamber' (side 'left' or 'right', chamber "
              "'lower' or 'upper'), e.g. 'left.lower'")


def _shown(value):
    """``value``, or a stand-in when Python cannot ``repr`` it (an int of >4300 digits)."""
    try:
        repr(value)
    except ValueError:
        return f"<{type(value).__name__} too long to print>"
    return value


def _range_text(name: str, unit: str) -> str:
    lo, hi = FIELD_BOUNDS[name]
    unit = "(dimensionless)" if unit == "-" else unit
    return f"must be a finite number in [{lo:g}, {hi:g}] {unit}{_BOUND_NOTES.get(name, '')}"


def _number(obj, name: str, *, unit: str | None = None, positive: bool = True,
            allow_zero: bool = False) -> None:
    """Check that ``obj.name`` is a finite real number in range; store it as float.

    The range is :data:`FIELD_BOUNDS` ``[name]`` when the field is listed
    there (``positive`` and ``allow_zero`` are then ignored); otherwise
    ``> 0`` (``>= 0`` with ``allow_zero``; any finite number when not
    ``positive``).  ``unit`` defaults to :data:`FIELD_UNITS` ``[name]``.
    """
    unit = FIELD_UNITS[name] if unit is None else unit
    value = getattr(obj, name)
    where = f"{type(obj).__name__}.{name}"
    if name in FIELD_BOUNDS:
        allowed = _range_text(name, unit)
    elif positive:
        allowed = f"must be a finite number {'>= 0' if allow_zero else '> 0'} [{unit}]"
    else:
        allowed = f"must be a finite number [{unit}]"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(where, _shown(value), f"{allowed}, not a {type(value).__name__}")
    try:
        x = float(value)
    except (OverflowError, ValueError, TypeError):
        raise ParameterError(where, _shown(value), allowed) from None
    if not math.isfinite(x):
        raise ParameterError(where, value, allowed)
    if name in FIELD_BOUNDS:
        lo, hi = FIELD_BOUNDS[name]
        ok = lo <= x <= hi
    else:
        ok = not positive or x > 0 or (x == 0 and allow_zero)
    if not ok:
        raise ParameterError(where, value, allowed)
    object.__setattr__(obj, name, x)


def _choice(obj, name: str, allowed: tuple[str, ...]) -> None:
    value = getattr(obj, name)
    if not isinstance(value, str) or value not in allowed:
        raise ParameterError(f"{type(obj).__name__}.{name}", _shown(value),
                             f"must be one of {', '.join(map(repr, allowed))}")


def _instance(obj, name: str, cls) -> None:
    value = getattr(obj, name)
    if not isinstance(value, cls):
        names = cls.__name__ if isinstance(cls, type) else " or ".join(c.__name__ for c in cls)
        raise ParameterError(f"{type(obj).__name__}.{name}", _shown(value), f"must be a {names}")


def _sequence(obj, name: str, what: str, limit: int | None = None) -> tuple:
    """``obj.name`` as a tuple, stored back; a ParameterError unless it is a
    sequence (not a string or mapping) of at most ``limit`` items."""
    value = getattr(obj, name)
    where = f"{type(obj).__name__}.{name}"
    if isinstance(value, (str, bytes, dict)):
        raise ParameterError(where, value, f"must be a sequence of {what}")
    try:
        items = tuple(value)
    except TypeError:
        raise ParameterError(where, _shown(value), f"must be a sequence of {what}") from None
    if limit is not None and len(items) > limit:
        raise ParameterError(where, f"<{len(items)} items>", f"must hold at most {limit} {what}")
    object.__setattr__(obj, name, items)
    return items


def _check_name(where: str, value) -> None:
    """A ParameterError unless ``value`` is a usable name (see :data:`MAX_NAME_LENGTH`)."""
    allowed = f"must be a non-empty printable string of at most {MAX_NAME_LENGTH} characters"
    if not isinstance(value, str) or not value or not value.isprintable():
        raise ParameterError(where, _shown(value), allowed)
    if len(value) > MAX_NAME_LENGTH:
        raise ParameterError(where, value[:MAX_NAME_LENGTH] + "...", allowed)


_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


def safe_name(text: str) -> str:
    """An identifier for ``text`` that python-control accepts as a system or signal name.

    Letters, digits, ``_`` and ``-`` are kept (ASCII only); every other
    character becomes ``_`` (python-control rejects ``.`` in names and parses
    ``sys.signal``, ``-signal`` and ``signal[i]`` in connection specs).  A
    leading ``-`` (python-control's sign prefix) is preceded by ``_``, and
    the result is never empty.

    Parameters
    ----------
    text : str
        Any name, e.g. a :class:`Vehicle` or :class:`Circuit` name.

    Returns
    -------
    str
        Matches ``[A-Za-z0-9_][A-Za-z0-9_-]*``.

    Raises
    ------
    ParameterError
        If ``text`` is not a string.

    Examples
    --------
    >>> safe_name("car v1.2")
    'car_v1_2'
    >>> safe_name("-x")
    '_-x'
    """
    if not isinstance(text, str):
        raise ParameterError("name", text, "must be a string")
    out = _UNSAFE.sub("_", text)
    if not out or out[0] == "-":
        out = "_" + out
    return out


def _suffixed(name: str, suffix: str) -> str:
    """``name + suffix``, ``name`` shortened to keep within :data:`MAX_NAME_LENGTH`."""
    return name[:MAX_NAME_LENGTH - len(suffix)] + suffix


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
    cg_height : float or None
        Height of the body's centre of mass above the ground h [m]; needed by
        the handling analyses only (:mod:`hisride.handling`).
    yaw_inertia : float or None
        Yaw moment of inertia of the whole car about z through the CG
        [kg m^2] (handling; a half-car has no yaw model).
    """

    mass: float
    roll_inertia: float
    half_spacing: float
    track_width: float
    cg_height: float | None = None
    yaw_inertia: float | None = None

    def __post_init__(self):
        _number(self, "mass")
        _number(self, "roll_inertia")
        _number(self, "half_spacing")
        _number(self, "track_width")
        _optional(self, BODY_HANDLING_FIELDS)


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
    roll_centre_height, cornering_stiffness, load_sensitivity, unsprung_cg_height
        Optional handling data (:class:`hisride.car.CarCorner` documents them);
        ``None`` is not given.
    """

    unsprung_mass: float
    tyre_stiffness: float
    tyre_damping: float
    spring_stiffness: float
    damper: float = 0.0
    roll_centre_height: float | None = None
    cornering_stiffness: float | None = None
    load_sensitivity: float | None = None
    unsprung_cg_height: float | None = None

    def __post_init__(self):
        _number(self, "unsprung_mass")
        _number(self, "tyre_stiffness")
        _number(self, "tyre_damping")
        _number(self, "spring_stiffness")
        _number(self, "damper")
        _optional(self, CORNER_HANDLING_FIELDS)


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
        _number(self, "density")
        _number(self, "viscosity")
        _number(self, "bulk_modulus")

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
    stroke_dependent : bool or None
        None (not given, default) or False: the chambers keep their mean volumes.  True: in the
        nonlinear model (:mod:`hisride.nonlinear`) they hold V_0 + A_p e and
        V_0 - A_a e, so their stiffness beta / V changes with stroke; every
        linear model uses V_0 (the linearisation at e = 0).
    """

    bore: float
    rod: float
    volume_lower: float
    volume_upper: float
    stroke_dependent: bool | None = None

    def __post_init__(self):
        _number(self, "bore")
        _number(self, "rod")
        _number(self, "volume_lower")
        _number(self, "volume_upper")
        if self.stroke_dependent is not None and not isinstance(self.stroke_dependent, bool):
            raise ParameterError("Cylinder.stroke_dependent", _shown(self.stroke_dependent),
                                 "must be true or false")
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

    #: The valve's flow law in the vehicle file (``kind = ...``).
    kind = "linear"

    def __post_init__(self):
        _number(self, "resistance")

    @property
    def is_linear(self) -> bool:
        """True for the linear valve (every model treats it alike)."""
        return True

    def scaled(self, factor: float) -> "Valve":
        """The valve with its pressure drop at every flow times ``factor``."""
        return replace(self, resistance=self.resistance * factor)


@dataclass(frozen=True)
class OrificeValve(Valve):
    """Orifice damper valve: Delta p = R_0 q + K q |q|.

    Give either ``coefficient`` K or both ``discharge_coefficient`` Cd and
    ``area`` A (then K = rho / (2 Cd^2 A^2), rho the fluid density:
    :meth:`orifice_coefficient`).  Every linear model sees the valve
    linearised, ``resistance`` (derived, not an argument): at zero mean flow
    R_0, or with a ``linearisation_flow`` sigma_Q the statistical
    (equivalent) linearisation of a zero-mean Gaussian flow of RMS sigma_Q,

        R_eq = R_0 + sqrt(8 / pi) K sigma_Q,

    the R minimising E[(R_0 Q + K Q |Q| - R Q)^2] (E[|Q|^3] = sqrt(8/pi)
    sigma^3; :func:`hisride.nonlinear.equivalent_linear` finds the sigma_Q
    of a road).  :mod:`hisride.nonlinear` always uses the full law.

    Attributes
    ----------
    laminar_resistance : float
        R_0 [Pa s/m^3], > 0: keeps the flow law smooth (Lipschitz) at q = 0
        and is the valve's linearisation.
    coefficient : float or None
        Orifice coefficient K [Pa s^2/m^6].
    discharge_coefficient : float or None
        Cd [-] of the orifice, with ``area``.
    area : float or None
        Orifice flow area A [m^2], with ``discharge_coefficient``.
    linearisation_flow : float or None
        RMS flow sigma_Q [m^3/s] the linear models assume (None: 0); needs
        the ``coefficient`` (K must not depend on the fluid).
    resistance : float
        The linearised resistance [Pa s/m^3] (read-only, derived, above).
    """

    resistance: float = field(init=False, default=0.0)
    laminar_resistance: float = 0.0
    coefficient: float | None = None
    discharge_coefficient: float | None = None
    area: float | None = None
    linearisation_flow: float | None = None

    kind = "orifice"

    def __post_init__(self):
        _number(self, "laminar_resistance")
        _optional(self, ("coefficient", "discharge_coefficient", "area", "linearisation_flow"))
        given = self.coefficient is not None
        geometric = (self.discharge_coefficient is not None, self.area is not None)
        if given and any(geometric):
            raise ParameterError("OrificeValve.coefficient", self.coefficient,
                                 "give either the coefficient or the discharge_coefficient "
                                 "and area, not both")
        if not given and not all(geometric):
            missing = "area" if geometric[0] else "discharge_coefficient"
            raise ParameterError(f"OrificeValve.{missing}", None,
                                 "missing: an orifice needs its coefficient, or both its "
                                 "discharge_coefficient and area")
        r = self.laminar_resistance
        if self.linearisation_flow is not None:
            if not given:
                raise ParameterError("OrificeValve.linearisation_flow", self.linearisation_flow,
                                     "needs the orifice's coefficient K (with a "
                                     "discharge_coefficient and area K depends on the fluid)")
            r += math.sqrt(8 / math.pi) * self.coefficient * self.linearisation_flow
        object.__setattr__(self, "resistance", r)

    @property
    def is_linear(self) -> bool:
        return False

    def scaled(self, factor: float) -> "OrificeValve":
        """The valve with its pressure drop at every flow times ``factor``
        (R_0 and K scaled; a geometric orifice's area by 1/sqrt(factor))."""
        if self.coefficient is not None:
            return replace(self, laminar_resistance=self.laminar_resistance * factor,
                           coefficient=self.coefficient * factor)
        return replace(self, laminar_resistance=self.laminar_resistance * factor,
                       area=self.area / math.sqrt(factor))

    def orifice_coefficient(self, density: float) -> float:
        """K [Pa s^2/m^6]: the given coefficient, or rho / (2 Cd^2 A^2)."""
        if self.coefficient is not None:
            return self.coefficient
        return density / (2 * self.discharge_coefficient ** 2 * self.area ** 2)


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
        _number(self, "length")
        _number(self, "diameter")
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

    Either the gas volume at the mean pressure is given (``gas_volume``: a
    linear capacitance in every model), or the precharge (``precharge_pressure``
    p_0 and ``precharge_volume`` V_0, ``gas_volume`` None): the gas then
    follows p V^n = p_0 V_0^n, its volume at the static pressure is
    V_m = V_0 (p_0 / p_m)^(1/n) (:attr:`mean_gas_volume`) and the nonlinear
    model (:mod:`hisride.nonlinear`) uses the full gas law.

    Attributes
    ----------
    gas_volume : float or None
        Gas volume at the mean pressure V_g [m^3] (None with a precharge).
    pressure : float
        Mean (absolute, static circuit) pressure p_m [Pa].
    polytropic_index : float
        Polytropic index n [-], 1 (isothermal) to about 1.4 (adiabatic).
    precharge_pressure : float or None
        Gas precharge pressure p_0 [Pa] (absolute), at most p_m.
    precharge_volume : float or None
        Gas volume at the precharge V_0 [m^3] (the shell's gas volume).
    """

    gas_volume: float | None
    pressure: float
    polytropic_index: float = 1.4
    precharge_pressure: float | None = None
    precharge_volume: float | None = None

    def __post_init__(self):
        pre = (self.precharge_pressure is not None, self.precharge_volume is not None)
        if self.gas_volume is not None or not any(pre):
            _number(self, "gas_volume")
        _number(self, "pressure")
        _number(self, "polytropic_index")
        _optional(self, ("precharge_pressure", "precharge_volume"))
        if any(pre):
            if self.gas_volume is not None:
                raise ParameterError("Accumulator.gas_volume", self.gas_volume,
                                     "give either the gas_volume or the precharge "
                                     "(precharge_pressure and precharge_volume), not both")
            if not all(pre):
                missing = "precharge_volume" if pre[0] else "precharge_pressure"
                raise ParameterError(f"Accumulator.{missing}", None,
                                     "missing: a precharge needs its pressure and its volume")
            if self.precharge_pressure > self.pressure:
                raise ParameterError("Accumulator.precharge_pressure", self.precharge_pressure,
                                     f"must be at most the static pressure ({self.pressure:g} Pa)")

    @property
    def is_precharged(self) -> bool:
        """True when the gas law is given by a precharge (nonlinear in :mod:`hisride.nonlinear`)."""
        return self.gas_volume is None

    @property
    def mean_gas_volume(self) -> float:
        """Gas volume at the mean pressure V_m [m^3]: ``gas_volume``, or
        V_0 (p_0 / p_m)^(1/n) from the precharge."""
        if self.gas_volume is not None:
            return self.gas_volume
        return self.precharge_volume * (self.precharge_pressure / self.pressure) \
            ** (1.0 / self.polytropic_index)

    @property
    def capacitance(self) -> float:
        """Hydraulic capacitance C_a = V_m / (n p_m) [m^3/Pa]."""
        return self.mean_gas_volume / (self.polytropic_index * self.pressure)


@dataclass(frozen=True)
class Branch:
    """A shunt branch from a junction of the circuit to a gas accumulator.

    Attributes
    ----------
    accumulator : Accumulator
        The accumulator that terminates the branch.
    elements : tuple of Valve or Pipe
        Series elements from the junction to the accumulator, typically one
        damper valve R_a.  May be empty; at most :data:`MAX_ELEMENTS`.
    """

    accumulator: Accumulator
    elements: tuple = ()

    def __post_init__(self):
        _instance(self, "accumulator", Accumulator)
        _sequence(self, "elements", "Valves and Pipes", MAX_ELEMENTS)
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
        A label (e.g. ``"A"``): printable, at most :data:`MAX_NAME_LENGTH`
        characters, unique within its :class:`Hydraulics`.
    ports : tuple of Port
        The two chambers the circuit joins (``Port`` or ``"side.chamber"``).
    elements : tuple of Valve, Pipe or Branch
        The chain, 1 to :data:`MAX_ELEMENTS` elements.
    """

    name: str
    ports: tuple
    elements: tuple

    def __post_init__(self):
        _check_name("Circuit.name", self.name)
        given = self.ports
        ports = _sequence(self, "ports", "two Ports")
        if len(ports) != 2:
            raise ParameterError("Circuit.ports", given, "must be two Ports")
        parsed = []
        for i, port in enumerate(ports):
            try:
                port = Port.parse(port) if isinstance(port, str) else port
            except ParameterError:
                port = None
            if not isinstance(port, Port):
                raise ParameterError(f"Circuit.ports[{i}]", ports[i], _PORT_TEXT)
            parsed.append(port)
        ports = tuple(parsed)
        if ports[0] == ports[1]:
            raise ParameterError("Circuit.ports", given, "must be two different chambers")
        object.__setattr__(self, "ports", ports)
        _sequence(self, "elements", "Valves, Pipes and Branches", MAX_ELEMENTS)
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
        taken as vented (it carries no pressure and adds no force).  Names
        are unique, also after :func:`safe_name` (the models name their
        states and signals by it).
    """

    fluid: Fluid
    cylinder_left: Cylinder
    cylinder_right: Cylinder
    circuits: tuple

    def __post_init__(self):
        _instance(self, "fluid", Fluid)
        _instance(self, "cylinder_left", Cylinder)
        _instance(self, "cylinder_right", Cylinder)
        _sequence(self, "circuits", "Circuits")
        if not self.circuits:
            raise ParameterError("Hydraulics.circuits", self.circuits,
                                 "must hold at least one circuit")
        seen, names = {}, {}
        for i, circuit in enumerate(self.circuits):
            if not isinstance(circuit, Circuit):
                raise ParameterError(f"Hydraulics.circuits[{i}]", circuit, "must be a Circuit")
            key = safe_name(circuit.name)
            if key in names:
                j = names[key]
                other = self.circuits[j].name
                clash = "has the same name" if other == circuit.name else \
                    f"({other!r}) has the same identifier {key!r} (safe_name)"
                raise ParameterError(f"Hydraulics.circuits[{i}].name", circuit.name,
                                     f"must be unique; circuit {j} {clash}")
            names[key] = i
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
        A label: printable, at most :data:`MAX_NAME_LENGTH` characters (the
        models use :func:`safe_name` of it).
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
        _check_name("Vehicle.name", self.name)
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
        return Vehicle(_suffixed(self.name, "-mirrored"), self.body, self.right, self.left, h)

    def conventional(self, stiffness: float, damping: float, name: str | None = None) -> "Vehicle":
        """A conventional car: same body, wheels and tyres, the struts replaced
        by a spring ``stiffness`` [N/m] and a damper ``damping`` [N s/m] per side
        (both within :data:`FIELD_BOUNDS`); ``name`` defaults to the car's name
        + ``"-conventional"``."""
        corners = [replace(c, spring_stiffness=stiffness, damper=damping)
                   for c in (self.left, self.right)]
        return Vehicle(name or _suffixed(self.name, "-conventional"), self.body, *corners, None)

