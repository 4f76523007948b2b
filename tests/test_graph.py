"""The exact multi-port network model (hisride.hydraulics.graph), from physics.

Tolerances: the graph model and the chain model evaluate the same exact
element matrices and differ only in rounding, so where both apply they agree
to ~1e-14 (asserted at 1e-12).  The graph's elimination is cancellation-free,
so that holds down to s -> 0, also for the small dynamic (damping) part of
s Z, which the closed forms check to 1e-12.  A plain dense solve, used as an
independent reference, loses about 2 log10(1/(omega R C)) digits of that part
at low frequency; it is compared only from 1 Hz (agreement ~1e-14 there,
asserted at 1e-12).
"""
import numpy as np
import pytest

import hisride
from hisride.car.params import (Car, CarBody, CarCorner, CarHydraulics, Edge, Network, Tap,
                                from_vehicle)
from hisride.errors import ParameterError
from hisride.hydraulics import elements as el
from hisride.hydraulics import coupling, graph
from hisride.hydraulics import network
from hisride.params import (Accumulator, Branch, Circuit, Cylinder, Hydraulics, Pipe, Valve)

TYPICAL = hisride.typical()
FLUID = TYPICAL.hydraulics.fluid
CYL = Cylinder(0.05, 0.025, 2e-4, 1.5e-4)
R_ARM, R_TAP, D_PIPE = 1.5e8, 1.2e8, 0.025
ACC = Accumulator(1.6e-3, 1.5e6, 1.4)
ARM_LENGTH = {"f": 1.0, "r": 1.8}
CORNERS = {"fl": (1.13, 0.74), "fr": (1.13, -0.74), "rl": (-1.47, 0.74), "rr": (-1.47, -0.74)}
# 0-300 Hz on a uniform grid plus a logarithmic low-frequency decade sweep
F_HZ = np.concatenate([[0.0], np.logspace(-4, 0, 200), np.linspace(0.0, 300.0, 3001)[1:]])
S = 2j * np.pi * F_HZ


def _arm(port):
    corner = port.split(".")[0]
    return Edge(port, "hub", (Valve(R_ARM), Pipe(ARM_LENGTH[corner[0]], D_PIPE)))


def _star(name, ports):
    """A star: each port through a valve and a pipe to a hub carrying a tap."""
    return Network(name, tuple(_arm(p) for p in ports),
                   (Tap("hub", Branch(ACC, (Valve(R_TAP),))),))


STAR_A = _star("A", ("fl.lower", "rl.lower", "fr.upper", "rr.upper"))
STAR_B = _star("B", ("fr.lower", "rr.lower", "fl.upper", "rl.upper"))
HYD = CarHydraulics(FLUID, {c: CYL for c in CORNERS}, (STAR_A, STAR_B))
CAR = Car("star", CarBody(1210.0, 390.0, 1920.0),
          tuple(CarCorner(n, x, y, 45.0, 2e5, 100.0, 1.8e4) for n, (x, y) in CORNERS.items()),
          (), HYD)


def _rel(a, b):
    """max |a - b| / max |b| per frequency (a matrix norm, not entrywise)."""
    return np.abs(a - b).max(axis=(-2, -1)) / np.abs(b).max(axis=(-2, -1))


# ------------------------------------------------------------------ against the chain model

def test_typical_circuits_equal_the_chain_model():
    """Network.chain of each first-wave circuit gives the chain model's s Z(s)."""
    car = from_vehicle(TYPICAL)
    for circuit, net in zip(TYPICAL.hydraulics.circuits, car.hydraulics.circuits):
        assert net.ports == tuple(str(p) for p in circuit.ports)
        chain = network.volume_stiffness(circuit, TYPICAL.hydraulics, S)
        nodal = graph.network_volume_stiffness(net, car.hydraulics, S)
        assert _rel(nodal, chain).max() < 1e-12
        assert graph.network_capacitance(net, car.hydraulics) == pytest.approx(
            network.total_capacitance(circuit, TYPICAL.hydraulics), rel=1e-14)


