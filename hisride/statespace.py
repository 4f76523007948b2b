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
from .vehicle import OUTPUTS, check_band, check_freqs_hz, check_vehicle

__all__ = ["ROAD_INPUTS", "ROAD_FORMS", "ACTUATOR_INPUTS", "SIGNALS", "MAX_BRANCHES",
           "MAX_SEGMENTS", "lti", "assemble", "vehicle_blocks", "road_input_block", "describe",
           "lti_frf", "freqresp"]

#: Inputs of :func:`lti`: road heights [m] and road velocities [m/s] at the tyres.
ROAD_INPUTS = ("xi_l", "xi_r", "xidot_l", "xidot_r")
#: Road inputs of each ``road=`` form of :func:`lti`.
ROAD_FORMS = {
    "heights": ROAD_INPUTS,
    "modal": ("xi_s", "xi_a", "xidot_s", "xidot_a"),
    "velocity": ("xidot_l", "xidot_r"),
}
#: Actuator inputs of ``lti(car, actuators=True)`` [N].
ACTUATOR_INPUTS = ("u_l", "u_r")

#: Unit and meaning of every named signal and state of :func:`lti` (the
#: hydraulic states follow the patterns of :func:`describe`).
SIGNALS = {
    "xi_l": ("m", "road height under the left tyre"),
    "xi_r": ("m", "road height under the right tyre"),
    "xidot_l": ("m/s", "road velocity d(xi_l)/dt"),
    "xidot_r": ("m/s", "road velocity d(xi_r)/dt"),
    "xi_s": ("m", "in-phase road height (xi_l + xi_r) / 2"),
    "xi_a": ("m", "anti-phase road height (xi_l - xi_r) / 2"),
    "xidot_s": ("m/s", "d(xi_s)/dt"),
    "xidot_a": ("m/s", "d(xi_a)/dt"),
    "u_l": ("N", "actuator force at the left strut, pushing body and wheel apart"),
    "u_r": ("N", "actuator force at the right strut, pushing body and wheel apart"),
    "y_wl": ("m", "left wheel height"), "y_wr": ("m", "right wheel height"),
    "y": ("m", "body bounce at the centre of mass"),
    "theta": ("rad", "body roll, positive left side up"),
    "ydot_wl": ("m/s", "left wheel velocity"), "ydot_wr": ("m/s", "right wheel velocity"),
    "ydot": ("m/s", "body bounce velocity"), "thetadot": ("rad/s", "body roll rate"),
    "e_l": ("m", "left strut extension, body point minus wheel"),
    "e_r": ("m", "right strut extension"),
    "edot_l": ("m/s", "left strut extension rate"), "edot_r": ("m/s", "right strut extension rate"),
    "bounce_acc": ("m/s^2", "body bounce acceleration"),
    "roll_acc": ("rad/s^2", "body roll acceleration"),
    "tyre_force_left": ("N", "dynamic tyre force, left, positive compressing the tyre"),
    "tyre_force_right": ("N", "dynamic tyre force, right"),
    "deflection_left": ("m", "suspension deflection, left: an alias of e_l"),
    "deflection_right": ("m", "suspension deflection, right: an alias of e_r"),
    "ydot_bl": ("m/s", "body velocity above the left strut, ydot + b thetadot"),
    "ydot_br": ("m/s", "body velocity above the right strut, ydot - b thetadot"),
    "mech_y_wl": ("m", "state: left wheel height"), "mech_y_wr": ("m", "state: right wheel height"),
    "mech_y": ("m", "state: body bounce"), "mech_theta": ("rad", "state: body roll"),
    "mech_y_wl_rate": ("m/s", "state: left wheel velocity less the tyre damper's kick, "
                              "ydot_wl - (c_t / m_u) xi_l"),
    "mech_y_wr_rate": ("m/s", "state: right wheel velocity less (c_t / m_u) xi_r"),
    "mech_y_rate": ("m/s", "state: body bounce velocity"),
    "mech_theta_rate": ("rad/s", "state: body roll rate"),
    "road_xi_l": ("m", "state (road='velocity'): road height under the left tyre"),
    "road_xi_r": ("m", "state (road='velocity'): road height under the right tyre"),
}
#: Largest explicit pipe model order accepted (branches per pipe, Pi-sections
#: per pipe).  16 x 16 on the canonical car is 1,166 states: about 1 s to
#: build, 20 ms to check (:func:`hisride.order.check_order`), 4 s for the
#: state-space cross-check of :func:`hisride.accuracy.accuracy`.  The
#: automatic order stays far below
#: (:data:`hisride.order.AUTO_MAX_BRANCHES`, :data:`hisride.order.AUTO_MAX_SEGMENTS`).
MAX_BRANCHES = 16
MAX_SEGMENTS = 16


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


