"""Exact circuit impedances and the stiffness the HIS adds to the half-car.

A circuit joins two cylinder chambers.  With the chamber compressibility
C_ch = V / beta as a shunt at each end, the chain transfer matrix
T = [[a, b], [c, d]] from port 1 to port 2 gives the 2x2 port impedance
(pressures from the flows pushed *into* the circuit at its two ports)::

    [p1]          [q1]             1  [a  1]
    [p2] = Z(s) · [q2],    Z(s) = --- [1  d]      (det T = 1)
                                   c

The chambers push the flows q = -s W Y into the circuit, where row i of the
2x4 matrix W is a_i * L_side: the signed area a_i (+A_p for a full-bore
chamber, -A_a for an annulus) times the strut-extension row of the chamber's
side.  Their pressures p = Z q act on the body and wheels with the
generalised force W^T p (strut force A_p p_lower - A_a p_upper), so the HIS
adds to the dynamic stiffness of eq. (5) the term

    K_his(s) = W^T [s Z(s)] W      (the seed paper's  -s D [s - G(s)]^-1 N).

``s Z(s)`` (the *volume stiffness*, Pa/m^3) has the finite static limit
1 1^T / C_total, with C_total the circuit's total capacitance; it is used
exactly at s = 0.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..mechanics import strut_rows
from ..params import Branch, Circuit, Hydraulics, Pipe
from .elements import chain

__all__ = ["port_areas", "chamber_capacitance", "total_capacitance", "circuit_chain",
           "volume_stiffness", "port_impedance", "his_stiffness", "his_factors", "displacement_matrix"]


def port_areas(circuit: Circuit, hyd: Hydraulics) -> np.ndarray:
    """Signed areas [m^2] of the circuit's two ports: +A_p (lower), -A_a (upper).

    A strut extension e changes the volume of the port's chamber by
    +A_p e or -A_a e, i.e. it draws ``a_i * e`` out of the circuit.
    """
    out = []
    for port in circuit.ports:
        cyl = hyd.cylinder(port.side)
        out.append(cyl.area_lower if port.chamber == "lower" else -cyl.area_upper)
    return np.array(out)


def chamber_capacitance(circuit: Circuit, hyd: Hydraulics) -> np.ndarray:
    """Compressibility V / beta [m^3/Pa] of the two chambers at the ports."""
    beta = hyd.fluid.bulk_modulus
    return np.array([hyd.cylinder(p.side).volume(p.chamber) / beta for p in circuit.ports])


def _capacitance(elements, beta: float) -> float:
    total = 0.0
    for e in elements:
        if isinstance(e, Pipe):
            total += e.volume / beta
        elif isinstance(e, Branch):
            total += e.accumulator.capacitance + _capacitance(e.elements, beta)
    return total


def total_capacitance(circuit: Circuit, hyd: Hydraulics) -> float:
    """Total capacitance C [m^3/Pa] of a circuit: accumulators, pipes, chambers.

    The quasi-static pressure rise per unit volume pushed in is 1 / C.
    """
    return _capacitance(circuit.elements, hyd.fluid.bulk_modulus) + \
        float(chamber_capacitance(circuit, hyd).sum())


def _with_chambers(abcd, circuit: Circuit, hyd: Hydraulics, s):
    """A bare element chain (a, b, c, d) with the chamber compressibility at both ports."""
    a, b, c, d = abcd
    cch = chamber_capacitance(circuit, hyd)
    y0, y1 = s * cch[0], s * cch[1]
    # [[1, 0], [y0, 1]] @ T @ [[1, 0], [y1, 1]], written out
    c, d = c + y0 * a, d + y0 * b
    return (a + b * y1, b, c + d * y1, d)


def circuit_chain(circuit: Circuit, hyd: Hydraulics, s, cache: dict | None = None):
    """Chain matrix (a, b, c, d) port to port, chamber compressibility included."""
    s = np.asarray(s, dtype=complex)
    return _with_chambers(chain(circuit.elements, hyd.fluid, s, cache), circuit, hyd, s)


def chain_volume_stiffness(circuit: Circuit, hyd: Hydraulics, s, chain_of) -> np.ndarray:
    """s Z(s) [Pa/m^3] from ``chain_of(s)``, the circuit's bare element chain
    (exact or rational); chambers added here, s = 0 the exact limit 1 1^T / C_total."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    zero = s == 0
    s_safe = np.where(zero, 1.0, s)
    a, b, c, d = _with_chambers(chain_of(s_safe), circuit, hyd, s_safe)
    out = np.empty(s.shape + (2, 2), dtype=complex)
    scale = s_safe / c
    out[:, 0, 0] = scale * a
    out[:, 0, 1] = out[:, 1, 0] = scale
    out[:, 1, 1] = scale * d
    if np.any(zero):
        out[zero] = 1.0 / total_capacitance(circuit, hyd)
    return out


