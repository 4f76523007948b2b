"""The rational LTI block of graph networks (hisride.hydraulics.rational_graph).

Tolerances: identities of the same lumped network (two-corner case against
rational.py, block against graph_volume_stiffness) to 1e-9 relative; the
rational model against the exact graph model within the issue's self-sized
1 % bound over 0-20 Hz (measured numbers in the comments).
"""

from __future__ import annotations

import numpy as np
import pytest

import hisride
from hisride.car import CarHydraulics, Network, from_vehicle
from hisride.car import mechanics as mech
from hisride.car import model
from hisride.car.io import preset
from hisride.accuracy import entry_errors
from hisride.errors import ParameterError
from hisride.hydraulics import coupling, graph, rational
from hisride.hydraulics import rational_graph as rg

F_BAND = np.linspace(0.0, 20.0, 2001)          # Hz, the 0-20 Hz band


def _frf(sys, s, modal=False):
    """C (sI - A)^-1 B + D, shape (n, outputs, inputs).

    ``modal``: through the eigendecomposition of A (fast on dense grids, accurate
    to round-off times the eigenvector condition, ample for the 1 % checks);
    otherwise one solve per frequency (the 1e-9 identities).
    """
    a, b, c, d = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if modal:
        lam, vec = np.linalg.eig(a)
        cv, vb = c @ vec, np.linalg.solve(vec, b)
        return np.einsum("ok,nk,ki->noi", cv, 1.0 / (s[:, None] - lam[None]), vb) + d
    eye = np.eye(a.shape[0])
    x = np.linalg.solve(s[:, None, None] * eye - a, np.broadcast_to(b, (s.size,) + b.shape))
    return c @ x + d


def _strut_matrix(car, net):
    """A: signed port areas placed at the ports' corners, shape (P, n_corners)."""
    areas = coupling.port_areas(net, car.hydraulics)
    index = {c: i for i, c in enumerate(car.corner_names)}
    out = np.zeros((len(net.ports), len(index)))
    for k, port in enumerate(net.ports):
        out[k, index[port.split(".")[0]]] = areas[k]
    return out


def _block_ks(sys, s, nc, modal=False):
    """Strut-space stiffness of the block: F = -K_s e with edot = s e."""
    h = _frf(sys, s, modal)
    return -(h[:, :nc, :nc] + s[:, None, None] * h[:, :nc, nc:2 * nc])


def _exact_ks(car, s):
    """K_s(s) = sum_circuits A^T sZ(s) A of the exact graph model."""
    out = 0
    for net in car.hydraulics.circuits:
        a = _strut_matrix(car, net)
        out = out + a.T[None] @ graph.network_volume_stiffness(net, car.hydraulics, s) @ a[None]
    return out


def _rel_err(approx, exact):
    """max over frequency of ||approx - exact||_2 / ||exact||_2."""
    return float(np.max(np.linalg.norm(approx - exact, 2, axis=(1, 2))
                        / np.linalg.norm(exact, 2, axis=(1, 2))))


@pytest.fixture(scope="module")
def full_car():
    return preset("full_car_roll_his")


@pytest.fixture(scope="module")
def two_corner():
    v = hisride.typical()
    return v, from_vehicle(v)


# ------------------------------------------------------------ the two-corner case

def test_two_corner_block_is_the_half_car_block(two_corner):
    v, car = two_corner
    g = rg.graph_block(car)
    r = rational.his_block(v.hydraulics)
    assert g.nstates == rational.state_count(v.hydraulics) == rg.graph_state_count(car) == 26
    pg, pr = np.sort_complex(g.poles()), np.sort_complex(r.poles())
    assert np.max(np.abs(pg - pr) / np.abs(pr)) < 1e-9
    assert g.input_labels == ["e_left", "e_right", "edot_left", "edot_right"]
    assert g.output_labels[:2] == ["F_left", "F_right"]
    # the pressure outputs carry the half-car's names, in the same order
    assert g.output_labels[2:] == r.output_labels[2:]
    s = 2j * np.pi * np.concatenate([[0.0], np.logspace(-3, 3, 300)])
    hg, hr = _frf(g, s), _frf(r, s)
    scale = np.max(np.abs(hr), axis=0)
    assert np.all(scale[:2] > 0)
    assert np.max(np.abs(hg - hr) / scale) < 1e-9