def _check_actuators(v: Vehicle, sys: control.StateSpace, band_hz) -> None:
    """ModelError unless the u -> DOF responses of ``sys`` are within the accuracy
    bound of the exact ones, D(j w)^-1 L^T (normalised per entry as
    :mod:`hisride.accuracy` does)."""
    from .accuracy import MAG_BOUND, PHASE_BOUND_DEG, entry_errors
    from .errors import ModelError
    from .mechanics import strut_rows
    from .vehicle import dynamic_stiffness
    f = np.linspace(band_hz[0], band_hz[1], 401)
    rows = [sys.output_labels.index(d) for d in DOFS]
    cols = [sys.input_labels.index(u) for u in ACTUATOR_INPUTS]
    sub = control.ss(sys.A, np.asarray(sys.B)[:, cols], np.asarray(sys.C)[rows],
                     np.asarray(sys.D)[np.ix_(rows, cols)])
    got = freqresp(sub, 2 * np.pi * f)
    exact = np.linalg.solve(dynamic_stiffness(v, 2j * np.pi * f),
                            strut_rows(v.body.half_spacing).T[None])
    mag, phase = entry_errors(got, exact)
    if mag.max() > MAG_BOUND or phase.max() > PHASE_BOUND_DEG:
        raise ModelError(f"the reduced model of {v.name!r} misses the accuracy bound on its "
                         f"actuator inputs: {mag.max():.2%}, {phase.max():.2f} deg; use "
                         "reduce=False")


def road_input_block(road: str = "heights"):
    """The block that turns a ``road=`` form's inputs into the tyres' road inputs.

    ::

        "modal":    xi_s, xi_a, xidot_s, xidot_a --> [gain] --> xi_l = xi_s + xi_a,
                                                                xi_r = xi_s - xi_a, rates alike
        "velocity": xidot_l, xidot_r --> [integrators: states road_xi_l, road_xi_r] --> xi_l, xi_r

    None for ``"heights"`` (the tyres' inputs themselves).  With
    ``"velocity"`` the road heights are states (poles at s = 0): white noise
    into it is a Brownian road and step/impulse responses are physical.
    """
    if road not in ROAD_FORMS:
        raise ParameterError("road", road, f"must be one of {', '.join(map(repr, ROAD_FORMS))}")
    if road == "heights":
        return None
    if road == "modal":
        m = np.array([[1.0, 1.0], [1.0, -1.0]])
        d = np.block([[m, np.zeros((2, 2))], [np.zeros((2, 2)), m]])
        return control.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((4, 0)), d,
                          inputs=list(ROAD_FORMS["modal"]), outputs=list(ROAD_INPUTS),
                          name="road_modal")
    return control.ss(np.zeros((2, 2)), np.eye(2), np.eye(2), np.zeros((2, 2)),
                      inputs=["xidot_l", "xidot_r"], outputs=["xi_l", "xi_r"],
                      states=["xi_l", "xi_r"], name="road")


