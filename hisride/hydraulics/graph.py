"""Exact multi-port model of a hydraulic network of any shape (nodal analysis).

A :class:`~hisride.car.params.Network` is a graph: its nodes are chamber
ports (``"fl.lower"``) and junctions, its edges series chains of Valves and
Pipes, its taps accumulators behind a branch at a node.  Every pressure p [Pa]
is the perturbation about the circuit's mean pressure, every flow q [m^3/s] a
volume flow.

Elements
--------
An edge read from node a to node b has the chain matrix
T = [[a, b], [c, d]] (:func:`hisride.hydraulics.elements.chain`,
det T = 1, ``[p_a, q_a] = T [p_b, q_b]`` with q_b leaving at b).  Solving for
the flows pushed *into* the edge at both ends gives its 2x2 admittance::

    [q_a ]        1  [ d  -1] [p_a]
    [-q_b]  =  --- · [-1   a] [p_b]        (symmetric: det T = 1 is reciprocity)
                b

A tap (branch chain T, accumulator Y_acc = s C_acc) is a shunt to the mean
pressure of input admittance (c + d Y_acc) / (a + b Y_acc); each port carries
the shunt s V / beta of its chamber.

Nodal analysis
--------------
With the flows q_n pushed into the circuit at the nodes (zero at junctions),
``q = Y_N(s) p``, Y_N the sum of the edges' admittances placed at their end
nodes plus the shunts on the diagonal.  Eliminating the junctions (Schur
complement) leaves the port admittance Y_P(s); the *volume stiffness* is

    s Z(s) = s Y_P(s)^-1 = (Y_P(s) / s)^-1        [Pa/m^3],

the port pressures per volume pushed in.  At low frequency Y_N / s is a
Laplacian of weights 1/(s b) -> infinity plus capacitances of order V/beta:
its rows nearly sum to zero, and a plain dense solve loses about
2 log10(1 / (omega R C)) digits of the dynamic part s Z - 1 1^T / C_total,
the part that carries the damping (a valve between two cylinder chambers,
omega R C = 2e-5 at 1 rad/s: 6 digits there, every digit below 0.01 rad/s).
The model is therefore computed in the *Laplacian-plus-shunt*
form of Y_N / s, off-diagonal weights w_ij = -(Y_N/s)_ij and row sums u_i,
which are formed without cancellation (for an edge u_a = (d - 1)/(s b),
u_b = (a - 1)/(s b), with a - 1 and d - 1 carried through the chain product
and a pipe's cosh G - 1 = sinh^2 G / (cosh G + 1)).  Gaussian elimination in
that form (Grassmann-Taksar-Heyman) updates

    w_ij += w_ik w_kj / d_k,   u_i += w_ik u_k / d_k,   d_k = u_k + sum_j w_kj,

first over the junctions (the Schur complement) and then over the ports,
giving Y_P / s = L D L^T and s Z = L^-T D^-1 L^-1 (row sums are never formed
by subtraction).  At low frequency all the weights share one phase
(1 / (j omega R)) and all the shunts another (real capacitances), so no sum
cancels and s Z keeps full relative accuracy, its small dynamic part
included, down to s -> 0, where it tends to 1 1^T / C_total; s = 0 itself
returns that exact limit.  Without pivoting the elimination is stable because the network is
passive (Re Y_N(j omega) is positive semidefinite, cf. complex symmetric
matrices with positive definite real part).  All of it is vectorised over
frequency: the only Python loops run over the nodes.

The car's side of it (strut extensions drawing volume from the ports, the
pressures pushing back) is :mod:`hisride.hydraulics.coupling`.

A Network's nodal admittance is infinite where an edge's series term b
vanishes: a lossless-pipe-only edge at s = 0, or a lossless pipe at its
half-wave frequencies omega L / c = k pi.  Lossy edges never have b = 0 on
the j omega axis.
"""

from __future__ import annotations

import numpy as np

from ..car.params import CarHydraulics, Edge, Network, Tap, is_port
from ..errors import ParameterError
from ..params import Fluid, Pipe, Valve
from . import elements as el

__all__ = ["edge_admittance", "tap_admittance", "network_capacitance",
           "network_volume_stiffness", "batch_volume_stiffness", "signature",
           "port_volume_stiffness"]


