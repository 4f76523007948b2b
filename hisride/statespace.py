"""The vehicles as ordinary LTI systems, assembled with ``control.interconnect``.

::

    xi_l, xi_r, xidot_l, xidot_r --> +------+ --edot_l, edot_r--> +-----+
                                     | mech |                     | his |
                      outputs <----- +------+ <----F_l, F_r------ +-----+

The mechanical block (:func:`hisride.mechanics.mechanical_block`) and the
rational hydraulic block (:func:`hisride.hydraulics.rational.his_block`) are
joined by signal name; a conventional car is the mechanical block alone (its
springs and dampers are inside it).  Every analysis of python-control then
applies: ``control.poles``, ``bode_plot``, ``forced_response``, H2 norms.
"""

from __future__ import annotations

import control
import numpy as np

from .errors import ParameterError
from .hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS, his_block
from .mechanics import DOFS, MECH_OUTPUTS, mechanical_block
from .params import Vehicle
from .vehicle import OUTPUTS, check_freqs_hz

__all__ = ["ROAD_INPUTS", "lti", "vehicle_blocks", "lti_frf", "freqresp"]

#: Inputs of :func:`lti`: road heights [m] and road velocities [m/s] at the tyres.
ROAD_INPUTS = ("xi_l", "xi_r", "xidot_l", "xidot_r")


def lti(v: Vehicle, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
        name: str | None = None) -> control.StateSpace:
    """The vehicle as one LTI system with named signals.

    Parameters
    ----------
    v : Vehicle
        HIS or conventional car.
    branches, segments : int
        Order of the rational pipe model (see
        :mod:`hisride.hydraulics.rational`); ignored for a conventional car.
    name : str, optional
        System name (default the vehicle's name).

    Returns
    -------
    control.StateSpace
        Inputs :data:`ROAD_INPUTS`; outputs those of
        :data:`hisride.mechanics.MECH_OUTPUTS` (DOFs, rates, strut extensions
        and rates, body accelerations, tyre forces, deflections) and, for an
        HIS car, the chamber pressures ``p_<side>_<chamber>`` [Pa].

    Notes
    -----
    The road velocity inputs feed only the tyre-force outputs (the c_t xi_dot
    term); the displacement, acceleration and deflection outputs depend on the
    road heights alone.

    Examples
    --------
    >>> import hisride, control
    >>> sys = hisride.lti(hisride.typical())
    >>> sys.input_labels
    ['xi_l', 'xi_r', 'xidot_l', 'xidot_r']
    >>> bool(all(control.poles(sys).real < 0))
    True
    """
    blocks = vehicle_blocks(v, branches, segments)
    outputs = list(MECH_OUTPUTS) + [s for b in blocks[1:] for s in b.output_labels
                                    if s.startswith("p_")]
    return control.interconnect(blocks, inplist=list(ROAD_INPUTS), outlist=outputs,
                                inputs=list(ROAD_INPUTS), outputs=outputs,
                                name=name or v.name, check_unused=False)


def vehicle_blocks(v: Vehicle, branches: int = DEFAULT_BRANCHES,
                   segments: int = DEFAULT_SEGMENTS) -> list:
    """The named blocks of a vehicle: [mechanics] or [mechanics, hydraulics].

    Joined by signal name (``edot_l`` ... ``F_r``) they make :func:`lti`;
    pass them with other blocks to one ``control.interconnect`` call to build
    a larger system without nesting.
    """
    blocks = [mechanical_block(v)]
    if v.hydraulics is not None:
        blocks.append(his_block(v.hydraulics, branches, segments))
    return blocks


def freqresp(sys: control.StateSpace, omega) -> np.ndarray:
    """Frequency response G(j omega) of a state-space system, vectorised.

    Diagonalises A once, A = V diag(lambda) V^-1, and evaluates
    G = C V diag(1 / (j omega - lambda)) V^-1 B + D for all frequencies in one
    matrix product.  Falls back to ``control.frequency_response`` when V is
    ill conditioned (cond > 1e8: a nearly defective A).

    Parameters
    ----------
    sys : control.StateSpace
    omega : array_like
        Angular frequencies [rad/s].

    Returns
    -------
    ndarray of complex, shape (n_omega, n_outputs, n_inputs)
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    lam, vec = np.linalg.eig(a)
    if np.linalg.cond(vec) > 1e8:
        resp = control.frequency_response(sys, omega, squeeze=False)
        return np.moveaxis(np.asarray(resp.complex), -1, 0)
    cv = c @ vec
    wb = np.linalg.solve(vec, b)
    p, m = c.shape[0], b.shape[1]
    weights = (cv[:, :, None] * wb[None, :, :]).transpose(1, 0, 2).reshape(lam.size, p * m)
    resolvent = 1.0 / (1j * omega[:, None] - lam[None, :])
    return (resolvent @ weights).reshape(omega.size, p, m) + d


def lti_frf(v: Vehicle, freqs_hz, sys: control.StateSpace | None = None):
    """Displacement and output FRFs of the LTI model, in the exact layout.

    Parameters
    ----------
    v : Vehicle
    freqs_hz : array_like
        Frequencies [Hz].
    sys : control.StateSpace, optional
        A system from :func:`lti` (built with the defaults if omitted).

    Returns
    -------
    t : ndarray, shape (n, 4, 2)
        As :func:`hisride.frf`.
    h : ndarray, shape (n, 6, 2)
        As :func:`hisride.output_frf`: the road-velocity inputs enter as
        j omega times the road-height input.
    """
    f = check_freqs_hz(freqs_hz)
    sys = lti(v) if sys is None else sys
    omega = 2 * np.pi * f
    rows = [sys.output_labels.index(n) for n in list(DOFS) + list(OUTPUTS)]
    sub = control.ss(sys.A, sys.B, np.asarray(sys.C)[rows], np.asarray(sys.D)[rows])
    g = freqresp(sub, omega)
    try:
        cols = [sys.input_labels.index(n) for n in ROAD_INPUTS]
    except ValueError:
        raise ParameterError("sys.inputs", sys.input_labels,
                             f"must include {', '.join(ROAD_INPUTS)}") from None
    g_xi, g_xidot = g[:, :, cols[:2]], g[:, :, cols[2:]]
    full = g_xi + 1j * omega[:, None, None] * g_xidot
    return full[:, :4], full[:, 4:]
