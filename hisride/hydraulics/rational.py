"""The hydraulic circuits as a rational, passive LTI block (``control.ss``).

Why this approximation
----------------------
The exact pipe impedance is irrational, but laminar flow has an exact
*modal* expansion.  The series admittance per unit length of a pipe of radius
r0 is (Mittag-Leffler expansion of 2 J1(z) / (z J0(z)))::

    1 / Z_s(s) = sum_k  g_k / (s + a_k),    g_k = 4 A / (rho alpha_k^2),
                                            a_k = nu alpha_k^2 / r0^2,

alpha_k the zeros of J0: the pipe behaves as a bank of parallel R-L branches
(L_k = 1/g_k, R_k = a_k/g_k), one per radial velocity mode.  Keeping the
first ``branches`` terms and lumping the rest into one more branch fitted to
the remainder's exact low-frequency expansion (its DC conductance and its
first moment, which carry the Poiseuille resistance 128 mu L/(pi d^4) and the
4/3 low-frequency inertance exactly) gives a model that

* is passive and stable by construction (every element is a positive R, L or C:
  no fit, nothing to enforce afterwards),
* keeps its physical meaning (each state is a pressure or a branch flow),
* converges quickly: three branches per pipe reach 0.7 % over 0-20 Hz on the
  canonical car and 0.4 % on 2.5 m x 10 mm lines, where a single lumped
  branch misses by 20 % and 60 % (convergence table in the README, bound in
  ``tests/test_lti.py``).

A least-squares fitted bank (free corner frequencies, non-negative residues)
was tried as the alternative: with three branches per pipe (30 states) it
reaches 0.36 % on the canonical car but 1.1 % on the long thin lines, so the
modal bank, which meets both with 34 states and keeps the exact low-frequency
limits, is the default.

Compressibility is lumped too: each pipe is ``segments`` Pi-sections, half
its volume at each end of a section; the chambers (V/beta), the accumulators
(C_a) and the valves (R) are exact lumped elements already.  Nodes without
capacitance (between two valves) are eliminated algebraically, so no state is
wasted and the block has D = 0.

States are scaled (pressures in MPa, flows in 0.1 L/s) so that the matrices
are well conditioned.

Per-pipe orders
---------------
``branches`` and ``segments`` apply to every pipe; ``orders`` overrides them
pipe by pipe, keyed by the pipe's field path (:func:`pipe_paths`, e.g.
``"hydraulics.circuits[0].elements[1]"``).  :func:`hisride.lti` uses this to
refine only the pipes that need it (:mod:`hisride.order`).

The same network in the frequency domain
----------------------------------------
:func:`pipe_chain` and :func:`volume_stiffness` give the transfer matrix of a
rational pipe and the volume stiffness s Z(s) of a rational circuit, element
by element as :mod:`hisride.hydraulics.network` does for the exact model.
They are the frequency response of this block, without building it: the
order selection evaluates many candidate orders with them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import control
import numpy as np
from scipy import special

from ..errors import ParameterError
from ..params import Branch, Circuit, Fluid, Hydraulics, Pipe, Valve
from .elements import multiply
from .network import chain_volume_stiffness, chamber_capacitance, port_areas

__all__ = ["DEFAULT_BRANCHES", "DEFAULT_SEGMENTS", "pipe_branches", "pipe_paths",
           "check_orders", "Network", "circuit_network", "circuit_block", "his_block",
           "branch_inertances", "state_count", "pipe_chain", "volume_stiffness",
           "PRESSURE_UNIT", "FLOW_UNIT"]

#: Default number of exact radial-mode branches per pipe (plus one remainder branch).
DEFAULT_BRANCHES = 3
#: Default number of Pi-sections per pipe.
DEFAULT_SEGMENTS = 1
PRESSURE_UNIT = 1e6   # Pa: pressure states in MPa
FLOW_UNIT = 1e-4      # m^3/s: flow states in 0.1 L/s


def pipe_branches(pipe: Pipe, fluid: Fluid, branches: int = DEFAULT_BRANCHES):
    """Inertances and resistances *per metre* of the pipe's parallel R-L bank.

    Parameters
    ----------
    pipe : Pipe
    fluid : Fluid
    branches : int
        Exact radial modes kept for the dissipative model (>= 0); a remainder
        branch is added, so the bank has ``branches + 1`` entries.  The linear
        model has one branch (R', rho/A), the lossless one (0, rho/A).

    Returns
    -------
    inertance, resistance : ndarray
        L_k [kg/m^5 per m] and R_k [Pa s/m^3 per m] of each branch.
    """
    rho, area = fluid.density, pipe.area
    r_dc = 8 * fluid.dynamic_viscosity / (np.pi * pipe.radius ** 4)
    if pipe.friction == "lossless":
        return np.array([rho / area]), np.array([0.0])
    if pipe.friction == "linear":
        return np.array([rho / area]), np.array([r_dc])
    branches = _check_int("branches", branches, 0)
    alpha = special.jn_zeros(0, branches) if branches else np.zeros(0)
    g = 4 * area / (rho * alpha ** 2)
    a = fluid.viscosity * alpha ** 2 / pipe.radius ** 2
    # Exact sums over all modes: sum g/a = 1/R_dc, sum g/a^2 = (4/3) rho / (A R_dc^2).
    m0 = 1 / r_dc - np.sum(g / a)
    m1 = (4 / 3) * rho / area / r_dc ** 2 - np.sum(g / a ** 2)
    a_rest = m0 / m1
    g_rest = m0 * a_rest
    g = np.append(g, g_rest)
    a = np.append(a, a_rest)
    return 1 / g, a / g


@dataclass
class Network:
    """A lumped RLC network: node capacitances, resistors, R-L branches.

    Attributes
    ----------
    caps : list of float
        Node capacitances [m^3/Pa] (0 for an algebraic node).
    resistors : list of (int, int, float)
        (node_i, node_j, R [Pa s/m^3]).
    banks : list of (int, int, float, float)
        (node_i, node_j, L [kg/m^4], R [Pa s/m^3]), flow counted i -> j.
    ports : list of int
        The nodes of the circuit's two chambers.
    """

    caps: list
    resistors: list
    banks: list
    ports: list

    def node(self, cap: float) -> int:
        self.caps.append(cap)
        return len(self.caps) - 1

    def attach(self, node: int, pending: float, cap: float) -> int:
        """The node after a pending series resistance, carrying ``cap``."""
        if pending == 0:
            self.caps[node] += cap
            return node
        new = self.node(cap)
        self.resistors.append((node, new, pending))
        return new

    def walk(self, elements, node: int, fluid: Fluid, branches: int, segments: int,
             path: str = "", orders: Mapping | None = None):
        """Lay a chain of elements from ``node``; returns (node, pending R).

        ``path`` is the chain's field path (``"hydraulics.circuits[0]"``);
        a pipe whose path ``f"{path}.elements[i]"`` is in ``orders`` takes
        that ``(branches, segments)`` instead of the uniform ones.
        """
        pending = 0.0
        beta = fluid.bulk_modulus
        for i, e in enumerate(elements):
            here = f"{path}.elements[{i}]"
            if isinstance(e, Valve):
                pending += e.resistance
            elif isinstance(e, Pipe):
                nbr, nseg = _order_of(here, branches, segments, orders)
                ell = e.length / nseg
                half = e.area * ell / beta / 2
                inert, res = pipe_branches(e, fluid, nbr)
                node = self.attach(node, pending, half)
                pending = 0.0
                for k in range(nseg):
                    nxt = self.node(half if k == nseg - 1 else 2 * half)
                    for lk, rk in zip(inert, res):
                        self.banks.append((node, nxt, lk * ell, rk * ell))
                    node = nxt
            elif isinstance(e, Branch):
                junction = node if pending == 0 else self.attach(node, pending, 0.0)
                pending = 0.0
                end, tail = self.walk(e.elements, junction, fluid, branches, segments,
                                      here, orders)
                self.attach(end, tail, e.accumulator.capacitance)
                node = junction
            else:  # pragma: no cover - Circuit validates its elements
                raise TypeError(e)
        return node, pending


def _order_of(path: str, branches: int, segments: int, orders: Mapping | None):
    if orders and path in orders:
        return orders[path]
    return branches, segments


def _check_int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ParameterError(name, value, f"must be an integer >= {low}")
    return int(value)


def pipe_paths(hyd: Hydraulics) -> list:
    """Every pipe of the circuits with its field path, in the order of the network walk.

    Returns
    -------
    list of (str, Pipe)
        e.g. ``("hydraulics.circuits[0].elements[1]", Pipe(...))``; a pipe
        inside a branch is ``"...elements[2].elements[1]"``.

    Examples
    --------
    >>> import hisride
    >>> [p for p, _ in pipe_paths(hisride.typical().hydraulics)][:2]
    ['hydraulics.circuits[0].elements[1]', 'hydraulics.circuits[0].elements[3]']
    """
    out = []

    def visit(elements, path):
        for i, e in enumerate(elements):
            if isinstance(e, Pipe):
                out.append((f"{path}.elements[{i}]", e))
            elif isinstance(e, Branch):
                visit(e.elements, f"{path}.elements[{i}]")

    for ci, circuit in enumerate(hyd.circuits):
        visit(circuit.elements, _circuit_path(ci))
    return out


def _circuit_path(index: int) -> str:
    return f"hydraulics.circuits[{index}]"


def check_orders(hyd: Hydraulics, orders: Mapping | None) -> dict:
    """Validate per-pipe orders: {pipe path: (branches >= 0, segments >= 1)}.

    Raises
    ------
    ParameterError
        If a key is not a pipe path of ``hyd`` (see :func:`pipe_paths`) or a
        value is not a pair of integers in range.
    """
    if orders is None:
        return {}
    if not isinstance(orders, Mapping):
        raise ParameterError("orders", orders,
                             "must be a mapping {pipe path: (branches, segments)}")
    known = {p for p, _ in pipe_paths(hyd)}
    out = {}
    for path, order in orders.items():
        if path not in known:
            raise ParameterError("orders", path, "must be a pipe path of the circuits, one of "
                                 + ", ".join(sorted(known)))
        try:
            nbr, nseg = order
        except (TypeError, ValueError):
            raise ParameterError(f"orders[{path!r}]", order,
                                 "must be a pair (branches, segments)") from None
        out[path] = (_check_int(f"orders[{path!r}].branches", nbr, 0),
                     _check_int(f"orders[{path!r}].segments", nseg, 1))
    return out


def _circuit_index(circuit: Circuit, hyd: Hydraulics) -> int:
    for i, c in enumerate(hyd.circuits):
        if c is circuit:
            return i
    for i, c in enumerate(hyd.circuits):
        if c == circuit:
            return i
    raise ParameterError("circuit", circuit.name, "must be one of hyd.circuits")


def circuit_network(circuit: Circuit, hyd: Hydraulics, branches: int = DEFAULT_BRANCHES,
                    segments: int = DEFAULT_SEGMENTS, orders: Mapping | None = None) -> Network:
    """The lumped network of one circuit, chambers included.

    Parameters
    ----------
    circuit : Circuit
        One of ``hyd.circuits``.
    hyd : Hydraulics
    branches, segments : int
        Pipe model order (:func:`pipe_branches`; Pi-sections per pipe).
    orders : mapping, optional
        Per-pipe ``(branches, segments)`` by pipe path (:func:`pipe_paths`),
        overriding the uniform order for those pipes.
    """
    segments = _check_int("segments", segments, 1)
    orders = check_orders(hyd, orders)
    cch = chamber_capacitance(circuit, hyd)
    net = Network([], [], [], [])
    start = net.node(float(cch[0]))
    path = _circuit_path(_circuit_index(circuit, hyd)) if orders else ""
    end, pending = net.walk(circuit.elements, start, hyd.fluid, branches, segments, path, orders)
    # Both ports may share one node (a circuit whose main line is only a branch:
    # two chambers on one manifold); the network matrices handle that.
    last = net.attach(end, pending, float(cch[1]))
    net.ports = [start, last]
    return net


def _network_matrices(net: Network, areas):
    """Physical (A, B, C) of one network: inputs the two ports' volume rates
    drawn (a_i e_dot), outputs the two port pressures [Pa]."""
    n = len(net.caps)
    caps = np.array(net.caps)
    g = np.zeros((n, n))
    for i, j, r in net.resistors:
        g[i, i] += 1 / r
        g[j, j] += 1 / r
        g[i, j] -= 1 / r
        g[j, i] -= 1 / r
    nb = len(net.banks)
    inc = np.zeros((n, nb))
    ind = np.zeros(nb)
    res = np.zeros(nb)
    for b, (i, j, lk, rk) in enumerate(net.banks):
        inc[i, b], inc[j, b] = 1.0, -1.0
        ind[b], res[b] = lk, rk
    src = np.zeros((n, 2))
    for k, node in enumerate(net.ports):
        src[node, k] -= areas[k]  # an extension draws a_i e_dot out of the circuit
    dyn = caps > 0
    alg = ~dyn
    # Algebraic nodes: 0 = -G_aa p_a - G_ad p_d - E_a q  =>  p_a = X_d p_d + X_q q.
    if np.any(alg):
        gaa = g[np.ix_(alg, alg)]
        x_d = -np.linalg.solve(gaa, g[np.ix_(alg, dyn)])
        x_q = -np.linalg.solve(gaa, inc[alg])
    else:
        x_d = np.zeros((0, dyn.sum()))
        x_q = np.zeros((0, nb))
    # Node pressures in terms of the states [p_d, q]: p = P_d p_d + P_q q.
    nd = int(dyn.sum())
    p_of_d = np.zeros((n, nd))
    p_of_q = np.zeros((n, nb))
    p_of_d[np.where(dyn)[0], np.arange(nd)] = 1.0
    p_of_d[alg] = x_d
    p_of_q[alg] = x_q
    cinv = 1 / caps[dyn]
    a11 = -cinv[:, None] * (g[dyn] @ p_of_d)
    a12 = -cinv[:, None] * (g[dyn] @ p_of_q + inc[dyn])
    a21 = (inc.T @ p_of_d) / ind[:, None]
    a22 = (inc.T @ p_of_q - np.diag(res)) / ind[:, None]
    a = np.block([[a11, a12], [a21, a22]])
    b = np.vstack([cinv[:, None] * src[dyn], np.zeros((nb, 2))])
    ports = np.array(net.ports)
    c = np.hstack([p_of_d[ports], p_of_q[ports]])
    return a, b, c, nd, nb


def _eliminate_invariant(a, b, c, caps_dyn, nd):
    """Remove the circuit's volume invariant, one state.

    A closed circuit conserves fluid: sum_n C_n p_n = -(volume drawn) =
    -sum_i a_i e_i.  Integrating the rates e_dot in the block (as a pressure
    state) and in the mechanics (as positions) would give the assembled car a
    redundant, uncontrollable pole at s = 0.  Instead the largest capacitance
    node (an accumulator) is expressed through the constraint, and the block
    also takes the extensions e:  p_k = -(sum_{n != k} C_n p_n + a^T e) / C_k.

    Returns (A, [B_e, B_edot], C, D_e, kept) for the reduced state.
    """
    k = int(np.argmax(caps_dyn))
    n = a.shape[0]
    keep = np.array([i for i in range(n) if i != k])
    w = np.zeros(n)
    w[:nd] = caps_dyn
    # volume drawn per unit e at the two ports: the input matrix of p_k times C_k
    drawn = -b[:nd].T @ caps_dyn          # (2,) = a_i (ports)
    # x_k = r^T x_r + s^T e   with r = -w_r / C_k, s = -drawn / C_k
    r = -w[keep] / caps_dyn[k]
    s_e = -drawn / caps_dyn[k]
    a_r = a[np.ix_(keep, keep)] + np.outer(a[keep, k], r)
    b_e = np.outer(a[keep, k], s_e)
    b_edot = b[keep]
    c_r = c[:, keep] + np.outer(c[:, k], r)
    d_e = np.outer(c[:, k], s_e)
    return a_r, b_e, b_edot, c_r, d_e, keep


def his_block(hyd: Hydraulics, branches: int = DEFAULT_BRANCHES,
              segments: int = DEFAULT_SEGMENTS, name: str = "his",
              orders: Mapping | None = None) -> control.StateSpace:
    """All circuits of the HIS as one passive LTI block.

    ::

        e_l, e_r        -->  +-----------+ -->  F_l, F_r             (N)
        edot_l, edot_r  -->  | circuits  | -->  p_<side>_<chamber>   (Pa)
         (m, m/s)            +-----------+

    Inputs are the strut extensions and their rates; outputs the strut forces
    on the body (A_p p_lower - A_a p_upper per side) and every chamber
    pressure (dynamic part, about the mean).  Each closed circuit's volume
    conservation is used to drop one pressure state, which is why the
    extensions enter too (the quasi-static pressure a^T e / C); both come
    from mechanical states, so the loop with the mechanics has no algebraic
    part.

    Parameters
    ----------
    hyd : Hydraulics
    branches : int
        Radial-mode branches per pipe (see :func:`pipe_branches`).
    segments : int
        Pi-sections per pipe.
    name : str
        System name for ``control.interconnect``.
    orders : mapping, optional
        Per-pipe ``(branches, segments)`` by pipe path (:func:`pipe_paths`).

    Returns
    -------
    control.StateSpace
        States scaled: pressures in MPa, flows in units of 1e-4 m^3/s.
    """
    # The circuits share the four inputs and their forces add: the HIS block is
    # their parallel connection, stacked here directly (the same system as
    # control.interconnect of the circuit_block s with summing junctions,
    # tested, at a fraction of the cost).
    orders = check_orders(hyd, orders)
    parts = [_circuit_parts(c, hyd, branches, segments, orders) for c in hyd.circuits]
    n = sum(p[0].shape[0] for p in parts)
    a_all = np.zeros((n, n))
    b_all = np.vstack([p[1] for p in parts])
    c_all = np.zeros((2 + 2 * len(parts), n))
    d_all = np.zeros((2 + 2 * len(parts), 4))
    at = 0
    for ci, (a, b, c, d, _) in enumerate(parts):
        sl = slice(at, at + a.shape[0])
        a_all[sl, sl] = a
        c_all[:2, sl] = c[:2]
        d_all[:2] += d[:2]
        c_all[2 + 2 * ci:4 + 2 * ci, sl] = c[2:]
        d_all[2 + 2 * ci:4 + 2 * ci] = d[2:]
        at += a.shape[0]
    outputs = ["F_l", "F_r"] + [f"p_{p.side}_{p.chamber}" for c in hyd.circuits for p in c.ports]
    states = [s for p in parts for s in p[4]]
    return control.ss(a_all, b_all, c_all, d_all, inputs=_HIS_INPUTS, outputs=outputs,
                      states=states, name=name)



def _circuit_parts(circuit: Circuit, hyd: Hydraulics, branches: int, segments: int,
                   orders: Mapping | None = None):
    """Scaled (A, B, C, D) and state names of one circuit.

    Inputs [e_l, e_r, edot_l, edot_r]; outputs [F_l, F_r, p_port0, p_port1].
    """
    side_index = {"left": 0, "right": 1}
    net = circuit_network(circuit, hyd, branches, segments, orders)
    areas = port_areas(circuit, hyd)
    a, b, c, nd, nb = _network_matrices(net, areas)
    caps_dyn = np.array(net.caps)[np.array(net.caps) > 0]
    a_r, b_e, b_edot, c_r, d_e, keep = _eliminate_invariant(a, b, c, caps_dyn, nd)
    to_side = np.zeros((2, 2))  # port k -> the side of its cylinder
    force = np.zeros((2, 2))    # F_side = sum over that side's ports of a_k p_k
    for k, port in enumerate(circuit.ports):
        to_side[k, side_index[port.side]] = 1.0
        force[side_index[port.side], k] = areas[k]
    names = [f"{circuit.name}_p{i}" for i in range(nd)] + [_flow_state(circuit, i) for i in range(nb)]
    units = np.array([PRESSURE_UNIT] * nd + [FLOW_UNIT] * nb)[keep]
    big_b = np.hstack([b_e @ to_side, b_edot @ to_side])
    big_c = np.vstack([force @ c_r, c_r])
    big_d = np.zeros((4, 4))
    big_d[:2, :2] = force @ d_e @ to_side
    big_d[2:, :2] = d_e @ to_side
    # x_scaled = x / scale: A' = S^-1 A S, B' = S^-1 B, C' = C S.
    a_s = a_r * units[None, :] / units[:, None]
    return (a_s, big_b / units[:, None], big_c * units[None, :], big_d,
            [names[i] for i in keep])


def _flow_state(circuit: Circuit, i: int) -> str:
    return f"{circuit.name}_q{i}"


def branch_inertances(hyd: Hydraulics, branches: int = DEFAULT_BRANCHES,
                      segments: int = DEFAULT_SEGMENTS, orders: Mapping | None = None) -> dict:
    """{flow-state label: L [kg/m^4]} of :func:`his_block`'s branch-flow states.

    The fluid kinetic energy of a flow state x is L (x * FLOW_UNIT)^2 / 2.
    Only the networks are laid out (no state-space matrices are built).
    ``orders`` as in :func:`his_block`.
    """
    return {_flow_state(c, i): lk for c in hyd.circuits
            for i, (_, _, lk, _) in enumerate(
                circuit_network(c, hyd, branches, segments, orders).banks)}


def state_count(hyd: Hydraulics, branches: int = DEFAULT_BRANCHES,
                segments: int = DEFAULT_SEGMENTS, orders: Mapping | None = None) -> int:
    """Number of states of :func:`his_block` at this order, without building it.

    Per circuit: one pressure per node with capacitance and one flow per
    R-L branch, less the volume invariant.

    Examples
    --------
    >>> import hisride
    >>> state_count(hisride.typical().hydraulics)   # + 8 mechanical = 34
    26
    """
    total = 0
    for c in hyd.circuits:
        net = circuit_network(c, hyd, branches, segments, orders)
        total += sum(1 for x in net.caps if x > 0) + len(net.banks) - 1
    return total


def pipe_chain(pipe: Pipe, fluid: Fluid, s, branches: int = DEFAULT_BRANCHES,
               segments: int = DEFAULT_SEGMENTS):
    """Transfer matrix (a, b, c, d) of the rational pipe, as laid out by :class:`Network`.

    ``segments`` Pi-sections, each a shunt of half the section's
    capacitance, the section's R-L bank in series (admittance
    sum_k 1 / (ell (s L_k + R_k))), and the other half; the conventions of
    :mod:`hisride.hydraulics.elements` (inlet pressure and flow from the
    outlet's).

    Parameters
    ----------
    pipe : Pipe
    fluid : Fluid
    s : array_like of complex
        Laplace variable [rad/s], non-zero (the bank of a lossless pipe is
        a short circuit at s = 0).
    branches, segments : int
    """
    s = np.asarray(s, dtype=complex)
    segments = _check_int("segments", segments, 1)
    inert, res = pipe_branches(pipe, fluid, branches)
    ell = pipe.length / segments
    y_half = s * (pipe.area * ell / fluid.bulk_modulus / 2)
    y_series = np.sum(1.0 / (s[..., None] * (inert * ell) + res * ell), axis=-1)
    z = 1.0 / y_series
    one = np.ones_like(s)
    # [[1, 0], [y, 1]] @ [[1, z], [0, 1]] @ [[1, 0], [y, 1]]
    section = (one + z * y_half, z, y_half * (2 + z * y_half), one + z * y_half)
    total = section
    for _ in range(segments - 1):
        total = multiply(total, section)
    return total


def _chain(elements, fluid: Fluid, s, branches, segments, path, orders, cache):
    """Rational transfer matrix of a chain of elements (as elements.chain, pipes rational)."""
    a, b, c, d = (np.full(s.shape, v, dtype=complex) for v in (1.0, 0.0, 0.0, 1.0))
    for i, e in enumerate(elements):
        here = f"{path}.elements[{i}]"
        if isinstance(e, Valve):
            a, b, c, d = a, a * e.resistance + b, c, c * e.resistance + d
        elif isinstance(e, Pipe):
            order = _order_of(here, branches, segments, orders)
            key = (e, order)
            if key not in cache:
                cache[key] = pipe_chain(e, fluid, s, *order)
            a, b, c, d = multiply((a, b, c, d), cache[key])
        elif isinstance(e, Branch):
            ta, tb, tc, td = _chain(e.elements, fluid, s, branches, segments, here, orders, cache)
            sc = s * e.accumulator.capacitance
            y = (tc + td * sc) / (ta + tb * sc)
            a, b, c, d = a + b * y, b, c + d * y, d
        else:  # pragma: no cover - Circuit validates its elements
            raise TypeError(e)
    return a, b, c, d


def volume_stiffness(circuit: Circuit, hyd: Hydraulics, s, branches: int = DEFAULT_BRANCHES,
                     segments: int = DEFAULT_SEGMENTS, orders: Mapping | None = None,
                     cache: dict | None = None) -> np.ndarray:
    """s Z(s) of the rational circuit [Pa/m^3]: :func:`hisride.hydraulics.network.volume_stiffness`
    with every pipe replaced by its rational model.

    This is the frequency response of :func:`circuit_block` (the volume rates
    drawn a_i e_dot_i to the port pressures, times s), evaluated element by
    element without a state space.  At s = 0 the exact static limit
    1 1^T / C_total (the Pi-sections keep every pipe's volume).

    Parameters
    ----------
    circuit : Circuit
        One of ``hyd.circuits``.
    hyd : Hydraulics
    s : array_like of complex, shape (n,)
        Laplace variable [rad/s].
    branches, segments : int
    orders : mapping, optional
        Per-pipe orders, as in :func:`his_block`.
    cache : dict, optional
        Pipe matrices by (pipe, order), valid for one ``s``; reused across
        calls that change only some pipes' orders.

    Returns
    -------
    ndarray of complex, shape (n, 2, 2)
    """
    orders = check_orders(hyd, orders)
    segments = _check_int("segments", segments, 1)
    cache = {} if cache is None else cache
    path = _circuit_path(_circuit_index(circuit, hyd))
    return chain_volume_stiffness(
        circuit, hyd, s,
        lambda x: _chain(circuit.elements, hyd.fluid, x, branches, segments, path, orders, cache))


_HIS_INPUTS = ["e_l", "e_r", "edot_l", "edot_r"]


def circuit_block(circuit: Circuit, hyd: Hydraulics, branches: int = DEFAULT_BRANCHES,
                  segments: int = DEFAULT_SEGMENTS,
                  orders: Mapping | None = None) -> control.StateSpace:
    """One circuit as a passive LTI block with named signals.

    Inputs ``e_l, e_r, edot_l, edot_r`` (the strut extensions [m] and rates
    [m/s]); outputs ``<name>_F_l, <name>_F_r`` (this circuit's share of the
    strut forces [N]) and the pressures of its two chambers
    ``p_<side>_<chamber>`` [Pa].  The forces of all circuits add up to the
    strut forces; :func:`his_block` does that sum.  ``orders`` as in
    :func:`his_block`.
    """
    a, b, c, d, states = _circuit_parts(circuit, hyd, branches, segments,
                                        check_orders(hyd, orders))
    outputs = [f"{circuit.name}_F_l", f"{circuit.name}_F_r"] + \
        [f"p_{p.side}_{p.chamber}" for p in circuit.ports]
    return control.ss(a, b, c, d, inputs=_HIS_INPUTS, outputs=outputs, states=states,
                      name=circuit.name)