# --------------------------------------------------------------------- input checks

def _laplace(s) -> np.ndarray:
    """``s`` as a 1-D complex array [rad/s]; ParameterError unless finite, <= 1-D."""
    try:
        arr = np.asarray(s, dtype=complex)
    except (TypeError, ValueError):
        raise ParameterError("s", s, "must be an array of complex numbers [rad/s]") from None
    if arr.ndim > 1:
        raise ParameterError("s", f"<array of shape {arr.shape}>",
                             "must be a scalar or a 1-D array of complex frequencies [rad/s]")
    arr = np.atleast_1d(arr)
    if not np.all(np.isfinite(arr)):
        raise ParameterError("s", arr[~np.isfinite(arr)][:3].tolist(),
                             "must be finite complex frequencies [rad/s]")
    return arr


def _check(value, cls, where: str):
    if not isinstance(value, cls):
        raise ParameterError(where, value, f"must be a {cls.__name__}")


# --------------------------------------------------------------------- element chains

def _pipe_matrix(p: Pipe, fluid: Fluid, s: np.ndarray, cache: dict):
    """The pipe's (a, b, c, d), shared with :func:`elements.chain` through ``cache``."""
    if p not in cache:
        key = ("friction", p.radius, p.friction)
        if key not in cache and p.friction != "lossless":
            cache[key] = el.pipe_friction_factor(p, fluid, np.where(s == 0, 1.0, s))
        cache[p] = el.pipe(p, fluid, s, cache.get(key))
    return cache[p]


def _excess_chain(elements, fluid: Fluid, s: np.ndarray, cache: dict, values=None):
    """The chain T - I = [[e, b], [c, f]] of a series of Valves and Pipes.

    Returns (e, b, c, f) = (a - 1, b, c, d - 1), built without cancellation
    (the shunt parts (d - 1)/b and (a - 1)/b of the admittance need a - 1 and
    d - 1 to full relative accuracy as s -> 0, where a, d -> 1)::

        (I + E1)(I + E2) - I = E1 + E2 + E1 E2.

    ``values`` (one entry per element, None for "the element's own"): a
    valve's resistance, or a pipe's {"length": .., "diameter": ..} (either or
    both), to use instead, scalars or arrays broadcasting against ``s`` (a
    batch of designs, e.g. shape (n_designs, 1)); then nothing is cached.
    """
    key = ("graph-excess", tuple(elements))
    if values is None and key in cache:
        return cache[key]
    total = None
    for k, element in enumerate(elements):
        if isinstance(element, Valve):
            r = element.resistance if values is None or values[k] is None else values[k]
            if total is None:
                zero = np.zeros(np.broadcast(s, r).shape, dtype=complex)
                total = (zero, zero + r, zero, zero)
            else:                                   # @ [[1, R], [0, 1]]
                e, b, c, f = total
                total = (e, b + r * (1 + e), c, f + r * c)
            continue
        if not isinstance(element, Pipe):
            raise ParameterError("element", element, "must be a Valve or a Pipe")
        if values is None or values[k] is None:
            a2, b2, c2, _ = _pipe_matrix(element, fluid, s, cache)
        else:
            a2, b2, c2, _ = _pipe_values(element, values[k], fluid, s, cache)
        # cosh G - 1 = sinh^2 G / (cosh G + 1), or directly where cosh G ~ -1
        plus = a2 + 1
        e2 = b2 * c2 / plus
        near = np.abs(plus) < 0.5
        if np.any(near):
            e2[near] = a2[near] - 1
        if total is None:
            total = (e2, b2, c2, e2)
        else:
            e, b, c, f = total
            total = (e + e2 * (1 + e) + b * c2, b * (1 + e2) + b2 * (1 + e),
                     c * (1 + e2) + c2 * (1 + f), f + e2 * (1 + f) + c * b2)
    if values is None:
        cache[key] = total
    return total


