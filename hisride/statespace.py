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

import warnings
from typing import Mapping

import control
import numpy as np

from .errors import ParameterError
from .hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS, his_block
from .mechanics import DOFS, MECH_OUTPUTS, mechanical_block
from .params import Vehicle, safe_name
from .vehicle import OUTPUTS, check_band, check_freqs_hz

__all__ = ["ROAD_INPUTS", "MAX_BRANCHES", "MAX_SEGMENTS", "lti", "assemble", "vehicle_blocks",
           "lti_frf", "freqresp"]

#: Inputs of :func:`lti`: road heights [m] and road velocities [m/s] at the tyres.
ROAD_INPUTS = ("xi_l", "xi_r", "xidot_l", "xidot_r")
#: Largest explicit pipe model order accepted (branches per pipe, Pi-sections
#: per pipe).  16 x 16 on the canonical car is 1,166 states: about 1 s to
#: build, 20 ms to check (:func:`hisride.order.check_order`), 4 s for the
#: state-space cross-check of :func:`hisride.accuracy.accuracy`.  The
#: automatic order stays far below
#: (:data:`hisride.order.AUTO_MAX_BRANCHES`, :data:`hisride.order.AUTO_MAX_SEGMENTS`).
MAX_BRANCHES = 16
MAX_SEGMENTS = 16


def _check_vehicle(v) -> Vehicle:
    if not isinstance(v, Vehicle):
        raise ParameterError("v", v, "must be a hisride Vehicle (e.g. hisride.typical() "
                             "or hisride.load_vehicle(path))")
    return v


