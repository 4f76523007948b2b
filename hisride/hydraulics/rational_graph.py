"""The rational, passive LTI block of hydraulic networks of any shape.

A :class:`~hisride.car.params.Network` (a graph of Edges and Taps) is laid out
as the same lumped RLC network that :mod:`hisride.hydraulics.rational` builds
for a two-port chain, and turned into a state space by the same machinery:

* one lumped node per graph node, carrying the chamber capacitance V / beta
  at the ports (0 at a junction, which stays algebraic unless a pipe ends
  there);
* each Edge laid from its node ``a`` with :meth:`rational.Network.walk`
  (Pi-sections of half the pipe volume at each end, the pipe's R-L branch
  bank of :func:`rational.pipe_branches` in series, valves as resistors) and
  joined to node ``b``: the walk's last node is merged into ``b`` when the
  edge ends on a pipe, otherwise the pending valve resistance is put between
  them;
* each Tap walked from its node to the accumulator capacitance;
* the state matrices of :func:`rational._network_matrices` (pressures of the
  nodes with capacitance, one flow per R-L branch, algebraic nodes
  eliminated), extended here from two ports to P ports, and one pressure per
  closed circuit removed through volume conservation by
  :func:`rational._eliminate_invariant`, so that the block also takes the
  strut extensions e and the assembled car has no redundant pole at s = 0.

For the two-corner car of a first-wave half-car the lumped network is the
one of :func:`rational.circuit_network` up to the order of its nodes, so the
block has the same states count, poles and frequency response as
:func:`rational.his_block`.

:func:`graph_volume_stiffness` is the frequency response of the same lumped
network (nodal analysis in the cancellation-free Laplacian-plus-shunt form
of :mod:`hisride.hydraulics.graph`), without building a state space.
"""

from __future__ import annotations

import control
import numpy as np

from ..car.params import Car, CarHydraulics
from ..car.params import Network as GraphNetwork
from ..errors import ParameterError
from ..params import safe_name
from . import coupling, graph
from .rational import (DEFAULT_BRANCHES, DEFAULT_SEGMENTS, FLOW_UNIT, PRESSURE_UNIT, Network,
                       _check_int, _eliminate_invariant, _network_matrices)

__all__ = ["graph_lumped", "graph_block", "graph_volume_stiffness", "graph_state_count"]


_check = graph._check


def graph_lumped(net: GraphNetwork, hyd: CarHydraulics, branches: int = DEFAULT_BRANCHES,
                 segments: int = DEFAULT_SEGMENTS) -> Network:
    """The lumped RLC network (:class:`rational.Network`) of a graph network.

    Parameters
    ----------
    net : hisride.car.params.Network
    hyd : CarHydraulics
        The fluid and the cylinders of the ports' corners.
    branches, segments : int
        Pipe model order (:func:`rational.pipe_branches`; Pi-sections per pipe).

    Returns
    -------
    rational.Network
        Nodes ``0 .. len(net.nodes) - 1`` are the graph's nodes in the order
        ``net.nodes``; ``ports`` holds the lumped nodes of ``net.ports``.
    """
    _check(net, GraphNetwork, "net")
    _check(hyd, CarHydraulics, "hyd")
    segments = _check_int("segments", segments, 1)
    branches = _check_int("branches", branches, 0)
    fluid = hyd.fluid
    beta = fluid.bulk_modulus
    lumped = Network([], [], [], [])
    index = {}
    for node in net.nodes:
        cap = 0.0
        if "." in node:
            corner, chamber = node.split(".")
            cap = hyd.cylinder(corner).volume(chamber) / beta
        index[node] = lumped.node(float(cap))
    for edge in net.edges:
        start, end = index[edge.a], index[edge.b]
        first = len(lumped.caps)
        last, pending = lumped.walk(edge.elements, start, fluid, branches, segments)
        if pending:
            lumped.resistors.append((last, end, pending))
        else:
            # The edge ends on a pipe: its last Pi-node (the newest node, no
            # other element refers to it) becomes node b.
            assert last == len(lumped.caps) - 1 and last >= first
            lumped.caps[end] += lumped.caps.pop()
            lumped.banks[:] = [(i, end if j == last else j, lk, rk)
                               for i, j, lk, rk in lumped.banks]
    for tap in net.taps:
        last, pending = lumped.walk(tap.branch.elements, index[tap.node], fluid, branches,
                                    segments)
        lumped.attach(last, pending, tap.branch.accumulator.capacitance)
    lumped.ports = [index[p] for p in net.ports]
    return lumped