def _pipe_values(p: Pipe, given: dict, fluid: Fluid, s: np.ndarray, cache: dict):
    """The pipe's (a, b, c, d) with its length and/or diameter replaced by
    ``given`` (arrays over a batch of designs); the friction factor is the
    pipe's own (cached) unless the diameter changes."""
    from types import SimpleNamespace
    length = given.get("length", p.length)
    if "diameter" in given:
        radius = 0.5 * np.asarray(given["diameter"], dtype=float)
        stand_in = SimpleNamespace(length=length, radius=radius, area=np.pi * radius ** 2,
                                   friction=p.friction)
        return el.pipe(stand_in, fluid, s)
    key = ("friction", p.radius, p.friction)
    if key not in cache and p.friction != "lossless":
        cache[key] = el.pipe_friction_factor(p, fluid, np.where(s == 0, 1.0, s))
    stand_in = SimpleNamespace(length=length, radius=p.radius, area=p.area, friction=p.friction)
    return el.pipe(stand_in, fluid, s, cache.get(key))


def edge_admittance(edge: Edge, fluid: Fluid, s, cache: dict | None = None) -> np.ndarray:
    """Admittance of an edge: flows pushed into it at both ends per end pressures.

    With the chain T = [[a, b], [c, d]] of the edge's elements from ``edge.a``
    to ``edge.b`` (det T = 1)::

        [q_a, q_b]^T = Y [p_a, p_b]^T,    Y = (1/b) [[d, -1], [-1, a]]

    [m^3/(Pa s)].  For a valve R: Y = (1/R) [[1, -1], [-1, 1]]; for a lossless
    pipe: Y = [[cosh G, -1], [-1, cosh G]] / (Zc sinh G), G = s L / c,
    Zc = rho c / A.

    Parameters
    ----------
    edge : Edge
    fluid : Fluid
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s]; s = 0 is allowed (pipes are then their
        Poiseuille resistance) unless the edge holds only lossless pipes.
    cache : dict, optional
        Shared results for one ``s`` and ``fluid`` (see
        :func:`hisride.hydraulics.elements.chain`).

    Returns
    -------
    ndarray of complex, shape (n, 2, 2)

    Raises
    ------
    ParameterError
        For a bad ``edge``, ``fluid`` or ``s``, or where b = 0 (a short
        circuit has no admittance).
    """
    _check(edge, Edge, "edge")
    _check(fluid, Fluid, "fluid")
    s = _laplace(s)
    e, b, c, f = _excess_chain(edge.elements, fluid, s, {} if cache is None else cache)
    if np.any(b == 0):
        raise ParameterError("s", s[b == 0][:3].tolist(),
                             f"edge {edge.a}-{edge.b} has no series impedance there (a "
                             "short circuit: lossless pipes at s = 0); its admittance is "
                             "infinite")
    inv = 1.0 / b
    out = np.empty(s.shape + (2, 2), dtype=complex)
    out[:, 0, 0] = inv * (1 + f)
    out[:, 1, 1] = inv * (1 + e)
    out[:, 0, 1] = out[:, 1, 0] = -inv
    return out


def _tap_chain(tap: Tap, fluid: Fluid, s: np.ndarray, cache: dict, values=None):
    """The branch chain (a, b, c, d) of a tap, from :func:`_excess_chain` as an
    edge's (``values`` likewise); the identity for a branch of no elements."""
    if not tap.branch.elements:
        one = np.ones(s.shape, dtype=complex)
        return one, 0 * one, 0 * one, one
    e, b, c, f = _excess_chain(tap.branch.elements, fluid, s, cache, values)
    return 1 + e, b, c, 1 + f


def tap_admittance(tap: Tap, fluid: Fluid, s, cache: dict | None = None) -> np.ndarray:
    """Input admittance of a tap: its branch chain ended by the accumulator.

    With the branch chain T = [[a, b], [c, d]] (node to accumulator) and the
    accumulator Y_acc = s C_acc (C_acc = V_g / (n p_m))::

        Y_tap = (c + d Y_acc) / (a + b Y_acc)        [m^3/(Pa s)],

    s C_acc / (1 + s R C_acc) for a single valve R.

    Parameters
    ----------
    tap : Tap
    fluid : Fluid
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s].
    cache : dict, optional

    Returns
    -------
    ndarray of complex, shape (n,)
    """
    _check(tap, Tap, "tap")
    _check(fluid, Fluid, "fluid")
    s = _laplace(s)
    a, b, c, d = _tap_chain(tap, fluid, s, {} if cache is None else cache)
    y = s * tap.branch.accumulator.capacitance
    return (c + d * y) / (a + b * y)


