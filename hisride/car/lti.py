"""Any car as a python-control system: the mechanics block and the rational
network block joined with ``control.interconnect``, the order self-sized.

::

    xi_<c>, xidot_<c>  -->  +------+  e_<c>, edot_<c>  +-----+
    (u_<c>)            -->  | mech | ---------------> | his |
                            |      | <--------------- |     |
                            +------+      F_<c>       +-----+
                               |
                               v  DOFs, rates, e, edot, accelerations,
                                  tyre forces, deflections, zdot_b_<c>, pressures

The network block (:func:`hisride.hydraulics.rational_graph.graph_block`)
approximates every pipe by its radial-mode branch bank (``branches`` per
pipe) and ``segments`` Pi-sections; the order is the smallest uniform one
whose displacement FRFs meet the 1 % / 1 deg bound of
:mod:`hisride.accuracy` against the exact model over the band, screened in
the frequency domain (:func:`rational_frf`) before the block is built.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..accuracy import FLOOR_FRACTION, MAG_BOUND, PHASE_BOUND_DEG, REFERENCE_BAND_HZ, entry_errors
from ..errors import ParameterError
from ..hydraulics.rational import DEFAULT_BRANCHES, DEFAULT_SEGMENTS
from ..params import safe_name
from ..vehicle import check_band
from . import mechanics as mech
from .model import check_car, frf as exact_frf, road_forcing
from .params import Car
from .statespace import mechanical_block

__all__ = ["CarAccuracy", "car_lti", "car_lti_order", "car_accuracy", "rational_frf", "lti_frf",
           "MAX_BRANCHES", "MAX_SEGMENTS"]

#: Largest uniform order the self-sizing tries.
MAX_BRANCHES = 12
MAX_SEGMENTS = 6
#: Frequencies of the accuracy grid over the band.
N_FREQ = 400


@dataclass(frozen=True)
class CarAccuracy:
    """Largest normalised magnitude error [-] and phase error [deg] of the
    rational model's displacement FRFs over the band, and its order."""

    branches: int
    segments: int
    max_mag: float
    max_phase_deg: float
    n_states: int

    def within(self, mag: float = MAG_BOUND, phase_deg: float = PHASE_BOUND_DEG) -> bool:
        return self.max_mag <= mag and self.max_phase_deg <= phase_deg


def rational_frf(car: Car, freqs_hz, branches: int, segments: int) -> np.ndarray:
    """Displacement FRFs of the rational model (the frequency response of
    :func:`car_lti` without building it), shape (n, n_dofs, n_corners)."""
    from ..hydraulics.coupling import displacement_matrix
    from ..hydraulics.rational_graph import graph_volume_stiffness
    s = 2j * np.pi * np.asarray(freqs_hz, dtype=float)
    d = (s[:, None, None] ** 2 * mech.mass_matrix(car) + s[:, None, None] * mech.damping_matrix(car)
         + mech.stiffness_matrix(car)).astype(complex)
    if car.hydraulics is not None:
        for net in car.hydraulics.circuits:
            w = displacement_matrix(car, net)
            kv = graph_volume_stiffness(net, car.hydraulics, s, branches, segments)
            d = d + np.einsum("pa,npq,qb->nab", w, kv, w)
    return np.linalg.solve(d, road_forcing(car, s))


def _grid(band) -> np.ndarray:
    return np.linspace(band[0], band[1], N_FREQ)


def _reference(car: Car, band):
    f = _grid(band)
    t = exact_frf(car, f)
    ref = np.linspace(0.0, max(band[1], REFERENCE_BAND_HZ[1]), N_FREQ)
    floor = FLOOR_FRACTION * np.max(np.abs(exact_frf(car, ref)), axis=0)
    return f, t, floor


def _errors(car, band, branches, segments, ref=None) -> CarAccuracy:
    from ..hydraulics.rational_graph import graph_state_count
    f, t, floor = _reference(car, band) if ref is None else ref
    mag, phase = entry_errors(rational_frf(car, f, branches, segments), t, floor)
    n = 2 * len(car.dofs) + (graph_state_count(car, branches, segments)
                             if car.hydraulics is not None else 0)
    return CarAccuracy(branches, segments, float(mag.max()), float(phase.max()), n)


def car_accuracy(car: Car, branches: int = DEFAULT_BRANCHES, segments: int = DEFAULT_SEGMENTS,
                 band_hz=(0.0, 20.0)) -> CarAccuracy:
    """The accuracy of the rational model of order (``branches``, ``segments``)."""
    check_car(car)
    return _errors(car, check_band(band_hz, finite="(the band the model is checked over)"),
                   branches, segments)