def test_typical_his_stiffness_equals_the_half_car():
    """K_his = sum W^T sZ W in the half-car coordinates (z_left, z_right, z, theta)."""
    car = from_vehicle(TYPICAL)
    k_graph = coupling.his_stiffness(car, S)
    k_chain = network.his_stiffness(TYPICAL.hydraulics, TYPICAL.body.half_spacing, S)
    assert _rel(k_graph, k_chain).max() < 1e-12
    for c_net, c_old in zip(car.hydraulics.circuits, TYPICAL.hydraulics.circuits):
        np.testing.assert_allclose(coupling.displacement_matrix(car, c_net),
                                   network.displacement_matrix(c_old, TYPICAL.hydraulics,
                                                               TYPICAL.body.half_spacing),
                                   rtol=1e-15, atol=0)


def test_four_port_star_with_two_ports_closed_is_a_chain():
    """Pushing no flow into fr.upper and rr.upper, those arms are shunts at the hub.

    The 2x2 block of the star's s Z at (fl.lower, rl.lower) is then the chain
    fl.lower | R | 1.0 m | hub: tap, arm fr, arm rr | 1.8 m | R | rl.lower,
    each closed arm a Branch (pipe, valve) ended by its chamber as an
    'accumulator' of capacitance V / beta (gas volume V, pressure beta, n = 1).
    """
    beta = FLUID.bulk_modulus
    chamber = Accumulator(CYL.volume_upper, beta, 1.0)
    assert chamber.capacitance == CYL.volume_upper / beta
    arm = {L: Branch(chamber, (Pipe(L, D_PIPE), Valve(R_ARM))) for L in (1.0, 1.8)}
    circuit = Circuit("A", ("left.lower", "right.lower"),
                      (Valve(R_ARM), Pipe(1.0, D_PIPE), Branch(ACC, (Valve(R_TAP),)),
                       arm[1.0], arm[1.8], Pipe(1.8, D_PIPE), Valve(R_ARM)))
    half = Hydraulics(FLUID, CYL, CYL, (circuit,))
    chain = network.volume_stiffness(circuit, half, S)
    star = graph.network_volume_stiffness(STAR_A, HYD, S)[:, :2, :2]
    assert STAR_A.ports[:2] == ("fl.lower", "rl.lower")
    assert _rel(star, chain).max() < 1e-12
    # ... and the same chain as a graph (Network.chain: three taps at one junction)
    as_graph = Network.chain("A", "fl.lower", "rl.lower", circuit.elements)
    assert len(as_graph.taps) == 3
    assert _rel(graph.network_volume_stiffness(as_graph, HYD, S), chain).max() < 1e-12


# ------------------------------------------------------------------ reciprocity, passivity

def _dense_reference(net, hyd, s):
    """s Z by a plain dense solve of the nodal equations (nothing symmetric imposed)."""
    nodes = net.nodes
    index = {x: i for i, x in enumerate(nodes)}
    y = np.zeros((s.size, len(nodes), len(nodes)), dtype=complex)
    for e in net.edges:
        ye = graph.edge_admittance(e, hyd.fluid, s)
        ij = [index[e.a], index[e.b]]
        y[:, ij[0], ij[0]] += ye[:, 0, 0]
        y[:, ij[0], ij[1]] += ye[:, 0, 1]
        y[:, ij[1], ij[0]] += ye[:, 1, 0]
        y[:, ij[1], ij[1]] += ye[:, 1, 1]
    for t in net.taps:
        y[:, index[t.node], index[t.node]] += graph.tap_admittance(t, hyd.fluid, s)
    for p in net.ports:
        corner, chamber = p.split(".")
        y[:, index[p], index[p]] += s * hyd.cylinder(corner).volume(chamber) / \
            hyd.fluid.bulk_modulus
    ports = [index[p] for p in net.ports]
    inner = [index[x] for x in nodes if x not in net.ports]
    ypp = y[:, ports][:, :, ports]
    ypj, yjp, yjj = y[:, ports][:, :, inner], y[:, inner][:, :, ports], y[:, inner][:, :, inner]
    schur = ypp - ypj @ np.linalg.solve(yjj, yjp)
    return s[:, None, None] * np.linalg.inv(schur)


@pytest.mark.parametrize("net", [STAR_A, STAR_B], ids=["A", "B"])
def test_star_is_reciprocal(net):
    """Reciprocity: the dense nodal solve, which imposes no symmetry, gives a
    symmetric s Z (every edge's det T = 1), and the graph model equals it.
    From 1 Hz only, where the dense solve is accurate (measured ~1e-14)."""
    s = 2j * np.pi * np.linspace(1.0, 300.0, 600)
    dense = _dense_reference(net, HYD, s)
    assert _rel(dense, dense.transpose(0, 2, 1)).max() < 1e-12
    sz = graph.network_volume_stiffness(net, HYD, s)
    assert _rel(sz, dense).max() < 1e-12
    np.testing.assert_array_equal(sz, sz.transpose(0, 2, 1))