def _tap_over_s(tap: Tap, fluid: Fluid, s: np.ndarray, s_safe: np.ndarray,
                cache: dict, values=None, capacitance=None) -> np.ndarray:
    """Y_tap / s = (c / s + d C_acc) / (a + b s C_acc) [m^3/Pa]; ``s_safe`` is
    ``s`` with its zeros replaced by 1 (those points are not used).  With
    ``values`` (as :func:`_excess_chain`) or ``capacitance`` (C_acc
    [m^3/Pa], scalar or array broadcasting against ``s``) given, those instead
    of the tap's own."""
    cap = tap.branch.accumulator.capacitance if capacitance is None else capacitance
    a, b, c, d = _tap_chain(tap, fluid, s, cache, values)
    return (c / s_safe + d * cap) / (a + b * s * cap)


# --------------------------------------------------------------------- capacitance

def _chamber_capacitance(net: Network, hyd: CarHydraulics) -> np.ndarray:
    beta = hyd.fluid.bulk_modulus
    out = []
    for port in net.ports:
        corner, chamber = port.split(".")
        out.append(hyd.cylinder(corner).volume(chamber) / beta)
    return np.array(out)


def _pipe_volume(elements) -> float:
    return sum(e.volume for e in elements if isinstance(e, Pipe))


def network_capacitance(net: Network, hyd: CarHydraulics) -> float:
    """Total capacitance of a circuit [m^3/Pa].

    C_total = sum_ports V_ch / beta + sum_edges V_pipe / beta
    + sum_taps (C_acc + V_pipe,branch / beta): the quasi-static pressure rise
    per volume pushed in is 1 / C_total, and s Z(0) = 1 1^T / C_total.

    Parameters
    ----------
    net : Network
    hyd : CarHydraulics
        Its fluid and the cylinders of the ports' corners.

    Returns
    -------
    float
    """
    _check(net, Network, "net")
    _check(hyd, CarHydraulics, "hyd")
    beta = hyd.fluid.bulk_modulus
    total = sum(_pipe_volume(e.elements) for e in net.edges) / beta
    for t in net.taps:
        total += t.branch.accumulator.capacitance + _pipe_volume(t.branch.elements) / beta
    return float(total + _chamber_capacitance(net, hyd).sum())


def signature(net: Network, hyd: CarHydraulics) -> tuple:
    """A key equal for two networks that differ only in the names of their nodes:
    nodes numbered in order of first appearance (ports carry their chamber
    volume instead of their name), edges and taps with their elements.  Two
    networks with one signature have the same s Z(s), port for port in
    ``net.ports`` order (junctions-first elimination keeps the port order)."""
    index = {n: i for i, n in enumerate(net.nodes)}
    ports = tuple(hyd.cylinder(p.split(".")[0]).volume(p.split(".")[1]) for p in net.ports)
    edges = tuple((index[e.a], index[e.b], e.elements) for e in net.edges)
    taps = tuple((index[t.node], t.branch) for t in net.taps)
    kinds = tuple(is_port(n) for n in net.nodes)
    return ports, kinds, edges, taps


# --------------------------------------------------------------------- nodal analysis

def _edge_over_s(edge: Edge, fluid: Fluid, s: np.ndarray, s_safe: np.ndarray, cache: dict,
                 values=None):
    """Y_edge / s as (1/(s b), (d - 1)/(s b), (a - 1)/(s b)): the weight and the
    shunt parts at ends a and b [m^3/Pa]; finite junk where s = 0 (unused).
    ``values``: as :func:`_excess_chain` (not cached)."""
    key = ("graph-edge/s", edge.elements)
    if values is not None or key not in cache:
        e, b, c, f = _excess_chain(edge.elements, fluid, s, cache, values)
        g = 1.0 / (s_safe * np.where(s == 0, 1.0, b))
        if values is not None:
            return g, f * g, e * g
        cache[key] = (g, f * g, e * g)
    return cache[key]


