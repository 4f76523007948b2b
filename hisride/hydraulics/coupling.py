"""The car's side of a hydraulic network: the volume the struts draw from the
ports and the stiffness the pressures add (:mod:`hisride.hydraulics.graph`
gives the network's own s Z(s)).

A strut extension e at a corner draws a_i e out of the port's chamber, a_i
the signed area (+A_p lower, -A_a upper), so the chambers push
q = -s W Y into the circuit with W_i = a_i L_corner (L from
:func:`hisride.car.mechanics.strut_rows`); the pressures act with W^T p, and

    K_his(s) = sum over circuits of W^T [s Z(s)] W.
"""

from __future__ import annotations

import numpy as np

from ..car.params import Car, CarHydraulics, Network
from ..errors import ParameterError
from .graph import _check, _laplace, _volume_stiffness_t, signature

__all__ = ["port_areas", "displacement_matrix", "his_factors", "his_factors_t", "his_stiffness"]


def port_areas(net: Network, hyd: CarHydraulics) -> np.ndarray:
    """Signed areas of the network's ports [m^2]: +A_p (lower), -A_a (upper).

    A strut extension e draws a_i e out of the circuit at port i.

    Parameters
    ----------
    net : Network
    hyd : CarHydraulics

    Returns
    -------
    ndarray, shape (P,)
    """
    _check(net, Network, "net")
    _check(hyd, CarHydraulics, "hyd")
    out = []
    for port in net.ports:
        corner, chamber = port.split(".")
        cyl = hyd.cylinder(corner)
        out.append(cyl.area_lower if chamber == "lower" else -cyl.area_upper)
    return np.array(out)


def displacement_matrix(car: Car, net: Network) -> np.ndarray:
    """W: volume drawn from each port per unit of the car's coordinates.

    Row i is a_i L_c, the signed area of port i (:func:`port_areas`) times
    the strut-extension row of its corner c (e = L Y,
    :func:`hisride.car.mechanics.strut_rows`) [m^3/m, m^3/rad].

    Parameters
    ----------
    car : Car
        With hydraulics holding the ports' cylinders.
    net : Network

    Returns
    -------
    ndarray, shape (P, n_dofs)
    """
    from ..car.mechanics import strut_rows
    _check(car, Car, "car")
    _check(net, Network, "net")
    if car.hydraulics is None:
        raise ParameterError("car.hydraulics", None,
                             "must be given: the ports' cylinders set their areas")
    rows = strut_rows(car)
    index = {name: i for i, name in enumerate(car.corner_names)}
    for port in net.ports:
        if port.split(".")[0] not in index:
            raise ParameterError(f"Network {net.name!r}", port,
                                 f"must name a corner of the car ({', '.join(car.corner_names)})")
    areas = port_areas(net, car.hydraulics)
    return np.array([a * rows[index[p.split(".")[0]]] for a, p in zip(areas, net.ports)])


def his_factors(car: Car, s) -> tuple[np.ndarray, np.ndarray]:
    """K_his(s) as the product ``kv @ kron``: (n, sum P_c^2) @ (sum P_c^2, n_dofs^2).

    K_ab = sum_circuits sum_ij W_ia [s Z]_ij W_jb: one 2-D BLAS product
    instead of a stacked product per frequency.

    Parameters
    ----------
    car : Car
        With hydraulics.
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s].

    Returns
    -------
    kv : ndarray of complex, shape (n, sum P_c^2)
        The flattened s Z(s) of every distinct circuit [Pa/m^3] (circuits
        equal up to node names share one).
    kron : ndarray of complex, shape (sum P_c^2, n_dofs^2)
        W_ia W_jb flattened over (i, j) and (a, b), summed over the circuits
        that share an s Z.
    """
    kv_t, kron = his_factors_t(car, s)
    return kv_t.T, kron


def his_factors_t(car: Car, s) -> tuple[np.ndarray, np.ndarray]:
    """:func:`his_factors` with frequency last: kv^T (sum P_c^2, n), kron."""
    _check(car, Car, "car")
    if car.hydraulics is None:
        raise ParameterError("car.hydraulics", None, "must be given for his_factors")
    s = _laplace(s)
    hyd, cache, nd = car.hydraulics, {}, len(car.dofs)
    done: dict = {}
    for c in hyd.circuits:
        # Circuits equal up to the names of their nodes (a mirrored pair, e.g. the
        # two crossed circuits of a roll-plane HIS) have the same s Z: solve once,
        # and their W (x) W factors add up on it.
        key = signature(c, hyd)
        wm = displacement_matrix(car, c)
        kron = np.einsum("ia,jb->ijab", wm, wm).reshape(-1, nd * nd)
        if key not in done:
            done[key] = [_volume_stiffness_t(c, hyd, s, cache).reshape(-1, s.size), kron]
        else:
            done[key][1] = done[key][1] + kron
    kv_t = np.concatenate([kv for kv, _ in done.values()], axis=0)
    kron = np.concatenate([k for _, k in done.values()])
    return kv_t, kron.astype(complex)


def his_stiffness(car: Car, s) -> np.ndarray:
    """Dynamic stiffness the hydraulics add to the car, K_his(s) = sum_c W_c^T [s Z_c(s)] W_c.

    Parameters
    ----------
    car : Car
    s : complex or array_like of complex, shape (n,)
        Laplace variable [rad/s]; s = 0 gives the static stiffness
        sum_c W_c^T 1 1^T W_c / C_total,c.

    Returns
    -------
    ndarray of complex, shape (n, n_dofs, n_dofs)
        In the car's coordinates (:attr:`Car.dofs`) [N/m, N, N m/rad];
        zeros for a car without hydraulics.
    """
    _check(car, Car, "car")
    s = _laplace(s)
    nd = len(car.dofs)
    if car.hydraulics is None:
        return np.zeros((s.size, nd, nd), dtype=complex)
    kv, kron = his_factors(car, s)
    return (kv @ kron).reshape(s.size, nd, nd)