def test_state_names_and_zero_feedthrough(full_car):
    sys = rg.graph_block(full_car, name="hyd")
    assert sys.name == "hyd"
    assert len(set(sys.state_labels)) == sys.nstates == rg.graph_state_count(full_car)
    assert all(lab.split("_")[0] in ("A", "B") and lab.split("_")[1][0] in "pq"
               for lab in sys.state_labels)
    # one pressure per circuit removed: the largest capacitance, the accumulator
    for net in full_car.hydraulics.circuits:
        lumped = rg.graph_lumped(net, full_car.hydraulics)
        n_p = sum(1 for x in lumped.caps if x > 0)
        kept = [lab for lab in sys.state_labels if lab.startswith(f"{net.name}_p")]
        assert len(kept) == n_p - 1
    nc = len(full_car.corners)
    assert np.all(np.asarray(sys.D)[:, nc:] == 0)      # D = 0 from edot
    assert sys.output_labels[:nc] == [f"F_{c}" for c in full_car.corner_names]
    assert sys.output_labels[nc:nc + 4] == ["p_fl_lower", "p_rl_lower", "p_fr_upper",
                                            "p_rr_upper"]


def test_corner_without_cylinder_has_zero_columns(full_car):
    v = hisride.typical()
    circuit = v.hydraulics.circuits[0]
    net = Network.chain("front", "fl.lower", "fr.upper", circuit.elements)
    cyl = v.hydraulics.cylinder_left
    car = full_car.without_hydraulics("front-only")
    from dataclasses import replace
    car = replace(car, hydraulics=CarHydraulics(v.hydraulics.fluid,
                                                {"fl": cyl, "fr": cyl}, (net,)))
    sys = rg.graph_block(car)
    b, c = np.asarray(sys.B), np.asarray(sys.C)
    for k in (2, 3, 6, 7):                             # e_rl, e_rr, edot_rl, edot_rr
        assert np.all(b[:, k] == 0)
    assert np.all(c[2:4] == 0)                         # F_rl, F_rr
    # and it is the half-car circuit A again
    assert sys.nstates == rational.state_count(v.hydraulics) // 2
    assert rg.graph_state_count(car) == sys.nstates


def test_conventional_car_has_no_block(full_car):
    with pytest.raises(ParameterError):
        rg.graph_block(full_car.without_hydraulics())


# ------------------------------------------------------------ accuracy vs the exact model

def test_full_car_stiffness_against_exact(full_car):
    s = 2j * np.pi * F_BAND
    nc = len(full_car.corners)
    exact = _exact_ks(full_car, s)
    errs = {order: _rel_err(_block_ks(rg.graph_block(full_car, *order), s, nc, True),
                           exact)
            for order in [(3, 1), (4, 1), (6, 1), (6, 2), (8, 2)]}
    # measured (max over 0-20 Hz of the spectral-norm relative error, all at 20 Hz):
    #   (3, 1) 1.241 %, 50 states    (4, 1) 0.606 %, 58    (6, 1) 0.197 %, 74
    #   (6, 2) 0.094 %, 138          (8, 2) 0.040 %, 170
    # The default order misses the 1 % bound on these 25 mm lines (wide pipes: the
    # remainder branch is fitted at low frequency); one more branch meets it.
    assert errs[(3, 1)] < 0.015
    assert errs[(4, 1)] < 0.01
    assert errs[(6, 2)] < 0.0015
    assert errs[(3, 1)] > errs[(4, 1)] > errs[(6, 1)] > errs[(6, 2)] > errs[(8, 2)]
    # the exact static limit sum A^T 1 1^T A / C_total at s = 0
    assert np.max(np.abs(_block_ks(rg.graph_block(full_car), s[:1], nc)[0] - exact[0])) \
        < 1e-9 * np.max(np.abs(exact[0]))