def _nodal(net: Network, hyd: CarHydraulics, s: np.ndarray, cache: dict,
           overrides: dict | None = None, shape: tuple | None = None):
    """Y_N / s in Laplacian-plus-shunt form, nodes ordered junctions first.

    ``s`` may hold zeros (the elements are evaluated there, so ``cache`` is
    the ordinary one of :func:`elements.chain`); the nodal entries there are
    finite placeholders.  Returns (w, u, n_junctions): w (N, N, n) the weights -(Y_N/s)_ij, kept in
    the strict upper triangle i < j only (w is symmetric) [m^3/Pa]; u (N, n)
    the row sums [m^3/Pa].  Frequency is the last axis, so every update is a
    contiguous vector operation.

    ``overrides`` (a batch of designs): {("edge", i): values,
    ("tap", j): (values, capacitance)} for edge i and tap j of the
    network (as :func:`_excess_chain` and :func:`_tap_over_s`) and
    {("chambers",): the ports' chamber capacitances V / beta}, with arrays
    broadcasting against ``s`` to ``shape`` (the trailing shape of w and u,
    e.g. (n_designs, n)).
    """
    fluid = hyd.fluid
    overrides = overrides or {}
    shape = s.shape if shape is None else tuple(shape)
    s_safe = np.where(s == 0, 1.0, s)
    junctions = [x for x in net.nodes if x not in net.ports]
    order = junctions + list(net.ports)
    index = {x: i for i, x in enumerate(order)}
    size = len(order)
    w = np.zeros((size, size) + shape, dtype=complex)
    u = np.zeros((size,) + shape, dtype=complex)
    for k, edge in enumerate(net.edges):
        g, ua, ub = _edge_over_s(edge, fluid, s, s_safe, cache, overrides.get(("edge", k)))
        i, j = index[edge.a], index[edge.b]
        w[min(i, j), max(i, j)] += g
        u[i] += ua
        u[j] += ub
    for k, tap in enumerate(net.taps):
        res, cap = overrides.get(("tap", k), (None, None))
        u[index[tap.node]] += _tap_over_s(tap, fluid, s, s_safe, cache, res, cap)
    chambers = overrides.get(("chambers",))
    if chambers is None:
        chambers = _chamber_capacitance(net, hyd).reshape((-1,) + (1,) * len(shape))
    u[len(junctions):] += chambers
    return w, u, len(junctions)


def _eliminate(w: np.ndarray, u: np.ndarray, k: int):
    """One GTH elimination step on node k (in place on nodes > k): (d_k, l_k).

    d_k = u_k + sum_{j>k} w_kj, l_ik = w_ki / d_k, then for k < i < j
    w_ij += l_ik w_kj and u_i += l_ik u_k (upper triangle only).
    """
    d = u[k] + w[k, k + 1:].sum(axis=0)
    l = w[k, k + 1:] * (1.0 / d)
    for i in range(k + 1, w.shape[0] - 1):
        w[i, i + 1:] += l[i - k - 1] * w[k, i + 1:]
    u[k + 1:] += l * u[k]
    return d, l


def port_volume_stiffness(w: np.ndarray, u: np.ndarray, nj: int) -> np.ndarray:
    """(Y_P / s)^-1 from the Laplacian-plus-shunt form of Y_N / s (in place).

    ``w`` (N, N, n) weights in the strict upper triangle, ``u`` (N, n) row sums,
    the first ``nj`` nodes junctions: they are eliminated (the Schur complement),
    the ports factored as Y_P / s = L D L^T and s Z = L^-T D^-1 L^-1 returned,
    shape (P, P, n) (frequency last), complex symmetric.
    """
    n = w.shape[-1]
    for k in range(nj):                                  # the Schur complement
        _eliminate(w, u, k)
    ports = w.shape[0] - nj
    # Y_P / s = L D L^T (L unit lower, L_ik = -l_ik); x holds the rows of L^-1:
    # row i = e_i + sum_{k<i} l_ik (row k).
    x = np.zeros((ports, ports, n), dtype=complex)
    out = np.zeros((ports, ports, n), dtype=complex)
    for m in range(ports):
        k = nj + m
        x[m, m] += 1.0
        if m + 1 < ports:
            d, l = _eliminate(w, u, k)
            # row m of L^-1 is zero beyond column m
            x[m + 1:, :m + 1] += l[:, None] * x[None, m, :m + 1]
        else:
            d = u[k]
        xd = x[m, :m + 1] * (1.0 / d)
        for i in range(m + 1):                           # L^-T D^-1 L^-1, upper half
            out[i, i:m + 1] += xd[i] * x[m, i:m + 1]
    for i in range(ports):
        out[i + 1:, i] = out[i, i + 1:]                  # complex symmetric
    return out