@pytest.mark.parametrize("net", [STAR_A, STAR_B], ids=["A", "B"])
def test_star_is_passive(net):
    """The circuit absorbs power: Re(q^H Z(j omega) q) > 0 for every port flow q.

    Every port flow passes an arm's valve, so the dissipation is strictly
    positive: the Hermitian part of Z = sZ / (j omega) is positive definite.
    """
    w = 2 * np.pi * F_HZ[F_HZ > 0]
    z = graph.network_volume_stiffness(net, HYD, 1j * w) / (1j * w)[:, None, None]
    herm = (z + np.conj(z.transpose(0, 2, 1))) / 2
    eig = np.linalg.eigvalsh(herm)
    assert np.all(eig[:, 0] > 1e-6 * eig[:, -1])


def test_lossless_pipe_between_chambers_absorbs_no_power():
    """A lossless pipe has no dissipation: the Hermitian part of Z(j omega) is 0."""
    net = Network("L", (Edge("fl.lower", "fr.upper", (Pipe(2.0, D_PIPE, "lossless"),)),))
    w = 2 * np.pi * np.linspace(0.5, 300.0, 500)
    z = graph.network_volume_stiffness(net, HYD, 1j * w) / (1j * w)[:, None, None]
    herm = (z + np.conj(z.transpose(0, 2, 1))) / 2
    assert np.abs(herm).max() < 1e-12 * np.abs(z).max()


# ------------------------------------------------------------------ static limit

def test_star_static_limit():
    """s Z(0) = 1 1^T / C_total exactly, approached linearly in omega (the first
    correction is O(omega R C)); the cancellation-free elimination keeps the
    linear trend down to 1e-8 rad/s, where a plain solve has lost every digit."""
    beta = FLUID.bulk_modulus
    pipes = 2 * (1.0 + 1.8) * np.pi * D_PIPE ** 2 / 4
    chambers = 2 * (CYL.volume_lower + CYL.volume_upper)
    c_total = (pipes + chambers) / beta + ACC.capacitance
    assert graph.network_capacitance(STAR_A, HYD) == pytest.approx(c_total, rel=1e-14)
    limit = np.ones((4, 4)) / c_total
    np.testing.assert_array_equal(graph.network_volume_stiffness(STAR_A, HYD, 0.0)[0], limit)
    omega = np.array([1e-4, 1e-5, 1e-6, 1e-7, 1e-8])
    sz = graph.network_volume_stiffness(STAR_A, HYD, 1j * omega)
    err = np.abs(sz - limit).max(axis=(1, 2)) * c_total
    assert err[0] < 1e-4                                  # omega R C ~ 1e-4 * 1.5e8 * 8e-10
    np.testing.assert_allclose(err / omega, err[0] / omega[0], rtol=1e-3)


# ------------------------------------------------------------------ closed forms

def test_lossless_pipe_edge_admittance_closed_form():
    """Y = [[cosh G, -1], [-1, cosh G]] / (Zc sinh G), G = s L / c, Zc = rho c / A."""
    p = Pipe(2.0, D_PIPE, "lossless")
    s = 2j * np.pi * np.linspace(0.5, 300.0, 400) + 3.0
    y = graph.edge_admittance(Edge("fl.lower", "fr.upper", (p,)), FLUID, s)
    g = s * p.length / FLUID.wave_speed
    zc = FLUID.density * FLUID.wave_speed / p.area
    expect = np.empty_like(y)
    expect[:, 0, 0] = expect[:, 1, 1] = np.cosh(g) / (zc * np.sinh(g))
    expect[:, 0, 1] = expect[:, 1, 0] = -1 / (zc * np.sinh(g))
    assert _rel(y, expect).max() < 1e-12
    # between two chambers: s Z = s (Y + s diag(C1, C2))^-1
    net = Network("L", (Edge("fl.lower", "fr.upper", (p,)),))
    cc = np.diag([CYL.volume_lower, CYL.volume_upper]) / FLUID.bulk_modulus
    ref = s[:, None, None] * np.linalg.inv(expect + s[:, None, None] * cc)
    assert _rel(graph.network_volume_stiffness(net, HYD, s), ref).max() < 1e-10