def volume_stiffness(circuit: Circuit, hyd: Hydraulics, s, cache: dict | None = None) -> np.ndarray:
    """s Z(s): port pressures per volume pushed into the circuit [Pa/m^3].

    Parameters
    ----------
    circuit : Circuit
    hyd : Hydraulics
    s : array_like of complex, shape (n,)
        Laplace variable [rad/s]; s = 0 gives the exact static limit
        1 1^T / C_total.

    Returns
    -------
    ndarray, shape (n, 2, 2)
    """
    return chain_volume_stiffness(circuit, hyd, s,
                                  lambda x: chain(circuit.elements, hyd.fluid, x, cache))


def port_impedance(circuit: Circuit, hyd: Hydraulics, s) -> np.ndarray:
    """Port impedance Z(s) [Pa s/m^3], shape (n, 2, 2); s must be non-zero."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if np.any(s == 0):
        raise ParameterError("s", 0, "must be non-zero: Z(s) has a pole at s = 0 "
                                     "(volume_stiffness gives s Z(s), finite there)")
    return volume_stiffness(circuit, hyd, s) / s[:, None, None]


def displacement_matrix(circuit: Circuit, hyd: Hydraulics, half_spacing: float) -> np.ndarray:
    """The 2x4 matrix W: volume drawn from each port per unit of Y [m^3/m, m^3/rad]."""
    rows = strut_rows(half_spacing)
    side = {"left": 0, "right": 1}
    return np.array([a * rows[side[p.side]] for a, p in zip(port_areas(circuit, hyd), circuit.ports)])


def his_stiffness(hyd: Hydraulics, half_spacing: float, s) -> np.ndarray:
    """Dynamic stiffness the HIS adds to the half-car, K_his(s) = sum W^T sZ W.

    Parameters
    ----------
    hyd : Hydraulics
    half_spacing : float
        Half strut spacing b [m].
    s : array_like of complex, shape (n,)
        Laplace variable [rad/s].

    Returns
    -------
    ndarray, shape (n, 4, 4)
        In the coordinates Y = [y_wl, y_wr, y, theta] [N/m, N, N m/rad].
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    kv, kron = his_factors(hyd, half_spacing, s)
    return (kv @ kron).reshape(s.size, 4, 4)


def his_factors(hyd: Hydraulics, half_spacing: float, s) -> tuple[np.ndarray, np.ndarray]:
    """K_his(s) as the product ``kv @ kron``, flattened: (n, 4 n_c) @ (4 n_c, 16).

    K_ab = sum_ij W_ia kv_ij W_jb over all circuits; as one 2-D product it is
    a single BLAS call instead of a stacked 4x4 product per frequency.
    """
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    cache: dict = {}
    kv = np.concatenate([volume_stiffness(c, hyd, s, cache).reshape(s.size, 4)
                         for c in hyd.circuits], axis=1)
    kron = np.concatenate([np.einsum("ia,jb->ijab", w, w).reshape(4, 16)
                           for w in (displacement_matrix(c, hyd, half_spacing)
                                     for c in hyd.circuits)])
    return kv, kron.astype(complex)