def test_full_car_response_against_exact(full_car):
    """The issue's car-level measure (hisride.accuracy.entry_errors) on the
    displacement FRFs, with the block's K_s in place of the exact one."""
    f = F_BAND[1:]
    s = 2j * np.pi * f
    nc, rows = len(full_car.corners), mech.strut_rows(full_car)
    exact = model.frf(full_car, f)
    base = model.dynamic_stiffness(full_car, s) - coupling.his_stiffness(full_car, s)
    mags = {}
    for order in [(3, 1), (4, 1), (6, 2)]:
        ks = _block_ks(rg.graph_block(full_car, *order), s, nc, True)
        t = np.linalg.solve(base + rows.T[None] @ ks @ rows[None], model.road_forcing(full_car, s))
        mags[order] = entry_errors(t, exact)
    # measured: (3, 1) 1.284 %, 0.774 deg; (4, 1) 0.365 %, 0.291 deg; (6, 2) 0.048 %, 0.031 deg
    assert mags[(3, 1)][0].max() < 0.015 and mags[(3, 1)][1].max() < 1.0
    assert mags[(4, 1)][0].max() < 0.01 and mags[(4, 1)][1].max() < 1.0
    assert mags[(6, 2)][0].max() < 0.001


# ------------------------------------------------------------ passivity and reciprocity

@pytest.mark.parametrize("order", [(0, 1), (3, 1), (6, 3)])
def test_passive_and_reciprocal(full_car, order):
    sys = rg.graph_block(full_car, *order)
    assert np.max(sys.poles().real) < 0
    nc = len(full_car.corners)
    s = 2j * np.pi * np.logspace(-3, 4, 400)
    ks = _block_ks(sys, s, nc, modal=True)
    # impedance edot -> -F: K_s(s) / s; its Hermitian part is PSD
    z = ks / s[:, None, None]
    herm = (z + np.conj(np.swapaxes(z, 1, 2))) / 2
    eig = np.linalg.eigvalsh(herm)
    assert np.all(eig.min(axis=1) >= -1e-9 * np.abs(eig).max(axis=1))
    # reciprocity: K_s complex symmetric
    assert np.max(np.abs(ks - np.swapaxes(ks, 1, 2))) <= 1e-9 * np.max(np.abs(ks))


# ------------------------------------------------------------ the same network, no block

@pytest.mark.parametrize("order", [(3, 1), (2, 3)])
def test_volume_stiffness_is_the_block_response(full_car, order):
    hyd = full_car.hydraulics
    sys = rg.graph_block(full_car, *order)
    nc = len(full_car.corners)
    s = 2j * np.pi * np.concatenate([[0.0], np.logspace(-4, 3, 200)])
    h = _frf(sys, s)
    p_of_e = h[:, nc:, :nc] + s[:, None, None] * h[:, nc:, nc:]   # edot = s e
    row = 0
    for net in hyd.circuits:
        sz = rg.graph_volume_stiffness(net, hyd, s, *order)
        a = _strut_matrix(full_car, net)
        want = -sz @ a[None]                      # p = sZ (volume pushed in = -A e)
        got = p_of_e[:, row:row + len(net.ports)]
        row += len(net.ports)
        scale = np.linalg.norm(want, 2, axis=(1, 2))
        assert np.max(np.linalg.norm(got - want, 2, axis=(1, 2)) / scale) < 1e-9
        np.testing.assert_allclose(sz[0], 1 / graph.network_capacitance(net, hyd), rtol=1e-12)


def test_volume_stiffness_two_corner_is_rational(two_corner):
    v, car = two_corner
    s = 2j * np.pi * np.logspace(-2, 2, 50)
    for circuit, net in zip(v.hydraulics.circuits, car.hydraulics.circuits):
        want = rational.volume_stiffness(circuit, v.hydraulics, s)
        got = rg.graph_volume_stiffness(net, car.hydraulics, s)
        assert np.max(np.abs(got - want)) < 1e-9 * np.max(np.abs(want))
