"""The ride table of a closed loop: the LTI loop (:func:`closed_loop`), by
band-limited H2 on the LTI model or by quadrature on the exact model
(:func:`closed_loop_rms`), and the road-filter fit both the design and the
evaluation use (:func:`road_fit`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np

from ..errors import ModelError, ParameterError
from ..iso2631 import weighting_abs
from ..mechanics import strut_rows
from ..params import Vehicle, safe_name
from ..ride import (RMS_KEYS, WEIGHTED, adaptive_quad_psd, band_gramian, check_road, check_speeds,
                    weighted_vehicle)
from ..road import Road, check_speed, road_block, spectral_matrix
from ..statespace import ACTUATOR_INPUTS, ROAD_INPUTS, freqresp, lti
from ..vehicle import (OUTPUTS, check_band, check_vehicle, dynamic_stiffness, outputs_from_frf,
                       road_forcing)
from .laws import ACTUATOR_KEYS, _check_controller


#: Spatial band of the shaping filters of the H2 closed-loop evaluation
#: [cycles/m], a decade below :data:`hisride.road.FIT_BAND` (11 poles, 9
#: zeros; 0.002 Hz at 20 m/s).  A controller that feeds back absolute
#: velocities (skyhook, the H2 designs) makes the force and the strut travel
#: follow the road's velocity at low frequency (PSD ~ f^-0.5 on the paper's
#: road, integrable but slow to die out): the passive car's fit, down to
#: 0.03 Hz (:func:`hisride.road.fit_band_for`), misses 1-2 % of their RMS,
#: this one about 0.7 % on the canonical car with skyhook (and 3-5 % of an
#: H2 design whose velocity sensors see DC, whose travel follows the road's
#: velocity further down; see :class:`H2Weights`).  The band does not
#: depend on the speed, so one fit serves every speed (it is cached).
EVAL_FIT_BAND = (1e-4, 10.0)


def road_fit(speed: float, band_hz=(0.0, 20.0)) -> dict:
    """Shaping-filter fit settings of the closed-loop evaluation at ``speed``.

    :data:`EVAL_FIT_BAND`, widened above when 1.5 ``band_hz[1]`` / ``speed``
    exceeds it (two poles and zeros per extra decade, as
    :func:`hisride.road.fit_band_for`); keyword arguments of
    :func:`hisride.road.road_block`.
    """
    v = check_speed(speed)
    k_lo, k_hi = EVAL_FIT_BAND
    hi = float(band_hz[1])
    if math.isfinite(hi):
        k_hi = max(k_hi, 1.5 * hi / v)
    extra = math.log10(k_hi / EVAL_FIT_BAND[1])
    n_poles = 11 + 2 * math.ceil(extra - 1e-9)
    return {"band": (k_lo, k_hi), "n_poles": n_poles, "n_zeros": n_poles - 2}


def _check_plant(sys) -> control.StateSpace:
    need = list(ROAD_INPUTS) + list(ACTUATOR_INPUTS)
    if not isinstance(sys, control.StateSpace) or not set(need) <= set(sys.input_labels):
        raise ParameterError("sys", sys, "must be the car with actuators, "
                             "hisride.lti(v, actuators=True) or a model with its signals")
    return sys


def closed_loop(v: Vehicle, controller: control.StateSpace, sys: control.StateSpace | None = None,
                weighted: bool = True) -> control.StateSpace:
    """The car's LTI model with the controller in the loop.

    ::

        xi, xidot --> [vehicle] --y--> [K] --u_l, u_r--+
                        ^    +--> outputs               |
                        +-------------------------------+

    Parameters
    ----------
    v : Vehicle
    controller : control.StateSpace
        u = K(s) y.
    sys : control.StateSpace, optional
        The car with actuators (default ``hisride.lti(v, actuators=True)``).
    weighted : bool
        Add the ISO 2631-1 weighted accelerations ``bounce_acc_wk``,
        ``roll_acc_we`` (default True).

    Returns
    -------
    control.StateSpace
        Inputs :data:`hisride.statespace.ROAD_INPUTS`; outputs
        :data:`hisride.ride.RMS_KEYS` (or the unweighted ones), ``u_l, u_r``
        [N] and ``edot_l, edot_r`` [m/s].
    """
    check_vehicle(v)
    k = _check_controller(controller)
    plant = lti(v, actuators=True) if sys is None else _check_plant(sys)
    outs = [o for o in RMS_KEYS if weighted or o not in WEIGHTED]
    if weighted:     # two blocks, not four: interconnect's cost grows with the blocks
        plant = weighted_vehicle(v, plant, inputs=plant.input_labels,
                                 outputs=list(plant.output_labels) + list(WEIGHTED))
    outs = outs + list(ACTUATOR_INPUTS) + ["edot_l", "edot_r"]
    try:
        return control.interconnect([plant, k], inplist=list(ROAD_INPUTS), outlist=outs,
                                    inputs=list(ROAD_INPUTS), outputs=outs,
                                    name=safe_name(f"cl_{v.name}_{k.name}"),
                                    check_unused=False)
    except RuntimeError as err:
        if "algebraic loop" not in str(err):
            raise
        raise ModelError(f"controller {k.name!r} with feedthrough (D != 0) and the model "
                         f"{plant.name!r}, which has feedthrough from u_l, u_r to the signals "
                         "it measures, form an algebraic loop (a reduced model's residualised "
                         "modes leave some): use the full model, lti(car, actuators=True)") \
            from None


@dataclass(frozen=True)
class ClosedLoopRMS:
    """Ride table of a closed loop: ``values[speed][key]``.

    Attributes
    ----------
    method : str
        ``"quadrature"`` (exact model) or ``"h2"`` (LTI model).
    band_hz : tuple of float
    road : Road
    speeds : tuple of float
        [m/s]
    values : dict
        {speed: {key: value}} for :data:`hisride.ride.RMS_KEYS` (RMS, SI) and
        :data:`ACTUATOR_KEYS` (RMS force [N], mean power [W]).
    poles : ndarray
        Closed-loop poles of the LTI model [rad/s] (checked stable).
    """

    method: str
    band_hz: tuple
    road: Road
    speeds: tuple
    values: dict
    poles: np.ndarray = field(repr=False)

    def as_dict(self) -> dict:
        """JSON form: {"method", "band_hz", "road", "speeds": {f"{v:g}": {key: value}}}."""
        return {"method": self.method, "band_hz": list(self.band_hz),
                "road": self.road.as_dict(),
                "speeds": {f"{s:g}": dict(self.values[s]) for s in self.speeds}}


def _signal_rows(v: Vehicle, s: np.ndarray, names) -> tuple[np.ndarray, np.ndarray]:
    """Measured signals y = C_y(s) Y + E_y(s) xi of the exact model, (n, m, 4), (n, m, 2)."""
    n = s.size
    b = v.body.half_spacing
    lrows = strut_rows(b)
    cy = np.zeros((n, len(names), 4), dtype=complex)
    ey = np.zeros((n, len(names), 2), dtype=complex)
    dof = {"y_wl": 0, "y_wr": 1, "y": 2, "theta": 3}
    for i, name in enumerate(names):
        base = name.replace("dot", "") if name.endswith(("dot_wl", "dot_wr")) or name in (
            "ydot", "thetadot") else None
        if name in dof:
            cy[:, i, dof[name]] = 1
        elif base in dof:
            cy[:, i, dof[base]] = s
        elif name in ("e_l", "e_r", "deflection_left", "deflection_right"):
            cy[:, i] = lrows[0 if name in ("e_l", "deflection_left") else 1]
        elif name in ("edot_l", "edot_r"):
            cy[:, i] = s[:, None] * lrows[0 if name == "edot_l" else 1]
        elif name in ("bounce_acc", "roll_acc"):
            cy[:, i, 2 if name == "bounce_acc" else 3] = s ** 2
        elif name in ("ydot_bl", "ydot_br"):
            cy[:, i, 2] = s
            cy[:, i, 3] = s * (b if name == "ydot_bl" else -b)
        else:  # tyre forces: (k_t + c_t s) (xi - y_w)
            j = 0 if name == "tyre_force_left" else 1
            corner = v.left if j == 0 else v.right
            tyre = corner.tyre_stiffness + corner.tyre_damping * s
            cy[:, i, j] = -tyre
            ey[:, i, j] = tyre
    return cy, ey


def _exact_response(v: Vehicle, k: control.StateSpace, f: np.ndarray):
    """Closed-loop FRFs of the exact model per unit road height (left, right).

    At s = j 2 pi f, with u = K(s) (C_y Y + E_y xi)::

        [D(s) - L^T K(s) C_y(s)] Y = [F(s) + L^T K(s) E_y(s)] xi

    Returns (H of :data:`hisride.vehicle.OUTPUTS` (n, 6, 2), u (n, 2, 2),
    edot (n, 2, 2)).
    """
    s = 2j * np.pi * f
    lrows = strut_rows(v.body.half_spacing)
    cy, ey = _signal_rows(v, s, list(k.input_labels))
    kk = freqresp(k, 2 * np.pi * f) if k.nstates else np.broadcast_to(
        np.asarray(k.D, dtype=complex), (f.size, 2, len(k.input_labels)))
    lk = np.einsum("ji,njm->nim", lrows, kk)                        # L^T K (n, 4, m)
    lhs = dynamic_stiffness(v, s) - lk @ cy
    rhs = road_forcing(v, s) + lk @ ey
    y = np.linalg.solve(lhs, rhs)                                    # (n, 4, 2)
    u = kk @ (cy @ y + ey)                                           # (n, 2, 2)
    edot = s[:, None, None] * np.einsum("ji,nik->njk", lrows, y)
    return outputs_from_frf(v, s, y), u, edot


def _quadrature(v, k, road, speeds, band, poles) -> dict:
    """The ride table of every speed by one adaptive quadrature: the speeds
    share the nodes, so the exact closed loop is solved once per frequency
    (the panels are bisected until every speed's every column converges);
    the LTI closed loop's pole frequencies are panel edges (a controller
    holding a road filter has poles of a few mHz)."""
    lo, hi = band
    idx = {o: i for i, o in enumerate(OUTPUTS)}
    n_cols = len(RMS_KEYS) + 6

    def integrand(f):
        h, u, edot = _exact_response(v, k, f)
        wk2, we2 = weighting_abs("Wk", f) ** 2, weighting_abs("We", f) ** 2
        cols = []
        for speed in speeds:
            sx = spectral_matrix(road, f, speed, v.body.track_width)
            auto = lambda x: np.einsum("nij,njk,nik->ni", np.conj(x), sx, x).real  # noqa: E731
            sh, su, se = auto(h), auto(u), auto(edot)
            cross = np.einsum("nij,njk,nik->ni", np.conj(u), sx, edot).real     # Re S_u,edot
            bound = np.sqrt(np.maximum(su * se, 0.0))                          # |cross| <= bound
            cols += [sh[:, idx["bounce_acc"]] * wk2, sh[:, idx["roll_acc"]] * we2]
            cols += [sh[:, idx[key]] for key in RMS_KEYS[2:]]
            # cross + 2 bound lies in [bound, 3 bound]: never a cancellation near zero
            cols += [su[:, 0], su[:, 1], cross[:, 0] + 2 * bound[:, 0],
                     cross[:, 1] + 2 * bound[:, 1], bound[:, 0], bound[:, 1]]
        return np.column_stack(cols)

    bps = list(np.linspace(lo, hi, 9)[1:-1])
    with np.errstate(all="ignore"):   # a force ~ body velocity: PSD ~ f^-1/2 near 0 Hz
        ms, _ = adaptive_quad_psd(integrand, lo, hi, rtol=1e-5, breakpoints=bps,
                                  features=np.unique(np.abs(poles) / (2 * np.pi)))
    out = {}
    for j, speed in enumerate(speeds):
        m = ms[j * n_cols:(j + 1) * n_cols]
        rms = [math.sqrt(max(x, 0.0)) for x in m[:len(RMS_KEYS) + 2]]
        power = [m[-4] - 2 * m[-2], m[-3] - 2 * m[-1]]
        out[speed] = dict(zip(RMS_KEYS + ACTUATOR_KEYS, rms + power))
    return out


#: Relative move of the road poles that :func:`_h2_modal` averages over when
#: the loop shares them.
_POLE_NUDGE = 1e-5


def _h2_modal(cl, road: Road, v: Vehicle, speed: float, band):
    """:func:`_h2` by the modal expansion of the closed loop behind the road
    filters (:func:`hisride.car.h2.road_residues`): the same rational system
    and band, milliseconds per speed."""
    from ..car.h2 import road_residues
    from ..car.modal_h2 import band_covariance
    inputs = [("xi_l", "xidot_l", 1.0, 0.0), ("xi_r", "xidot_r", -1.0, 0.0)]
    lab = cl.outputs
    keys = list(RMS_KEYS) + list(ACTUATOR_INPUTS)
    a = [lab.index(k) for k in keys] + [lab.index(u) for u in ACTUATOR_INPUTS]
    b = [lab.index(k) for k in keys] + [lab.index(f"edot_{s[0]}") for s in ("left", "right")]

    def cov_at(scale):
        lam, res, delays = road_residues(cl, road, v.body.track_width, speed, inputs,
                                         road_fit(speed, band), pole_scale=scale)
        return band_covariance(lam, res, delays,
                               (2 * math.pi * band[0], 2 * math.pi * band[1]), (a, b))

    try:
        cov = cov_at(1.0)
    except ModelError:
        # A controller designed at this speed holds the road filter, so the loop
        # behind the road has double poles.  The covariance is smooth in the road
        # poles: the mean of two scalings 1 +- delta is the limit to O(delta^2)
        # (1e-10), and the residues' growth ~ 1/delta costs ~eps/delta (1e-11).
        cov = 0.5 * (cov_at(1.0 + _POLE_NUDGE) + cov_at(1.0 - _POLE_NUDGE))
    out = {key: math.sqrt(max(cov[i], 0.0)) for i, key in enumerate(RMS_KEYS)}
    n = len(RMS_KEYS)
    for j, side in enumerate(("left", "right")):
        out[f"force_{side}"] = math.sqrt(max(cov[n + j], 0.0))
        out[f"power_{side}"] = float(cov[len(keys) + j])
    return out


def _h2(cl: control.StateSpace, road: Road, v: Vehicle, speed: float, band):
    rb = road_block(road, v.body.track_width, speed, **road_fit(speed, band))
    sys = control.interconnect([rb, cl], inplist=["w_in", "w_anti"],
                               outlist=list(cl.output_labels), check_unused=False)
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    if np.any(d != 0):
        raise ModelError("the closed loop has feedthrough from the road noise: infinite variance")
    p = band_gramian(a, b, band)
    cov = c @ p @ c.T
    lab = list(cl.output_labels)
    out = {key: math.sqrt(max(cov[lab.index(key), lab.index(key)], 0.0)) for key in RMS_KEYS}
    for j, side in enumerate(("left", "right")):
        iu, ie = lab.index(ACTUATOR_INPUTS[j]), lab.index(f"edot_{side[0]}")
        out[f"force_{side}"] = math.sqrt(max(cov[iu, iu], 0.0))
        out[f"power_{side}"] = float(cov[iu, ie])
    return out


def closed_loop_rms(v: Vehicle, controller: control.StateSpace, road: Road, speeds,
                    band_hz=(0.0, 20.0), method: str = "quadrature",
                    sys: control.StateSpace | None = None) -> ClosedLoopRMS:
    """Ride table of a linear controller on the car, per speed.

    Parameters
    ----------
    v : Vehicle
    controller : control.StateSpace
        u = K(s) y: inputs among :data:`MEASURABLE`, outputs ``u_l, u_r`` [N].
    road : Road
    speeds : sequence of float
        [m/s]
    band_hz : (float, float)
        Band [Hz], finite.
    method : {"quadrature", "h2"}
        ``"quadrature"`` (default): the exact model, closed algebraically at
        each frequency s = j 2 pi f,

            [D(s) - L^T K(s) C_y(s)] Y = [F(s) + L^T K(s) E_y(s)] xi,
            u = K(s) [C_y(s) Y + E_y(s) xi],

        with D the exact dynamic stiffness
        (:func:`hisride.vehicle.dynamic_stiffness`), F the road forcing
        (:func:`hisride.vehicle.road_forcing`), L the strut rows, K(s) the
        controller's frequency response and C_y, E_y the measured signals'
        rows (e.g. ydot_bl = s (y + b theta)); the outputs H (eq. 6), the
        one-sided PSDs S = H^* S_xi H^T (:func:`hisride.road.spectral_matrix`,
        ISO weightings |W|^2 on the accelerations) and the cross-PSD of u and
        edot are integrated by :func:`hisride.ride.adaptive_quad_psd` (all
        speeds on shared nodes; from 0 Hz in f = f_s t^2, since a force or a
        travel that follows the road's velocity has a PSD ~ f^-1/2 there; the
        LTI loop's pole frequencies as panel edges; rtol 1e-5;
        the power as the integral of Re S_u,edot + 2 sqrt(S_uu S_ee), which
        lies between 1 and 3 times sqrt(S_uu S_ee), less twice that of
        sqrt(S_uu S_ee), so it is accurate relative to RMS(u) RMS(edot) and
        never a cancellation near zero).  ``"h2"``: the LTI closed loop of
        :func:`closed_loop` behind the road shaping filters, band-limited:
        mean squares diag(C P C^T) and mean power C_u P C_edot^T of the band
        Gramian P, computed by the modal expansion of the closed loop
        (:func:`hisride.car.modal_h2.band_covariance`; the closed loop in
        modal form once for every speed; a controller designed at that speed
        holds the road's filter, and the double poles are taken as the limit
        of the road poles moved by 1e-5 either side) or, when its
        eigenvectors are ill conditioned, by :func:`hisride.ride.band_gramian`.
    sys : control.StateSpace, optional
        The car's LTI model with actuators (default
        ``hisride.lti(v, actuators=True, band_hz=band_hz)``), used by
        ``"h2"`` and, by both methods, for the stability check.

    Returns
    -------
    ClosedLoopRMS
        ``values[speed]`` holds :data:`hisride.ride.RMS_KEYS` and
        :data:`ACTUATOR_KEYS`.  Road response only (noise-free sensors).

    Raises
    ------
    ModelError
        If the closed loop of the LTI model is unstable (the exact model's
        stability is not checked separately; the two agree within the LTI
        model's 1 % accuracy).
    """
    check_vehicle(v)
    k = _check_controller(controller)
    check_road(road)
    speeds = check_speeds(speeds)
    lo, hi = check_band(band_hz, finite="(the band of the quadrature)")
    if method not in ("quadrature", "h2"):
        raise ParameterError("method", method, "must be 'quadrature' or 'h2'")
    plant = lti(v, actuators=True, band_hz=(lo, hi)) if sys is None else _check_plant(sys)
    cl = closed_loop(v, k, sys=plant)
    a = np.asarray(cl.A)
    # the H2 route's modal form needs the eigenvectors too; quadrature only the poles
    eig = np.linalg.eig(a) if method == "h2" else None
    poles = eig[0] if eig is not None else np.linalg.eigvals(a)
    if poles.size and np.max(poles.real) >= 0:
        raise ModelError(f"the closed loop of {v.name!r} with controller {k.name!r} is "
                         f"unstable (max Re(pole) = {np.max(poles.real):.3g} 1/s)")
    values = {}
    modal = None
    if method == "h2":
        from ..car.h2 import MODAL_COND_LIMIT, ModalPlant
        modal = ModalPlant(cl, eig)   # stable: checked above
        if modal.cond > MODAL_COND_LIMIT:
            modal = None         # nearly defective: the Gramian's matrix-log path
    quad = _quadrature(v, k, road, speeds, (lo, hi), poles) if method == "quadrature" else None
    for speed in speeds:
        if quad is not None:
            values[speed] = quad[speed]
        else:
            values[speed] = (_h2_modal(modal, road, v, speed, (lo, hi)) if modal is not None
                             else _h2(cl, road, v, speed, (lo, hi)))
        bad = [key for key, x in values[speed].items() if not math.isfinite(x)]
        if bad:
            raise ModelError(f"non-finite {', '.join(bad)} at {speed:g} m/s")
    return ClosedLoopRMS(method, (lo, hi), road, speeds, values, poles)