def car_lti_order(car: Car, band_hz=(0.0, 20.0)) -> CarAccuracy:
    """The smallest uniform order meeting the bound: branches first (the pipes'
    friction), then segments (their compressibility); the best one tried, with
    an :class:`~hisride.order.AccuracyWarning`, if none does."""
    from ..order import AccuracyWarning
    check_car(car)
    band = check_band(band_hz, finite="(the band the model is checked over)")
    if car.hydraulics is None:
        return CarAccuracy(0, 0, 0.0, 0.0, 2 * len(car.dofs))
    ref = _reference(car, band)
    best = None
    for segments in (DEFAULT_SEGMENTS, 2, 3, MAX_SEGMENTS):
        for branches in (DEFAULT_BRANCHES, 4, 6, 8, MAX_BRANCHES):
            acc = _errors(car, band, branches, segments, ref)
            if acc.within():
                return acc
            if best is None or acc.max_mag / MAG_BOUND + acc.max_phase_deg / PHASE_BOUND_DEG < \
                    best.max_mag / MAG_BOUND + best.max_phase_deg / PHASE_BOUND_DEG:
                best = acc
    warnings.warn(AccuracyWarning(
        f"no uniform order up to {MAX_BRANCHES} branches x {MAX_SEGMENTS} segments meets "
        f"{100 * MAG_BOUND:g} % / {PHASE_BOUND_DEG:g} deg for {car.name!r}; using "
        f"{best.branches} x {best.segments} ({100 * best.max_mag:.2f} %, "
        f"{best.max_phase_deg:.2f} deg); the exact model is exact"), stacklevel=2)
    return best


def car_lti(car: Car, branches: int | None = None, segments: int | None = None,
            band_hz=(0.0, 20.0), actuators: bool = False, name: str | None = None,
            loads=None):
    """The car as a ``control.StateSpace`` with named signals (module docstring).

    Parameters
    ----------
    car : Car
    branches, segments : int, optional
        Pipe model order; default: the smallest meeting the bound over
        ``band_hz`` (:func:`car_lti_order`).
    band_hz : (float, float)
        Band of the accuracy bound [Hz].
    actuators : bool
        Add inputs ``u_<corner>`` [N], strut forces pushing body and wheel apart.
    name : str, optional
        System name (default: the car's name through :func:`safe_name`).
    loads : hisride.car.loads.BodyLoads, optional
        The handling model's body loads: adds their inputs (``a_y`` and
        ``a_x`` [m/s^2], or ``F_y`` [N]) after the others, and the outputs
        ``load_transfer_<axle>`` [N] (and ``a_y`` in the force form).

    Returns
    -------
    control.StateSpace
        Inputs ``xi_<c>`` [m], ``xidot_<c>`` [m/s] (then ``u_<c>`` [N]);
        outputs the DOFs (:attr:`Car.dofs`) [m, rad], their rates, ``e_<c>``,
        ``edot_<c>``, ``bounce_acc``, ``roll_acc``, ``pitch_acc``,
        ``tyre_force_<c>``, ``deflection_<c>``, ``zdot_b_<c>`` and the chamber
        pressures ``p_<corner>_<chamber>`` [Pa].  States: the DOFs [m, rad],
        ``<dof>_rate`` (= Ydot - M^-1 C_t xi [m/s, rad/s]), and per circuit node
        pressures [MPa] and branch flows [1e-4 m^3/s].
    """
    import control
    check_car(car)
    if not isinstance(actuators, bool):
        raise ParameterError("actuators", actuators, "must be True or False")
    name = safe_name(car.name) if name is None else safe_name(name)
    if car.hydraulics is not None and (branches is None or segments is None):
        order = car_lti_order(car, band_hz)
        branches = order.branches if branches is None else branches
        segments = order.segments if segments is None else segments
    m = mechanical_block(car, name="mech", loads=loads)
    c = car.corner_names
    inputs = [f"xi_{t}" for t in c] + [f"xidot_{t}" for t in c]
    if actuators:
        inputs += [f"u_{t}" for t in c]
    if loads is not None:
        inputs += list(loads.inputs)
    if car.hydraulics is None:
        outputs = list(m.output_labels)
        blocks = [m]
    else:
        from ..hydraulics.rational_graph import graph_block
        his = graph_block(car, branches, segments, name="his")
        outputs = list(m.output_labels) + [x for x in his.output_labels if x.startswith("p_")]
        blocks = [m, his]
    sys = control.interconnect(blocks, inplist=inputs, outlist=outputs, inputs=inputs,
                               outputs=outputs, name=name, check_unused=False)
    return sys


def lti_frf(car: Car, sys, freqs_hz) -> np.ndarray:
    """Displacement FRFs of ``sys`` from :func:`car_lti`, shape
    (n, n_dofs, n_corners), the layout of :func:`hisride.car.model.frf`: the
    DOF outputs per road height together with its rate, xi_<c> + s xidot_<c>
    (the road velocity is the height's derivative)."""
    from ..vehicle import check_freqs_hz
    f = check_freqs_hz(freqs_hz)
    if getattr(sys, "dt", 0):
        raise ParameterError("sys", sys.name, "must be a continuous-time system")
    corners, dofs = car.corner_names, car.dofs
    s = 2j * np.pi * f
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    rows = [sys.output_labels.index(x) for x in dofs]
    cols_h = [sys.input_labels.index(f"xi_{k}") for k in corners]
    cols_v = [sys.input_labels.index(f"xidot_{k}") for k in corners]
    n = a.shape[0]
    # (sI - A)^-1 B for the two input groups, all frequencies at once
    res = np.linalg.solve(s[:, None, None] * np.eye(n) - a, b[None][:, :, cols_h + cols_v])
    g = c[rows] @ res + d[rows][:, cols_h + cols_v]
    k = len(corners)
    return g[:, :, :k] + s[:, None, None] * g[:, :, k:]