def network_volume_stiffness(net: Network, hyd: CarHydraulics, s,
                             cache: dict | None = None) -> np.ndarray:
    """s Z(s) of a network: port pressures per volume pushed in [Pa/m^3].

    The nodal admittance Y_N(s) of all nodes (edges
    (1/b) [[d, -1], [-1, a]], taps (c + d s C_acc)/(a + b s C_acc), chamber
    shunts s V / beta at the ports), the junctions eliminated by the Schur
    complement Y_P = Y_PP - Y_PJ Y_JJ^-1 Y_JP, and

        s Z(s) = (Y_P(s) / s)^-1,

    computed in the cancellation-free Laplacian-plus-shunt form described in
    the module docstring (full relative accuracy as s -> 0), vectorised over
    frequency.

    Parameters
    ----------
    net : Network
    hyd : CarHydraulics
        The fluid and the cylinders (chamber volumes) of the ports' corners.
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s]; s = 0 gives the exact static limit
        1 1^T / C_total (:func:`network_capacitance`).
    cache : dict, optional
        Shared element results for this ``s`` and fluid (equal pipes and
        chains of several circuits are evaluated once); the same kind of
        cache as :func:`hisride.hydraulics.elements.chain` takes.

    Returns
    -------
    ndarray of complex, shape (n, P, P)
        Ports in the order ``net.ports``; complex symmetric (reciprocity).

    Raises
    ------
    ParameterError
        For a bad ``net``, ``hyd`` or ``s``, or a port whose corner has no
        cylinder in ``hyd``.
    """
    _check(net, Network, "net")
    _check(hyd, CarHydraulics, "hyd")
    return np.ascontiguousarray(_volume_stiffness_t(net, hyd, _laplace(s), cache)
                                .transpose(2, 0, 1))


def batch_volume_stiffness(net: Network, hyd: CarHydraulics, s, overrides: dict,
                           n_designs: int, cache: dict | None = None) -> np.ndarray:
    """s Z(s) of one network for a batch of designs whose elements differ.

    The solve of :func:`network_volume_stiffness` on the flattened
    (design, frequency) axis, with the values ``overrides`` gives per design
    (see :func:`_nodal`: valve resistances, pipe lengths and diameters,
    accumulator capacitances, chamber capacitances; arrays of shape
    (n_designs, 1) or (P, n_designs, 1)).

    Parameters
    ----------
    net : Network
    hyd : CarHydraulics
    s : array_like of complex, shape (n,)
        Non-zero Laplace variable [rad/s] (the static limit is
        1 1^T / C_total, per design).
    overrides : dict
    n_designs : int
    cache : dict, optional
        Shared frequency-only element results (pipes nothing varies).

    Returns
    -------
    ndarray of complex, shape (P, P, n_designs, n)
    """
    _check(net, Network, "net")
    _check(hyd, CarHydraulics, "hyd")
    s = _laplace(s)
    if np.any(s == 0):
        raise ParameterError("s", 0, "must be non-zero for a batch (its static limit is "
                                     "1 1^T / C_total per design)")
    w, u, nj = _nodal(net, hyd, s, {} if cache is None else cache, overrides,
                      (n_designs, s.size))
    size, ports = w.shape[0], len(net.ports)
    out = port_volume_stiffness(w.reshape(size, size, -1), u.reshape(size, -1), nj)
    return out.reshape(ports, ports, n_designs, s.size)


def _volume_stiffness_t(net: Network, hyd: CarHydraulics, s: np.ndarray, cache) -> np.ndarray:
    """:func:`network_volume_stiffness` with frequency last, (P, P, n)."""
    cache = {} if cache is None else cache
    w, u, nj = _nodal(net, hyd, s, cache)
    out = port_volume_stiffness(w, u, nj)
    zero = s == 0
    if np.any(zero):
        out[:, :, zero] = 1.0 / network_capacitance(net, hyd)
    return out