def _check_order(branches, segments) -> tuple[int, int]:
    """Validate an explicit pipe model order (ints within the caps)."""
    for name, value, low, high in (("branches", branches, 0, MAX_BRANCHES),
                                   ("segments", segments, 1, MAX_SEGMENTS)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                or not low <= value <= high:
            raise ParameterError(name, value, f"must be an integer {low} <= {name} <= {high} "
                                 "(or None: the order is chosen to meet the accuracy bound)")
    return int(branches), int(segments)


def _system_name(v: Vehicle, name) -> str:
    if name is None:
        return safe_name(v.name)
    if not isinstance(name, str) or not name:
        raise ParameterError("name", name, "must be a non-empty str (the system name)")
    return safe_name(name)


def lti(v: Vehicle, branches: int | None = None, segments: int | None = None,
        name: str | None = None, band_hz=(0.0, 20.0)) -> control.StateSpace:
    """The vehicle as one LTI system with named signals, accurate over ``band_hz``.

    Parameters
    ----------
    v : Vehicle
        HIS or conventional car.
    branches, segments : int, optional
        Order of the rational pipe model (see
        :mod:`hisride.hydraulics.rational`): radial-mode branches per pipe,
        0 <= branches <= :data:`MAX_BRANCHES`, and Pi-sections per pipe,
        1 <= segments <= :data:`MAX_SEGMENTS`.  Both None (default): the
        order is chosen per pipe so that the model meets the accuracy bound
        of :mod:`hisride.accuracy` (1 %, 1 deg) over ``band_hz`` for this car
        (:func:`hisride.order.lti_order`, cached per vehicle and band).
        Given (a missing one takes its default, 3 branches, 1 segment): that
        order, checked, with an :class:`hisride.order.AccuracyWarning` when
        it misses the bound.  Ignored for a conventional car, whose model is
        exact.
    name : str, optional
        System name (default the vehicle's name); characters other than
        letters, digits, ``_`` and ``-`` become ``_`` (python-control
        rejects ``.``).
    band_hz : (float, float)
        Band [Hz] the model must be accurate over, finite.

    Returns
    -------
    control.StateSpace
        Inputs :data:`ROAD_INPUTS`; outputs those of
        :data:`hisride.mechanics.MECH_OUTPUTS` (DOFs, rates, strut extensions
        and rates, body accelerations, tyre forces, deflections) and, for an
        HIS car, the chamber pressures ``p_<side>_<chamber>`` [Pa].

    Raises
    ------
    ParameterError
        If ``v`` is not a Vehicle, ``name`` not a str, or an order out of range.
    ModelError
        If no order up to :data:`hisride.order.AUTO_MAX_BRANCHES` branches and
        :data:`hisride.order.AUTO_MAX_SEGMENTS` segments per pipe meets the
        bound (only when the order is chosen): use the exact methods.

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
    >>> sys.nstates            # the canonical car meets the bound at 3 branches, 1 segment
    34
    """
    v = _check_vehicle(v)
    name = _system_name(v, name)
    lo, hi = check_band(band_hz)
    if not np.isfinite(hi):
        raise ParameterError("band_hz", band_hz, "must be finite (the band the model is "
                             "checked over)")
    auto = branches is None and segments is None
    if not auto:
        branches, segments = _check_order(DEFAULT_BRANCHES if branches is None else branches,
                                          DEFAULT_SEGMENTS if segments is None else segments)
    if v.hydraulics is None:
        return assemble(v, name=name)
    from .order import AccuracyWarning, check_order, lti_order
    if auto:
        chosen = lti_order(v, (lo, hi))
        return assemble(v, chosen.branches, chosen.segments, name, orders=chosen.orders)
    acc = check_order(v, branches, segments, (lo, hi))
    if not acc.within():
        out, inp, mag, phase = acc.worst()
        warnings.warn(AccuracyWarning(
            f"the LTI model of {v.name!r} at branches={branches}, segments={segments} misses "
            f"the accuracy bound over {lo:g}-{hi:g} Hz: {acc.max_mag:.2%}, "
            f"{acc.max_phase_deg:.2f} deg (worst entry {out}/{inp}: {mag:.2%}, "
            f"{phase:.2f} deg); omit branches and segments to let hisride.lti choose an "
            "order that meets it"), stacklevel=2)
    return assemble(v, branches, segments, name)


def assemble(v: Vehicle, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
             name: str | None = None, orders: Mapping | None = None) -> control.StateSpace:
    """The vehicle's LTI system at a given pipe model order, unchecked.

    :func:`lti` without the accuracy check: for internal use where a model
    of a known order is needed fast (e.g. the starts of the exact mode
    search).  Same signals as :func:`lti`.

    Parameters
    ----------
    v : Vehicle
    branches, segments : int
        Uniform pipe model order, within :data:`MAX_BRANCHES` /
        :data:`MAX_SEGMENTS`.
    name : str, optional
        System name (default the vehicle's name), made safe as in :func:`lti`.
    orders : mapping, optional
        Per-pipe ``(branches, segments)`` by pipe path
        (:func:`hisride.hydraulics.rational.pipe_paths`), overriding the
        uniform order (:attr:`hisride.order.LtiOrder.orders`).
    """
    v = _check_vehicle(v)
    name = _system_name(v, name)
    blocks = _blocks(v, *_check_order(branches, segments), orders)
    outputs = list(MECH_OUTPUTS) + [s for b in blocks[1:] for s in b.output_labels
                                    if s.startswith("p_")]
    return control.interconnect(blocks, inplist=list(ROAD_INPUTS), outlist=outputs,
                                inputs=list(ROAD_INPUTS), outputs=outputs,
                                name=name, check_unused=False)


def _blocks(v: Vehicle, branches: int, segments: int, orders=None) -> list:
    blocks = [mechanical_block(v)]
    if v.hydraulics is not None:
        _check_orders_caps(orders)
        blocks.append(his_block(v.hydraulics, branches, segments, orders=orders))
    return blocks


def _check_orders_caps(orders) -> None:
    if not orders or not isinstance(orders, Mapping):
        return  # his_block validates the mapping itself
    for path, order in orders.items():
        try:
            _check_order(*order)
        except ParameterError as err:
            raise err.within(f"orders[{path!r}]") from None
        except TypeError:
            raise ParameterError(f"orders[{path!r}]", order,
                                 "must be a pair (branches, segments)") from None


def vehicle_blocks(v: Vehicle, branches: int | None = None, segments: int | None = None,
                   band_hz=(0.0, 20.0), orders: Mapping | None = None) -> list:
    """The named blocks of a vehicle: [mechanics] or [mechanics, hydraulics].

    Joined by signal name (``edot_l`` ... ``F_r``) they make :func:`lti`;
    pass them with other blocks to one ``control.interconnect`` call to build
    a larger system without nesting.

    Parameters
    ----------
    v : Vehicle
    branches, segments : int, optional
        Both None (default): the order :func:`lti` chooses for ``band_hz``
        (:func:`hisride.order.lti_order`; may raise
        :class:`hisride.ModelError`).  Given: that order, unchecked (a
        missing one takes its default), as :func:`assemble`.
    band_hz : (float, float)
        Band [Hz] of the automatic order.
    orders : mapping, optional
        Per-pipe orders with explicit ones, as in :func:`assemble`.
    """
    v = _check_vehicle(v)
    if v.hydraulics is None:
        return _blocks(v, DEFAULT_BRANCHES, DEFAULT_SEGMENTS)
    if branches is None and segments is None and orders is None:
        from .order import lti_order
        chosen = lti_order(v, band_hz)
        return _blocks(v, chosen.branches, chosen.segments, chosen.orders)
    branches, segments = _check_order(DEFAULT_BRANCHES if branches is None else branches,
                                      DEFAULT_SEGMENTS if segments is None else segments)
    return _blocks(v, branches, segments, orders)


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
        A system from :func:`lti` (``lti(v)``, the self-sized order, if omitted).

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