def test_single_valve_between_chambers_closed_form():
    """A valve R between chambers C1, C2 (C_t = C1 + C2, C_s = C1 C2 / C_t, x = s R):

        s Z = 1 1^T / C_t + x / (C_t (1 + x C_s)) [[C2^2/C_t, -C_s], [-C_s, C1^2/C_t]],

    i.e. (diag(C1, C2) + [[1, -1], [-1, 1]] / (s R))^-1, written without
    cancellation.  Its imaginary part (the damping) is tiny against the static
    1 / C_t at low frequency (omega R C ~ 2e-15 at 1e-10 rad/s) and is checked
    on its own to 1e-12: a plain solve gets it wrong by O(1) below 0.01 rad/s.
    """
    net = Network("V", (Edge("fl.lower", "rr.upper", (Valve(R_ARM),)),))
    c1, c2 = CYL.volume_lower / FLUID.bulk_modulus, CYL.volume_upper / FLUID.bulk_modulus
    ct, cs = c1 + c2, c1 * c2 / (c1 + c2)
    s = 1j * np.logspace(-10, 4, 300)
    x = s * R_ARM
    dyn = np.empty((s.size, 2, 2), dtype=complex)
    dyn[:, 0, 0], dyn[:, 1, 1] = c2 ** 2 / ct, c1 ** 2 / ct
    dyn[:, 0, 1] = dyn[:, 1, 0] = -cs
    dyn *= (x / (ct * (1 + x * cs)))[:, None, None]
    sz = graph.network_volume_stiffness(net, HYD, s)
    assert _rel(sz, 1 / ct + dyn).max() < 1e-12
    assert np.max(np.abs(sz.imag - dyn.imag) / np.abs(dyn.imag)) < 1e-12
    y = graph.edge_admittance(net.edges[0], FLUID, s)
    np.testing.assert_allclose(y, np.array([[1, -1], [-1, 1]]) / R_ARM * np.ones((s.size, 1, 1)),
                               rtol=1e-15)


def test_tap_admittance_closed_form():
    """One valve R to an accumulator C: Y = s C / (1 + s R C); no elements: s C."""
    s = 2j * np.pi * np.linspace(0.0, 300.0, 301)
    c = ACC.capacitance
    tap = Tap("hub", Branch(ACC, (Valve(R_TAP),)))
    np.testing.assert_allclose(graph.tap_admittance(tap, FLUID, s), s * c / (1 + s * R_TAP * c),
                               rtol=1e-14, atol=0)
    bare = Tap("hub", Branch(ACC))
    np.testing.assert_allclose(graph.tap_admittance(bare, FLUID, s), s * c, rtol=1e-15, atol=0)


def test_dissipative_edge_admittance_from_the_chain():
    """Y = (1/b) [[d, -1], [-1, a]] of the elements' chain (an asymmetric edge)."""
    edge = Edge("fl.lower", "hub", (Valve(R_ARM), Pipe(1.8, D_PIPE), Valve(3e7)))
    s = 2j * np.pi * np.linspace(0.0, 300.0, 301)
    a, b, c, d = el.chain(edge.elements, FLUID, s)
    y = graph.edge_admittance(edge, FLUID, s)
    expect = np.stack([np.stack([d, -np.ones_like(d)], -1), np.stack([-np.ones_like(a), a], -1)],
                      -2) / b[:, None, None]
    assert _rel(y, expect).max() < 1e-13


# ------------------------------------------------------------------ the car