def describe(sys) -> list:
    """Unit and meaning of every input, output and state of ``sys`` (from :func:`lti`).

    Returns
    -------
    list of (kind, name, unit, meaning)
        ``kind`` is ``"input"``, ``"output"`` or ``"state"``.  Hydraulic
        states are ``his_<circuit>_p<i>`` (a node pressure about the mean, in
        MPa; each closed circuit's volume conservation removes one) and
        ``his_<circuit>_q<i>`` (a branch flow of the pipe model, in 1e-4
        m^3/s); ``p_<side>_<chamber>`` outputs are chamber pressures [Pa].
    """
    import re
    rows = []
    for kind, names in (("input", sys.input_labels), ("output", sys.output_labels),
                        ("state", sys.state_labels)):
        for n in names:
            if n in SIGNALS:
                rows.append((kind, n, *SIGNALS[n]))
            elif re.fullmatch(r"p_(left|right)_(lower|upper)", n):
                rows.append((kind, n, "Pa", f"dynamic pressure of the {n[2:].replace('_', ' ')} "
                                            "chamber"))
            elif re.fullmatch(r"his_.+_p\d+", n):
                rows.append((kind, n, "MPa", "hydraulic node pressure about the mean"))
            elif re.fullmatch(r"his_.+_q\d+", n):
                rows.append((kind, n, "1e-4 m^3/s", "flow in one branch of a pipe model"))
            else:
                rows.append((kind, n, "?", "not a signal of hisride.lti"))
    return rows


