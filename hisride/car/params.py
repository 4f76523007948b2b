"""The general vehicle: a rigid body on named corners, anti-roll bars, and
hydraulic networks of any shape.

::

    Car
    ├── CarBody          sprung mass, roll and pitch inertia (about the CG)
    ├── CarCorner ...    name, position (x, y), wheel, tyre, spring, damper
    ├── AntiRollBar ...  a torsion bar between two corners' strut extensions
    └── CarHydraulics    (None for a conventional car)
        ├── Fluid
        ├── cylinders    one Cylinder per corner that has one
        └── Network ...  a circuit as a graph: Edges (chains of Valves and
                         Pipes) between nodes, Taps (a Branch to an
                         accumulator) at nodes

Conventions (ISO 8855): x forward, y left, z up, from the body's centre of
mass; roll theta about x (theta > 0: left side up), pitch phi about y
(phi > 0: nose down).  The body point above a corner at (x, y) rises by

    z_b = z + y theta - x phi,

and the corner's strut extension is e = z_b - z_w (z_w its wheel's height).
The degrees of freedom follow from the corners: one wheel height per corner
(``z_<corner>``), then the body heave ``z``, the roll ``theta`` when the
corners are spread laterally, the pitch ``phi`` when they are spread
longitudinally.  The roll-plane half-car of the seed paper is the two-corner
case (corners ``left`` at y = +b and ``right`` at y = -b), a pitch-plane
half-car the front/rear case, the full car the four-corner case
(``z_fl, z_fr, z_rl, z_rr, z, theta, phi``).

Network nodes are either chamber ports, ``"<corner>.lower"`` (full bore) or
``"<corner>.upper"`` (annulus), or named junctions (any identifier without a
dot).  The chamber compressibility V / beta at each port is added by the
model.  :meth:`Network.chain` turns the first wave's two-port chain
(:class:`hisride.Circuit`) into a graph.

Every number is SI; every constructor validates its fields and raises
:class:`~hisride.errors.ParameterError` naming the field, the value and what
is allowed (ranges in :data:`hisride.params.FIELD_BOUNDS`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..params import (BODY_HANDLING_FIELDS, CHAMBERS, CORNER_HANDLING_FIELDS, MAX_ELEMENTS, Branch, Circuit, Cylinder, Fluid, Hydraulics, Pipe,
                      Valve, Vehicle, _check_name, _instance, _number, _optional, _sequence,
                      _shown, safe_name)
from .mechanics import geometry

__all__ = ["CarBody", "CarCorner", "AntiRollBar", "BodyPoint", "Edge", "Tap", "Network",
           "CarHydraulics",
           "Car", "MAX_CORNERS", "MAX_NODES", "from_vehicle"]

#: Most corners of one car.
MAX_CORNERS = 16
#: Most nodes (ports and junctions) of one network.
MAX_NODES = 64

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _ident(where: str, value) -> str:
    if not isinstance(value, str) or not _IDENT.match(value) or len(value) > 32:
        raise ParameterError(where, _shown(value), "must be an identifier (letters, digits, _; "
                                                   "not starting with a digit; at most 32 "
                                                   "characters), e.g. 'fl'")
    return value


def _position(obj) -> None:
    """Check ``obj.x`` and ``obj.y``: finite numbers in [-1000, 1000] m."""
    for name in ("x", "y"):
        _number(obj, name, unit="m", positive=False)
        if abs(getattr(obj, name)) > 1e3:
            raise ParameterError(f"{type(obj).__name__}.{name}", getattr(obj, name),
                                 "must be a finite number in [-1000, 1000] m")


@dataclass(frozen=True)
class CarBody:
    """The sprung mass.

    Attributes
    ----------
    mass : float
        Sprung mass m_s [kg].
    roll_inertia : float or None
        Roll moment of inertia I_x about the x axis through the CG [kg m^2];
        needed when the corners are spread laterally (the car has a roll DOF).
    pitch_inertia : float or None
        Pitch moment of inertia I_y about the y axis through the CG [kg m^2];
        needed when the corners are spread longitudinally (a pitch DOF).
    cg_height : float or None
        Height h of the body's centre of mass above the ground [m].  Handling
        only (:mod:`hisride.handling`): the ride model is the seed paper's,
        whose body turns about its centre of mass.
    yaw_inertia : float or None
        Yaw moment of inertia I_z of the whole car about the vertical through
        the body's CG [kg m^2], for the yaw model (which moves it to the whole
        car's CG by the parallel-axis rule); default m a b about the whole
        car's CG (m the total mass, a and b the axles' distances from it),
        the usual estimate.
    """

    mass: float
    roll_inertia: float | None = None
    pitch_inertia: float | None = None
    cg_height: float | None = None
    yaw_inertia: float | None = None

    def __post_init__(self):
        _number(self, "mass")
        _optional(self, ("roll_inertia", "pitch_inertia") + BODY_HANDLING_FIELDS)


@dataclass(frozen=True)
class CarCorner:
    """One wheel station at (x, y) from the CG: wheel, tyre, spring and damper.

    Attributes
    ----------
    name : str
        An identifier, unique in the car (e.g. ``"fl"``); the DOF is
        ``z_<name>``, the road input ``xi_<name>``.
    x, y : float
        Position of the strut and the tyre contact [m]: forward and left of the
        CG (ISO 8855).
    unsprung_mass, tyre_stiffness, tyre_damping, spring_stiffness, damper
        As in :class:`hisride.Corner` [kg, N/m, N s/m, N/m, N s/m].
    roll_centre_height : float or None
        Height of the axle's roll centre above the ground [m] (handling;
        default 0: the roll axis on the ground).  The corners of one axle
        (one x) must agree.
    cornering_stiffness : float or None
        The tyre's cornering stiffness C_0 at its static load F_0 [N/rad]
        (handling: the yaw model needs it).
    load_sensitivity : float or None
        epsilon [1/N] (default 0): the tyre's cornering stiffness at load F_z
        is C(F_z) = C_0 (F_z / F_0) (1 - epsilon (F_z - F_0)), so the
        cornering coefficient C / F_z falls by epsilon per newton.  With
        epsilon = 0 a lateral load transfer leaves the axle's cornering
        stiffness unchanged; with epsilon > 0 it lowers it by
        2 C_0 epsilon Delta^2 / F_0.
    unsprung_cg_height : float or None
        Height of the unsprung mass's centre above the ground [m] (handling;
        default 0.3 m, a wheel centre), for the unsprung load transfer.
    """

    name: str
    x: float
    y: float
    unsprung_mass: float
    tyre_stiffness: float
    tyre_damping: float = 0.0
    spring_stiffness: float = 0.0
    damper: float = 0.0
    roll_centre_height: float | None = None
    cornering_stiffness: float | None = None
    load_sensitivity: float | None = None
    unsprung_cg_height: float | None = None

    def __post_init__(self):
        _ident("CarCorner.name", self.name)
        _position(self)
        for name in ("unsprung_mass", "tyre_stiffness", "tyre_damping", "spring_stiffness",
                     "damper"):
            _number(self, name)
        _optional(self, CORNER_HANDLING_FIELDS)


@dataclass(frozen=True)
class AntiRollBar:
    """A torsion bar between two corners: potential energy 1/2 k (e_a - e_b)^2.

    Attributes
    ----------
    corners : tuple of str
        The two corners it joins (their strut extensions e_a, e_b).
    stiffness : float
        Bar rate k [N/m] per metre of relative strut extension, >= 0.
    """

    corners: tuple
    stiffness: float

    def __post_init__(self):
        items = _sequence(self, "corners", "two corner names")
        if len(items) != 2 or items[0] == items[1]:
            raise ParameterError("AntiRollBar.corners", items, "must be two different corners")
        for i, c in enumerate(items):
            _ident(f"AntiRollBar.corners[{i}]", c)
        _number(self, "stiffness", unit="N/m", positive=True, allow_zero=True)
        if self.stiffness > 1e14:
            raise ParameterError("AntiRollBar.stiffness", self.stiffness,
                                 "must be a finite number in [0, 1e14] N/m")


def _node(where: str, value) -> str:
    """A node name: ``corner.chamber`` or a junction identifier."""
    if isinstance(value, str) and value.count(".") == 1:
        corner, chamber = value.split(".")
        _ident(where, corner)
        if chamber not in CHAMBERS:
            raise ParameterError(where, value, "must be '<corner>.lower', '<corner>.upper' or a "
                                               "junction name")
        return value
    if isinstance(value, str) and "." not in value:
        return _ident(where, value)
    raise ParameterError(where, _shown(value), "must be '<corner>.lower', '<corner>.upper' or a "
                                               "junction name (an identifier)")


def is_port(node: str) -> bool:
    """True for a chamber port ``"<corner>.<chamber>"``, False for a junction."""
    return "." in node


@dataclass(frozen=True)
class BodyPoint:
    """A named point of the body (e.g. a driver's seat) whose vertical
    acceleration z + y theta - x phi is a ride output.

    Attributes
    ----------
    name : str
        An identifier, unique among the car's body points.
    x, y : float
        Position forward and left of the CG [m].
    """

    name: str
    x: float
    y: float

    def __post_init__(self):
        _ident("BodyPoint.name", self.name)
        _position(self)


@dataclass(frozen=True)
class Edge:
    """A series chain of Valves and Pipes between two nodes, read from ``a`` to ``b``.

    Attributes
    ----------
    a, b : str
        End nodes (different).
    elements : tuple of Valve or Pipe
        1 to :data:`~hisride.params.MAX_ELEMENTS` elements.
    """

    a: str
    b: str
    elements: tuple

    def __post_init__(self):
        _node("Edge.a", self.a)
        _node("Edge.b", self.b)
        if self.a == self.b:
            raise ParameterError("Edge.b", self.b, "must differ from Edge.a")
        _sequence(self, "elements", "Valves and Pipes", MAX_ELEMENTS)
        if not self.elements:
            raise ParameterError("Edge.elements", (), "must hold at least one Valve or Pipe")
        for i, e in enumerate(self.elements):
            if not isinstance(e, (Valve, Pipe)):
                raise ParameterError(f"Edge.elements[{i}]", e, "must be a Valve or a Pipe")


@dataclass(frozen=True)
class Tap:
    """An accumulator at a node, behind the branch's series elements.

    Attributes
    ----------
    node : str
    branch : Branch
    """

    node: str
    branch: Branch

    def __post_init__(self):
        _node("Tap.node", self.node)
        _instance(self, "branch", Branch)


@dataclass(frozen=True)
class Network:
    """One closed fluid circuit as a graph.

    Attributes
    ----------
    name : str
        Printable, unique within its :class:`CarHydraulics`.
    edges : tuple of Edge
    taps : tuple of Tap
        Accumulators at nodes (each node of the graph may carry any number).

    The graph must be connected (it is one circuit: one static pressure) and
    hold at least two ports.  Its ports are its ``corner.chamber`` nodes, in
    the order they first appear.
    """

    name: str
    edges: tuple
    taps: tuple = ()

    def __post_init__(self):
        _check_name("Network.name", self.name)
        _sequence(self, "edges", "Edges", 4 * MAX_NODES)
        _sequence(self, "taps", "Taps", MAX_NODES)
        for i, e in enumerate(self.edges):
            if not isinstance(e, Edge):
                raise ParameterError(f"Network.edges[{i}]", e, "must be an Edge")
        for i, t in enumerate(self.taps):
            if not isinstance(t, Tap):
                raise ParameterError(f"Network.taps[{i}]", t, "must be a Tap")
        nodes = self.nodes
        if len(nodes) > MAX_NODES:
            raise ParameterError("Network.edges", f"<{len(nodes)} nodes>",
                                 f"must join at most {MAX_NODES} nodes")
        for i, t in enumerate(self.taps):
            if t.node not in nodes:
                raise ParameterError(f"Network.taps[{i}].node", t.node,
                                     "must be a node of one of the network's edges")
        if len(self.ports) < 2:
            raise ParameterError(f"Network {self.name!r}.edges", [f"{e.a}-{e.b}" for e in self.edges],
                                 "must reach at least two chamber ports ('<corner>.lower' or "
                                 "'<corner>.upper')")
        # connected: one circuit, one static pressure
        seen, todo = {nodes[0]}, [nodes[0]]
        adj = {n: set() for n in nodes}
        for e in self.edges:
            adj[e.a].add(e.b)
            adj[e.b].add(e.a)
        while todo:
            for m in adj[todo.pop()] - seen:
                seen.add(m)
                todo.append(m)
        if len(seen) != len(nodes):
            cut = sorted(set(nodes) - seen)
            raise ParameterError(f"Network {self.name!r}.edges", cut,
                                 "must connect every node (a network is one circuit; make "
                                 "separate circuits separate Networks)")

    @property
    def nodes(self) -> tuple:
        """Every node, in order of first appearance."""
        out = []
        for e in self.edges:
            for n in (e.a, e.b):
                if n not in out:
                    out.append(n)
        return tuple(out)

    @property
    def ports(self) -> tuple:
        """The chamber ports ``corner.chamber``, in order of first appearance."""
        return tuple(n for n in self.nodes if is_port(n))

    @classmethod
    def chain(cls, name: str, port_a: str, port_b: str, elements) -> "Network":
        """The graph of a two-port chain (the first wave's :class:`hisride.Circuit`).

        Consecutive Valves and Pipes become edges through junctions ``j1``,
        ``j2``, ...; a Branch becomes a Tap at the junction where it stands.
        """
        edges, taps, nodes = [], [], [port_a]
        pending: list = []

        def junction():
            return f"j{len(nodes)}"

        for e in elements:
            if isinstance(e, Branch):
                if pending:
                    nodes.append(junction())
                    edges.append(Edge(nodes[-2], nodes[-1], tuple(pending)))
                    pending = []
                taps.append((len(nodes) - 1, e))
            else:
                pending.append(e)
        if not pending and len(nodes) == 1:
            raise ParameterError(f"Network {name!r}", list(elements),
                                 "a chain needs at least one Valve or Pipe between its ports")
        if pending:
            nodes.append(port_b)
            edges.append(Edge(nodes[-2], port_b, tuple(pending)))
        else:
            # the chain ends on a branch: its junction is the far port itself
            nodes[-1] = port_b
            edges[-1] = Edge(edges[-1].a, port_b, edges[-1].elements)
        return cls(name, tuple(edges), tuple(Tap(nodes[i], b) for i, b in taps))


@dataclass(frozen=True)
class CarHydraulics:
    """The hydraulic system of a :class:`Car`.

    Attributes
    ----------
    fluid : Fluid
    cylinders : tuple of (str, Cylinder)
        The cylinder of each corner that has one (a mapping is accepted).
    circuits : tuple of Network
        No chamber may belong to two circuits; a chamber in none is vented.
    """

    fluid: Fluid
    cylinders: tuple
    circuits: tuple

    def __post_init__(self):
        _instance(self, "fluid", Fluid)
        cyl = self.cylinders
        if isinstance(cyl, dict):
            cyl = tuple(cyl.items())
            object.__setattr__(self, "cylinders", cyl)
        _sequence(self, "cylinders", "(corner, Cylinder) pairs", MAX_CORNERS)
        names = set()
        for i, item in enumerate(self.cylinders):
            if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], Cylinder)):
                raise ParameterError(f"CarHydraulics.cylinders[{i}]", item,
                                     "must be a (corner name, Cylinder) pair")
            _ident(f"CarHydraulics.cylinders[{i}]", item[0])
            if item[0] in names:
                raise ParameterError("CarHydraulics.cylinders", item[0], "must name each corner once")
            names.add(item[0])
        _sequence(self, "circuits", "Networks")
        if not self.circuits:
            raise ParameterError("CarHydraulics.circuits", (), "must hold at least one circuit")
        seen, ids = {}, {}
        for i, c in enumerate(self.circuits):
            if not isinstance(c, Network):
                raise ParameterError(f"CarHydraulics.circuits[{i}]", c, "must be a Network")
            key = safe_name(c.name)
            if key in ids:
                raise ParameterError(f"CarHydraulics.circuits[{i}].name", c.name,
                                     f"must be unique (circuit {ids[key]} has the same identifier)")
            ids[key] = i
            for port in c.ports:
                corner = port.split(".")[0]
                if corner not in names:
                    raise ParameterError(f"hydraulics.circuits.{c.name}", port,
                                         f"names corner {corner!r}, which has no cylinder "
                                         f"(cylinders: {', '.join(sorted(names)) or 'none'})")
                if port in seen:
                    raise ParameterError(f"hydraulics.circuits.{c.name}", port,
                                         f"chamber already used by circuit {seen[port]!r}")
                seen[port] = c.name

    def cylinder(self, corner: str) -> Cylinder:
        """The cylinder at ``corner``."""
        for name, c in self.cylinders:
            if name == corner:
                return c
        raise ParameterError("corner", corner, "has no cylinder")


@dataclass(frozen=True)
class Car:
    """A vehicle: body, corners, anti-roll bars and optional hydraulics.

    Attributes
    ----------
    name : str
    body : CarBody
    corners : tuple of CarCorner
        1 to :data:`MAX_CORNERS` corners with distinct names; their positions
        must determine the body's motion (no two corners at one point, and
        a roll/pitch DOF only where the corners are spread).
    anti_roll_bars : tuple of AntiRollBar
    hydraulics : CarHydraulics or None
    body_points : tuple of BodyPoint
        Points whose vertical acceleration the ride analysis reports
        (``point_acc_wk_<name>``).
    """

    name: str
    body: CarBody
    corners: tuple
    anti_roll_bars: tuple = ()
    hydraulics: CarHydraulics | None = None
    body_points: tuple = ()

    def __post_init__(self):
        _check_name("Car.name", self.name)
        _instance(self, "body", CarBody)
        _sequence(self, "corners", "CarCorners", MAX_CORNERS)
        if not self.corners:
            raise ParameterError("Car.corners", (), "must hold at least one corner")
        names = []
        for i, c in enumerate(self.corners):
            if not isinstance(c, CarCorner):
                raise ParameterError(f"Car.corners[{i}]", c, "must be a CarCorner")
            if c.name in names:
                raise ParameterError(f"Car.corners[{i}].name", c.name, "must be unique")
            names.append(c.name)
        if self.has_roll and self.body.roll_inertia is None:
            raise ParameterError("body.roll_inertia", None, "must be given: the corners are "
                                 "spread laterally, so the body rolls")
        if self.has_pitch and self.body.pitch_inertia is None:
            raise ParameterError("body.pitch_inertia", None, "must be given: the corners are "
                                 "spread longitudinally, so the body pitches")
        _sequence(self, "anti_roll_bars", "AntiRollBars", 2 * MAX_CORNERS)
        for i, bar in enumerate(self.anti_roll_bars):
            if not isinstance(bar, AntiRollBar):
                raise ParameterError(f"Car.anti_roll_bars[{i}]", bar, "must be an AntiRollBar")
            for c in bar.corners:
                if c not in names:
                    raise ParameterError(f"anti_roll_bars[{i}].corners", c,
                                         f"must name corners of the car ({', '.join(names)})")
        _sequence(self, "body_points", "BodyPoints", MAX_CORNERS)
        seen = set()
        for i, pt in enumerate(self.body_points):
            if not isinstance(pt, BodyPoint):
                raise ParameterError(f"Car.body_points[{i}]", pt, "must be a BodyPoint")
            if pt.name in seen:
                raise ParameterError(f"Car.body_points[{i}].name", pt.name, "must be unique")
            seen.add(pt.name)
        if self.hydraulics is not None:
            _instance(self, "hydraulics", CarHydraulics)
            for corner, _ in self.hydraulics.cylinders:
                if corner not in names:
                    raise ParameterError("hydraulics.cylinders", corner,
                                         f"must name corners of the car ({', '.join(names)})")
        g = geometry(self)
        if np.linalg.matrix_rank(g) < g.shape[1]:
            raise ParameterError("Car.corners", [(c.name, c.x, c.y) for c in self.corners],
                                 "must not all lie on one line along which the body could "
                                 "rotate unrestrained")

    @property
    def corner_names(self) -> tuple:
        return tuple(c.name for c in self.corners)

    def corner(self, name: str) -> CarCorner:
        for c in self.corners:
            if c.name == name:
                return c
        raise ParameterError("corner", name, f"must be one of {', '.join(self.corner_names)}")

    @property
    def has_roll(self) -> bool:
        """True when the corners are spread laterally (a roll DOF)."""
        return len({c.y for c in self.corners}) > 1

    @property
    def has_pitch(self) -> bool:
        """True when the corners are spread longitudinally (a pitch DOF)."""
        return len({c.x for c in self.corners}) > 1

    @property
    def body_dofs(self) -> tuple:
        """``("z",)`` plus ``"theta"`` and ``"phi"`` where the corners allow them."""
        return ("z",) + (("theta",) if self.has_roll else ()) + (("phi",) if self.has_pitch else ())

    @property
    def dofs(self) -> tuple:
        """Generalised coordinates: ``z_<corner>`` per corner, then :attr:`body_dofs`."""
        return tuple(f"z_{c.name}" for c in self.corners) + self.body_dofs

    @property
    def is_his(self) -> bool:
        return self.hydraulics is not None

    def without_hydraulics(self, name: str | None = None) -> "Car":
        """The same car with its hydraulics removed (springs, dampers and bars kept)."""
        from dataclasses import replace
        return replace(self, name=name or self.name[:50] + "-no-his", hydraulics=None)


def from_vehicle(v: Vehicle) -> Car:
    """The :class:`Car` of a first-wave half-car: corners ``left`` at y = +b
    and ``right`` at y = -b (b the strut half-spacing), chains as graphs.

    DOFs (z_left, z_right, z, theta) are the half-car's (y_wl, y_wr, y, theta)
    in the same order.  The track width B, which only sets the road's
    coherence, is not part of the mechanics.
    """
    from ..vehicle import check_vehicle
    check_vehicle(v)
    b = v.body
    corners = tuple(CarCorner(side, 0.0, sign * b.half_spacing, c.unsprung_mass,
                              c.tyre_stiffness, c.tyre_damping, c.spring_stiffness, c.damper,
                              **{f: getattr(c, f) for f in CORNER_HANDLING_FIELDS})
                    for side, sign, c in (("left", 1.0, v.left), ("right", -1.0, v.right)))
    hyd = None
    if v.hydraulics is not None:
        h = v.hydraulics
        nets = tuple(_chain_network(c) for c in h.circuits)
        hyd = CarHydraulics(h.fluid, (("left", h.cylinder_left), ("right", h.cylinder_right)),
                            nets)
    return Car(v.name, CarBody(b.mass, roll_inertia=b.roll_inertia,
                               **{f: getattr(b, f) for f in BODY_HANDLING_FIELDS}),
               corners, (), hyd)


def _chain_network(c: Circuit) -> Network:
    return Network.chain(c.name, str(c.ports[0]), str(c.ports[1]), c.elements)


def hydraulics_of(h: Hydraulics) -> CarHydraulics:
    """The graph form of a half-car's :class:`~hisride.Hydraulics`."""
    return CarHydraulics(h.fluid, (("left", h.cylinder_left), ("right", h.cylinder_right)),
                         tuple(_chain_network(c) for c in h.circuits))