def _graph_matrices(lumped: Network, areas):
    """(A, B, C, nd, nb) of :func:`rational._network_matrices` for P ports.

    A comes from rational (it does not depend on the ports); B (the volume
    rates a_i e_dot_i drawn at the P ports) and C (the P port pressures) are
    formed here, the only two-port-specific part.  Every port node has a
    chamber capacitance, so it is a pressure state.
    """
    one = Network(lumped.caps, lumped.resistors, lumped.banks, lumped.ports[:1])
    a, _, _, nd, nb = _network_matrices(one, np.asarray(areas)[:1])
    caps = np.array(lumped.caps)
    dyn_index = np.cumsum(caps > 0) - 1
    nports = len(lumped.ports)
    b = np.zeros((nd + nb, nports))
    c = np.zeros((nports, nd + nb))
    for k, node in enumerate(lumped.ports):
        if not caps[node] > 0:  # pragma: no cover - chambers have V >= 1e-9 m^3
            raise ParameterError("chamber", node, "must have a capacitance")
        i = dyn_index[node]
        b[i, k] -= areas[k] / caps[node]   # an extension draws a_i e_dot out
        c[k, i] = 1.0
    return a, b, c, nd, nb


def _circuit_parts(net: GraphNetwork, car: Car, branches: int, segments: int):
    """Scaled (A, B, C, D) and state names of one graph circuit.

    Inputs [e_<corner> ..., edot_<corner> ...] over every corner of the car;
    outputs [F_<corner> ..., p_port ...] (this circuit's share of the forces).
    """
    hyd = car.hydraulics
    lumped = graph_lumped(net, hyd, branches, segments)
    areas = coupling.port_areas(net, hyd)
    a, b, c, nd, nb = _graph_matrices(lumped, areas)
    caps = np.array(lumped.caps)
    a_r, b_e, b_edot, c_r, d_e, keep = _eliminate_invariant(a, b, c, caps[caps > 0], nd)
    corners = {name: i for i, name in enumerate(car.corner_names)}
    nc, nports = len(corners), len(net.ports)
    to_corner = np.zeros((nports, nc))  # port k -> the corner of its cylinder
    for k, port in enumerate(net.ports):
        to_corner[k, corners[port.split(".")[0]]] = 1.0
    force = to_corner.T * areas[None, :]  # F_corner = sum of a_k p_k over its ports
    tag = safe_name(net.name)
    names = [f"{tag}_p{i}" for i in range(nd)] + [f"{tag}_q{i}" for i in range(nb)]
    units = np.array([PRESSURE_UNIT] * nd + [FLOW_UNIT] * nb)[keep]
    big_b = np.hstack([b_e @ to_corner, b_edot @ to_corner])
    big_c = np.vstack([force @ c_r, c_r])
    big_d = np.zeros((nc + nports, 2 * nc))
    big_d[:nc, :nc] = force @ d_e @ to_corner
    big_d[nc:, :nc] = d_e @ to_corner
    # x_scaled = x / scale: A' = S^-1 A S, B' = S^-1 B, C' = C S.
    return (a_r * units[None, :] / units[:, None], big_b / units[:, None],
            big_c * units[None, :], big_d, [names[i] for i in keep])


def _hydraulic_car(car: Car) -> CarHydraulics:
    _check(car, Car, "car")
    if car.hydraulics is None:
        raise ParameterError("car.hydraulics", None,
                             "must be given: a conventional car has no hydraulic block")
    return car.hydraulics