def test_star_car_his_stiffness():
    """K_his = sum_c W_c^T sZ_c W_c in (z_fl, z_fr, z_rl, z_rr, z, theta, phi)."""
    s = 2j * np.pi * np.array([0.0, 1.0, 10.0, 100.0])
    k = coupling.his_stiffness(CAR, s)
    assert k.shape == (4, 7, 7)
    direct = sum(np.einsum("ia,nij,jb->nab", coupling.displacement_matrix(CAR, c),
                           graph.network_volume_stiffness(c, HYD, s), coupling.displacement_matrix(CAR, c))
                 for c in HYD.circuits)
    assert _rel(k, direct).max() < 1e-13
    w = coupling.displacement_matrix(CAR, STAR_A)
    np.testing.assert_allclose(coupling.port_areas(STAR_A, HYD),
                               [CYL.area_lower, CYL.area_lower, -CYL.area_upper, -CYL.area_upper])
    # fl.lower: e_fl = z + y theta - x phi - z_fl, times +A_p
    np.testing.assert_allclose(w[0], CYL.area_lower * np.array([-1, 0, 0, 0, 1, 0.74, -1.13]))
    # statics: a pure heave of the body moves each circuit's volume by
    # (2 A_p - 2 A_a) z, so K_zz(0) = 2 (2 A_p - 2 A_a)^2 / C_total
    dv = 2 * (CYL.area_lower - CYL.area_upper)
    assert k[0, 4, 4].real == pytest.approx(2 * dv ** 2 / graph.network_capacitance(STAR_A, HYD),
                                            rel=1e-12)
    np.testing.assert_array_equal(coupling.his_stiffness(CAR.without_hydraulics(), s),
                                  np.zeros((4, 7, 7)))


# ------------------------------------------------------------------ errors

def test_bad_input_raises_parameter_error():
    with pytest.raises(ParameterError, match="s"):
        graph.network_volume_stiffness(STAR_A, HYD, [1j, np.nan])
    with pytest.raises(ParameterError, match="1-D"):
        graph.network_volume_stiffness(STAR_A, HYD, np.ones((2, 2)) * 1j)
    with pytest.raises(ParameterError, match="complex"):
        graph.network_volume_stiffness(STAR_A, HYD, "fast")
    with pytest.raises(ParameterError, match="Network"):
        graph.network_volume_stiffness(TYPICAL.hydraulics.circuits[0], HYD, 1j)
    with pytest.raises(ParameterError, match="CarHydraulics"):
        graph.network_volume_stiffness(STAR_A, TYPICAL.hydraulics, 1j)
    no_cyl = Network("X", (Edge("fl.lower", "zz.upper", (Valve(R_ARM),)),))
    with pytest.raises(ParameterError, match="cylinder"):
        graph.network_volume_stiffness(no_cyl, HYD, 1j)
    with pytest.raises(ParameterError, match="corner"):
        coupling.displacement_matrix(from_vehicle(TYPICAL), STAR_A)
    with pytest.raises(ParameterError, match="hydraulics"):
        coupling.displacement_matrix(CAR.without_hydraulics(), STAR_A)
    short = Edge("fl.lower", "hub", (Pipe(1.0, D_PIPE, "lossless"),))
    with pytest.raises(ParameterError, match="short circuit"):
        graph.edge_admittance(short, FLUID, 0.0)
    with pytest.raises(ParameterError, match="Tap"):
        graph.tap_admittance(short, FLUID, 1j)


def test_a_batch_of_designs_equals_each_design_solved_alone():
    from hisride.hydraulics.graph import batch_volume_stiffness, network_volume_stiffness
    from hisride.sweep.paths import apply, build, vehicle_dict
    car = hisride.preset("full_car_roll_his")
    data = vehicle_dict(car)
    edge = "hydraulics.circuits[0].edges[1].elements[{}].{}"
    paths = [edge.format(0, "resistance"), edge.format(1, "diameter"),
             "hydraulics.circuits[0].taps[0].accumulator.gas_volume"]
    rows = np.array([[4e7, 0.015, 8e-4], [6e8, 0.03, 3e-3], [1.5e8, 0.025, 1.6e-3]])
    s = 2j * np.pi * np.linspace(0.1, 40.0, 57)
    net, hyd = car.hydraulics.circuits[0], car.hydraulics
    tap = net.taps[0].branch.accumulator
    caps = rows[:, 2] / (tap.polytropic_index * tap.pressure)
    over = {("edge", 1): [rows[:, 0][:, None], {"diameter": rows[:, 1][:, None]}],
            ("tap", 0): (None, caps[:, None])}
    got = batch_volume_stiffness(net, hyd, s, over, len(rows))
    for b, row in enumerate(rows):
        one = build(apply(data, paths, row)).hydraulics
        want = network_volume_stiffness(one.circuits[0], one, s).transpose(1, 2, 0)
        # the same arithmetic, only broadcast: rounding
        np.testing.assert_allclose(got[:, :, b], want, rtol=1e-12, atol=0)
        np.testing.assert_allclose(got[:, :, b], np.swapaxes(got[:, :, b], 0, 1), rtol=1e-14)