def lti(v: Vehicle, branches: int | None = None, segments: int | None = None,
        name: str | None = None, band_hz=(0.0, 20.0), actuators: bool = False,
        road: str = "heights", reduce: bool = False) -> control.StateSpace:
    """The vehicle as one LTI system with named signals, accurate over ``band_hz``.

    Parameters
    ----------
    v : Vehicle or Car
        HIS or conventional car.  A :class:`~hisride.car.Car` (any corners) is
        built by :func:`hisride.car.lti.car_lti`: inputs ``xi_<corner>``,
        ``xidot_<corner>`` (and ``u_<corner>``), the uniform order
        self-sized; ``road`` must be ``"heights"`` and ``reduce`` False.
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
    actuators : bool
        Add the inputs :data:`ACTUATOR_INPUTS` ``u_l, u_r`` [N]: forces at the
        struts pushing body and wheel apart, in parallel with the HIS and the
        springs (default False).
    road : {"heights", "modal", "velocity"}
        Road inputs (:data:`ROAD_FORMS`): the tyres' heights and velocities
        (default); the in-phase and anti-phase parts ``xi_s, xi_a`` and their
        rates; or the road velocities ``xidot_l, xidot_r`` alone, the heights
        then being states ``road_xi_l, road_xi_r`` (:func:`road_input_block`).
    reduce : bool
        Return the ride-band model for design (:func:`hisride.reduce.reduce_for`):
        the stiff chamber poles and the fluid modes far above the band
        residualised, then balanced truncation with DC matching, to the
        smallest order that still meets the bound against the exact model
        (17 states on the canonical car; no pole faster than 20 x the band
        edge; cond(A) 1.4e7 -> 246).  With ``actuators`` the actuator
        channels are checked against the exact model too.

    Returns
    -------
    control.StateSpace
        Inputs: the road form's, then ``u_l, u_r`` if ``actuators``; outputs
        those of :data:`hisride.mechanics.MECH_OUTPUTS` (DOFs, rates, strut
        extensions and rates, body accelerations, tyre forces, deflections,
        body velocities above the struts) and, for an HIS car, the chamber
        pressures ``p_<side>_<chamber>`` [Pa].  Every signal and state, with
        its unit: :func:`describe` (:data:`SIGNALS`).

        States: ``mech_y_wl .. mech_theta`` (the DOFs, m and rad) and
        ``mech_<dof>_rate``: the DOF rates, except that a wheel's is its
        velocity less the tyre damper's kick, ydot_w - (c_t / m_u) xi, so that
        the road velocity enters no state equation (the output ``ydot_wl`` is
        the true velocity); the hydraulic states ``his_<circuit>_p<i>`` are
        node pressures in MPa and ``his_<circuit>_q<i>`` pipe-branch flows in
        1e-4 m^3/s (one pressure per circuit is removed by its volume
        conservation).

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
    from .car.params import Car
    if isinstance(v, Car):
        from .car.lti import car_lti
        if road != "heights" or reduce is not False:
            raise ParameterError("road" if road != "heights" else "reduce",
                                 road if road != "heights" else reduce,
                                 "must be 'heights' / False for a corner-form car (the modal "
                                 "road and the reduced model are half-car features for now)")
        return car_lti(v, branches, segments, band_hz, actuators, name)
    v = check_vehicle(v)
    name = _system_name(v, name)
    lo, hi = check_band(band_hz, finite="(the band the model is checked over)")
    if not isinstance(actuators, bool):
        raise ParameterError("actuators", actuators, "must be True or False")
    road_input_block(road)   # validates the form
    if not isinstance(reduce, bool):
        raise ParameterError("reduce", reduce, "must be True or False")
    if reduce:
        from .reduce import reduce_for
        full = lti(v, branches, segments, name, (lo, hi), actuators=actuators)
        small = reduce_for(v, full, (lo, hi), name=name)
        if actuators:
            _check_actuators(v, small, (lo, hi))
        if road == "heights":
            return small
        return control.interconnect([small, road_input_block(road)],
                                    inplist=list(ROAD_FORMS[road]) + (
                                        list(ACTUATOR_INPUTS) if actuators else []),
                                    outlist=small.output_labels,
                                    inputs=list(ROAD_FORMS[road]) + (
                                        list(ACTUATOR_INPUTS) if actuators else []),
                                    outputs=small.output_labels, name=name,
                                    check_unused=False)
    signals = {"actuators": actuators, "road": road}
    auto = branches is None and segments is None
    if not auto:
        branches, segments = _check_order(DEFAULT_BRANCHES if branches is None else branches,
                                          DEFAULT_SEGMENTS if segments is None else segments)
    if v.hydraulics is None:
        return assemble(v, name=name, **signals)
    from .order import AccuracyWarning, check_order, lti_order
    if auto:
        chosen = lti_order(v, (lo, hi))
        return assemble(v, chosen.branches, chosen.segments, name, orders=chosen.orders,
                        **signals)
    acc = check_order(v, branches, segments, (lo, hi))
    if not acc.within():
        out, inp, mag, phase = acc.worst()
        warnings.warn(AccuracyWarning(
            f"the LTI model of {v.name!r} at branches={branches}, segments={segments} misses "
            f"the accuracy bound over {lo:g}-{hi:g} Hz: {acc.max_mag:.2%}, "
            f"{acc.max_phase_deg:.2f} deg (worst entry {out}/{inp}: {mag:.2%}, "
            f"{phase:.2f} deg); omit branches and segments to let hisride.lti choose an "
            "order that meets it"), stacklevel=2)
    return assemble(v, branches, segments, name, **signals)


def assemble(v: Vehicle, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
             name: str | None = None, orders: Mapping | None = None, actuators: bool = False,
             road: str = "heights") -> control.StateSpace:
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
    actuators, road
        As in :func:`lti`.
    """
    v = check_vehicle(v)
    name = _system_name(v, name)
    blocks = _blocks(v, *_check_order(branches, segments), orders)
    outputs = list(MECH_OUTPUTS) + [s for b in blocks[1:] for s in b.output_labels
                                    if s.startswith("p_")]
    front = road_input_block(road)
    if front is not None:
        blocks.append(front)
    inputs = list(ROAD_FORMS[road]) + (list(ACTUATOR_INPUTS) if actuators else [])
    return control.interconnect(blocks, inplist=inputs, outlist=outputs, inputs=inputs,
                                outputs=outputs, name=name, check_unused=False)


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
    v = check_vehicle(v)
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
    if sys.dt not in (0, None):   # 1 / (j omega - lambda) is the continuous resolvent
        raise ParameterError("sys", sys.name, "must be a continuous-time system (dt = 0); "
                             "use control.frequency_response for a sampled one")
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