def graph_block(car: Car, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
                name: str = "his") -> control.StateSpace:
    """All circuits of a car's hydraulics as one passive LTI block.

    ::

        e_<corner>     -->  +-----------+ -->  F_<corner>                (N)
        edot_<corner>  -->  | circuits  | -->  p_<corner>_<chamber>      (Pa)
         (m, m/s)           +-----------+

    Inputs: the strut extension of every corner of the car
    (``car.corner_names`` order), then their rates; a corner without a
    cylinder has zero columns.  Outputs: the strut force on the body of every
    corner, A_p p_lower - A_a p_upper over its chambers that belong to a
    circuit (zero rows for a corner without one), then the pressure of every
    port of every circuit (circuits in order, ports in ``Network.ports``
    order; dynamic part about the mean).  One pressure state per closed
    circuit is removed through volume conservation, which is why the
    extensions enter (the quasi-static pressure a^T e / C); D = 0 from the
    rates.

    Parameters
    ----------
    car : Car
        With hydraulics.
    branches : int
        Radial-mode branches per pipe (:func:`rational.pipe_branches`).
    segments : int
        Pi-sections per pipe.
    name : str
        System name for ``control.interconnect``.

    Returns
    -------
    control.StateSpace
        States ``<circuit>_p<k>`` (pressures in MPa) and ``<circuit>_q<k>``
        (branch flows in 1e-4 m^3/s), the circuit name through
        :func:`hisride.params.safe_name`.
    """
    hyd = _hydraulic_car(car)
    parts = [_circuit_parts(c, car, branches, segments) for c in hyd.circuits]
    nc = len(car.corners)
    n = sum(p[0].shape[0] for p in parts)
    nports = sum(len(c.ports) for c in hyd.circuits)
    a_all = np.zeros((n, n))
    b_all = np.vstack([p[1] for p in parts])
    c_all = np.zeros((nc + nports, n))
    d_all = np.zeros((nc + nports, 2 * nc))
    at, row = 0, nc
    for (a, b, c, d, _), circuit in zip(parts, hyd.circuits):
        sl = slice(at, at + a.shape[0])
        rows = slice(row, row + len(circuit.ports))
        a_all[sl, sl] = a
        c_all[:nc, sl] = c[:nc]
        d_all[:nc] += d[:nc]
        c_all[rows, sl] = c[nc:]
        d_all[rows] = d[nc:]
        at += a.shape[0]
        row += len(circuit.ports)
    corners = car.corner_names
    inputs = [f"e_{c}" for c in corners] + [f"edot_{c}" for c in corners]
    outputs = [f"F_{c}" for c in corners] + \
        [f"p_{p.replace('.', '_')}" for c in hyd.circuits for p in c.ports]
    states = [s for p in parts for s in p[4]]
    return control.ss(a_all, b_all, c_all, d_all, inputs=inputs, outputs=outputs,
                      states=states, name=name)


def graph_state_count(car: Car, branches: int = DEFAULT_BRANCHES,
                      segments: int = DEFAULT_SEGMENTS) -> int:
    """Number of states of :func:`graph_block`, without building it.

    Per circuit: one pressure per lumped node with capacitance and one flow
    per R-L branch, less the volume invariant.
    """
    hyd = _hydraulic_car(car)
    total = 0
    for c in hyd.circuits:
        lumped = graph_lumped(c, hyd, branches, segments)
        total += sum(1 for x in lumped.caps if x > 0) + len(lumped.banks) - 1
    return total


def graph_volume_stiffness(net: GraphNetwork, hyd: CarHydraulics, s,
                           branches: int = DEFAULT_BRANCHES,
                           segments: int = DEFAULT_SEGMENTS) -> np.ndarray:
    """s Z(s) of the rational network [Pa/m^3]: port pressures per volume pushed in.

    The frequency response of :func:`graph_block`'s circuit (the volumes
    drawn a_i e_i to the port pressures, with a minus sign), by nodal
    analysis of :func:`graph_lumped`'s network: Y_N(s) / s in
    Laplacian-plus-shunt form (weights 1/(s R) of the resistors and
    1/(s (s L + R)) of the branches, shunts the node capacitances), the
    non-port nodes eliminated and the port block inverted by the
    Grassmann-Taksar-Heyman steps of :mod:`hisride.hydraulics.graph`
    (cancellation-free down to s -> 0).

    Parameters
    ----------
    net : hisride.car.params.Network
    hyd : CarHydraulics
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s]; s = 0 gives the exact static limit
        1 1^T / C_total (every pipe's volume is kept by its Pi-sections).
    branches, segments : int

    Returns
    -------
    ndarray of complex, shape (n, P, P)
        Ports in the order ``net.ports``; complex symmetric.
    """
    s = graph._laplace(s)
    lumped = graph_lumped(net, hyd, branches, segments)
    caps = np.array(lumped.caps)
    ports = list(lumped.ports)
    inner = [i for i in range(len(caps)) if i not in set(ports)]
    order = inner + ports
    where = {node: k for k, node in enumerate(order)}
    size, nj = len(order), len(inner)
    zero = s == 0
    s_safe = np.where(zero, 1.0, s)
    w = np.zeros((size, size, s.size), dtype=complex)
    u = np.zeros((size, s.size), dtype=complex)
    u += caps[order][:, None]

    def add(i, j, weight):
        i, j = where[i], where[j]
        if i != j:
            w[min(i, j), max(i, j)] += weight

    for i, j, r in lumped.resistors:
        add(i, j, 1.0 / (s_safe * r))
    for i, j, lk, rk in lumped.banks:
        add(i, j, 1.0 / (s_safe * (s_safe * lk + rk)))
    # as graph.network_volume_stiffness, (n, P, P)
    out = np.ascontiguousarray(graph.port_volume_stiffness(w, u, nj).transpose(2, 0, 1))
    if np.any(zero):
        out[zero] = 1.0 / caps.sum()
    return out
