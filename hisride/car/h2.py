"""RMS of any car by band-limited H2 norms, with the exact axle delay.

The rear wheels run on the front wheels' paths, so axle g's road is the
front road tau_g = (x_front - x_g) / V later.  The car is driven by two
unit white noises through the two-track road filter F (in-phase and
anti-phase parts, :func:`hisride.road.road_block`)::

    w_in, w_anti --> [road F] --> e^(-s tau_g) --> xi_<c>, xidot_<c> of axle g
                                                    --> [car] --> [ISO weightings] --> RMS keys

Two routes answer the same question as quadrature
(:func:`hisride.car.ride.car_rms_quadrature`) over the band:

``"modal"`` (exact, the default)
    The delay-free part (car LTI + weightings, the "plant") is put in modal
    form once per car; per speed the road filter's poles and residues are
    known in closed form, so every axle's rational transfer G_g = H_g F is a
    sum of simple-pole terms, and the band-limited variance with the delays
    is a double sum over poles of closed-form integrals of
    e^(j w tau) / (j w - lambda) (exponential integrals,
    :mod:`hisride.car.modal_h2`).  Milliseconds per speed.
``"pade"``
    The delay by a cascade of m [4/4] Pade all-pass sections whose delays
    tau_i sum to tau and are spread by +-20 % (distinct poles); each section
    has |D| = 1 exactly and a phase error of about (4!)^2 / (8! 9!) x^9 at
    x = omega tau_i, so m is the smallest count keeping it below ``tol``
    (default 1e-4) at the band edge.  The RMS is then :func:`hisride.rms_h2`
    of the whole rational system (Gawronski's band Gramian).  The cascade's
    eigenvectors are ill conditioned (cond 1e11-1e19), so the Gramian takes
    the matrix-logarithm path: seconds per speed.  Kept as the independent
    check of the modal route.

``"auto"`` takes the modal route unless the plant's eigenvectors are
ill conditioned (cond > 1e10) or a road pole coincides with a plant pole
(the partial fractions need simple poles), and then the Pade route.
Both routes use the road filter's rational fit (hundredths of a dB), the
source of their ~0.1 % difference from quadrature.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

from ..eigen import eigenbasis_inverse
from ..errors import ModelError, ParameterError
from ..iso2631 import weighting_block
from ..params import safe_name
from ..ride import check_road, rms_h2
from ..road import check_speed, fit_band_for, road_block, road_filters
from ..vehicle import check_band
from .lti import car_lti
from .mechanics import geometry
from .modal_h2 import band_variance
from .model import check_car
from .params import Car
from .ride import car_rms_keys

__all__ = ["delay_sections", "delay_block", "car_ride_system", "ride_plant", "ModalPlant",
           "modal_plant", "road_residues", "car_rms_h2", "car_rms_h2_table", "PADE_ORDER",
           "ROUTES"]

#: Routes of :func:`car_rms_h2` (module docstring).
ROUTES = ("auto", "modal", "pade")
#: Largest eigenvector condition number the modal route accepts.
MODAL_COND_LIMIT = 1e10

#: Order of each Pade section of the delay.
PADE_ORDER = 4
_SPREAD = 0.2


def delay_sections(tau: float, f_max_hz: float, tol: float = 1e-4) -> np.ndarray:
    """The section delays tau_i [s] (summing to ``tau``) of :func:`delay_block`."""
    if not (math.isfinite(tau) and tau >= 0):
        raise ParameterError("tau", tau, "must be a finite delay >= 0 [s]")
    if tau == 0:
        return np.zeros(0)
    n = PADE_ORDER
    const = math.factorial(n) ** 2 / (math.factorial(2 * n) * math.factorial(2 * n + 1))
    x_max = (tol / const) ** (1 / (2 * n + 1))            # per-section omega tau bound
    x = 2 * math.pi * f_max_hz * tau
    m = max(1, math.ceil(x * (1 + _SPREAD) / x_max))
    spread = np.linspace(1 - _SPREAD, 1 + _SPREAD, m) if m > 1 else np.ones(1)
    return tau * spread / spread.sum()


def _pade_section(tau: float):
    num, den = control.pade(tau, PADE_ORDER)
    sec = control.ss(control.tf(num, den))
    return tuple(np.asarray(x, dtype=float) for x in (sec.A, sec.B, sec.C, sec.D))


def delay_block(tau: float, f_max_hz: float, inputs, outputs, tol: float = 1e-4,
                name: str = "delay") -> control.StateSpace:
    """A stable all-pass approximant of e^(-s tau) on each channel (module
    docstring), accurate in phase to ``tol`` rad up to ``f_max_hz``."""
    taus = delay_sections(tau, f_max_hz, tol)
    a, b, c, d = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.eye(1)
    for t in taus:
        sa, sb, sc, sd = _pade_section(t)
        n, k = a.shape[0], sa.shape[0]
        a = np.block([[a, np.zeros((n, k))], [sb @ c, sa]])
        b = np.vstack([b, sb @ d])
        c = np.hstack([sd @ c, sc])
        d = sd @ d
    channels = len(inputs)
    eye = np.eye(channels)
    return control.ss(np.kron(eye, a), np.kron(eye, b), np.kron(eye, c), np.kron(eye, d),
                      inputs=list(inputs), outputs=list(outputs), name=name)


def _paths(car: Car):
    """(front-left, front-right, rear-left, rear-right) corner names, checking that the
    rear wheels run on the front wheels' paths (the Pade route's layout)."""
    if len(car.corners) != 4 or not (car.has_roll and car.has_pitch):
        raise ParameterError("car", car.name, "must have four corners on two axles and two "
                             "sides for the Pade route (use route='modal' or "
                             "car_rms_quadrature)")
    cs = sorted(car.corners, key=lambda c: (-c.x, -c.y))
    fl, fr, rl, rr = cs
    if not (fl.x == fr.x and rl.x == rr.x and fl.y == rl.y and fr.y == rr.y and fl.y > fr.y):
        raise ParameterError("car.corners", [(c.name, c.x, c.y) for c in car.corners],
                             "must be a rectangle (rear wheels on the front wheels' paths) "
                             "for the Pade route; use car_rms_quadrature")
    return fl, fr, rl, rr


def _layout(car: Car):
    """(track [m], {corner: +1 left path / -1 right path}, [(x, [corners])] by axle,
    front first): every corner on one of two wheel paths (the modal route's layout)."""
    ys = sorted({c.y for c in car.corners}, reverse=True)
    if len(ys) != 2:
        raise ParameterError("car.corners", [(c.name, c.y) for c in car.corners],
                             "must lie on exactly two wheel paths (two distinct y) for the "
                             "H2 route; use car_rms_quadrature")
    side = {c.name: (1.0 if c.y == ys[0] else -1.0) for c in car.corners}
    xs = sorted({c.x for c in car.corners}, reverse=True)
    axles = [(x, [c.name for c in car.corners if c.x == x]) for x in xs]
    return ys[0] - ys[1], side, axles


def _renamed(block, inputs, outputs, name):
    return control.ss(block.A, block.B, block.C, block.D, inputs=inputs, outputs=outputs,
                      name=name)


def _output_blocks(car: Car) -> list:
    """The ISO 2631-1 weightings and the body points' rows after the car's outputs."""
    blocks = [weighting_block("Wk", "bounce_acc", "bounce_acc_wk")]
    if car.has_roll:
        blocks.append(weighting_block("We", "roll_acc", "roll_acc_we"))
    if car.has_pitch:
        blocks.append(weighting_block("We", "pitch_acc", "pitch_acc_we"))
    body = ["bounce_acc"] + (["roll_acc"] if car.has_roll else []) + \
        (["pitch_acc"] if car.has_pitch else [])
    for p, row in zip(car.body_points, geometry(car, car.body_points)):
        # z_b = z + y theta - x phi at the point, in acceleration
        blocks.append(control.ss([], [], [], [row], inputs=body,
                                 outputs=[f"point_acc_{p.name}"], name=f"point_{p.name}"))
        blocks.append(weighting_block("Wk", f"point_acc_{p.name}", f"point_acc_wk_{p.name}"))
    return blocks


def car_ride_system(car: Car, road, speed: float, sys=None, band_hz=(0.0, 20.0),
                    tol: float = 1e-4) -> control.StateSpace:
    """The Pade route's system: road filters, axle delay, the car's LTI model and
    the ISO 2631-1 weightings in one LTI system driven by unit white noise
    (``w_in``, ``w_anti``), outputs :func:`hisride.car.ride.car_rms_keys`."""
    check_car(car)
    check_road(road)
    speed = check_speed(speed)
    lo, hi = check_band(band_hz, finite="for the axle delay's approximant")
    fl, fr, rl, rr = _paths(car)
    track = fl.y - fr.y
    fit = fit_band_for(speed, (lo, hi))
    base = road_block(road, track, speed, **fit)
    front = _renamed(base, ["w_in", "w_anti"],
                     [f"xi_{fl.name}", f"xi_{fr.name}", f"xidot_{fl.name}", f"xidot_{fr.name}"],
                     "road_front")
    rear = _renamed(base, ["w_in_d", "w_anti_d"],
                    [f"xi_{rl.name}", f"xi_{rr.name}", f"xidot_{rl.name}", f"xidot_{rr.name}"],
                    "road_rear")
    delay = delay_block((fl.x - rl.x) / speed, hi, ["w_in", "w_anti"], ["w_in_d", "w_anti_d"],
                        tol)
    vehicle = car_lti(car, band_hz=(lo, hi)) if sys is None else sys
    keys = list(car_rms_keys(car))
    return control.interconnect([front, delay, rear, vehicle] + _output_blocks(car),
                                inplist=["w_in", "w_anti"], outlist=keys,
                                inputs=["w_in", "w_anti"], outputs=keys,
                                name=safe_name(f"ride_{car.name}_{speed:g}"),
                                check_unused=False)


def ride_plant(car: Car, sys=None, band_hz=(0.0, 20.0)) -> control.StateSpace:
    """The car's LTI model and the ISO 2631-1 weightings, driven by the road::

        xi_<c> [m], xidot_<c> [m/s] --> [car] --> [Wk, We, body points] --> RMS keys

    Inputs ``xi_<c>`` then ``xidot_<c>`` in corner order; outputs
    :func:`hisride.car.ride.car_rms_keys` (SI units).  ``sys`` is the car's
    LTI (default :func:`hisride.car.lti.car_lti` sized for the band).
    """
    check_car(car)
    lo, hi = check_band(band_hz)
    vehicle = car_lti(car, band_hz=(lo, hi)) if sys is None else sys
    names = car.corner_names
    inputs = [f"xi_{c}" for c in names] + [f"xidot_{c}" for c in names]
    keys = list(car_rms_keys(car))
    return control.interconnect([vehicle] + _output_blocks(car), inplist=inputs,
                                outlist=keys, inputs=inputs, outputs=keys,
                                name=safe_name(f"plant_{car.name}"), check_unused=False)


class ModalPlant:
    """A stable plant in modal form, H(s) = R (s I - Lambda)^-1 L + D (:func:`modal_plant`).

    Attributes
    ----------
    poles : ndarray (n,) complex
        Eigenvalues of A [rad/s].
    left : ndarray (n, n_in) complex
        V^-1 B.
    right : ndarray (n_out, n) complex
        C V.
    d : ndarray (n_out, n_in)
        D.
    inputs, outputs : list of str
        The system's signal names.
    system : control.StateSpace
        The plant itself.
    cond : float
        Condition number (1-norm) of the eigenvector matrix V.
    """

    def __init__(self, system: control.StateSpace, eig=None):
        a, b, c, d = (np.asarray(m, dtype=float) for m in
                      (system.A, system.B, system.C, system.D))
        # ``eig``: (eigenvalues, eigenvectors) of A when the caller has them
        lam, vec = np.linalg.eig(a) if eig is None else eig
        if lam.size and np.max(lam.real) >= 0:
            raise ModelError(f"the plant is not asymptotically stable (max Re(pole) = "
                             f"{np.max(lam.real):.3g} 1/s): its H2 norm is infinite")
        self.system = system
        self.poles = lam
        if lam.size:
            vinv, cond = eigenbasis_inverse(vec)   # inf for a defective A
            self.cond = float(cond)
            self.left = vinv @ b
        else:
            self.cond, self.left = 1.0, np.zeros((0, b.shape[1]))
        self.right = c @ vec
        self.d = d
        self.inputs = list(system.input_labels)
        self.outputs = list(system.output_labels)

    def at(self, s) -> np.ndarray:
        """H(s) = R diag(1 / (s - lambda)) L + D, shape (len(s), n_out, n_in)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        res = 1.0 / (s[:, None] - self.poles[None, :])               # (n_s, n)
        return np.einsum("oi,si,ij->soj", self.right, res, self.left, optimize=True) + self.d


def modal_plant(car: Car, sys=None, band_hz=(0.0, 20.0)) -> ModalPlant:
    """:func:`ride_plant` in modal form, once per car for every speed."""
    return ModalPlant(ride_plant(car, sys, band_hz))


def _axle_residues(car: Car, plant: ModalPlant, road, speed: float, band_hz):
    """:func:`road_residues` of a car: every corner on its wheel path, axle g
    delayed by (x_front - x_g) / V."""
    track, side, axles = _layout(car)
    x_front = axles[0][0]
    inputs = [(f"xi_{c}", f"xidot_{c}", side[c], (x_front - x) / speed)
              for x, names in axles for c in names]
    return road_residues(plant, road, track, speed, inputs, fit_band_for(speed, band_hz))


def road_residues(plant: ModalPlant, road, track: float, speed: float, inputs, fit: dict,
                  pole_scale: float = 1.0):
    """Poles and residues of the plant behind the two-track road.

    Parameters
    ----------
    plant : ModalPlant
    road : Road
    track : float
        Lateral distance of the two wheel paths [m].
    speed : float
        [m/s]
    inputs : list of (str, str, float, float)
        Per wheel: the plant's height and rate inputs, +1 (left path) or -1
        (right path), and its delay [s].
    fit : dict
        The road filters' fit (:func:`hisride.road.road_filters` keywords,
        e.g. :func:`hisride.road.fit_band_for`).
    pole_scale : float
        Multiplies the road filters' poles (1: the fit itself); a plant that
        shares a pole with the road (ModelError here) is evaluated as the
        limit of two scalings either side of 1.

    Returns
    -------
    poles : ndarray (n,)
        The plant's poles, then the road filters'.
    residues : ndarray (n_delays, n, n_out, 2)
        Of G_g = H_g F from (w_in, w_anti) to the outputs, one per distinct delay.
    delays : ndarray (n_delays,)
    """
    f_in, f_anti = (dataclasses.replace(f, poles=f.poles * pole_scale) if pole_scale != 1
                    else f for f in road_filters(road, float(track), **fit))
    parts = [f for f in (f_in, f_anti) if f.gain != 0]
    road_poles = [f.pole_residues(speed) for f in parts]
    lam_p = plant.poles
    lam = np.concatenate([lam_p] + [p for p, _ in road_poles])
    s_road = np.concatenate([p for p, _ in road_poles])
    # G = H F has a double pole where a road pole meets a plant pole; repeated
    # poles within the (diagonalisable) plant, or shared by the two road
    # filters (different inputs), are harmless
    if lam_p.size and s_road.size:
        gap = np.abs(s_road[:, None] - lam_p[None, :]) / np.abs(s_road)[:, None]
        if np.min(gap) < 1e-8:
            raise ModelError("a road pole coincides with a plant pole: no simple-pole "
                             "expansion (use route='pade')")
    idx = {name: i for i, name in enumerate(plant.inputs)}
    # F at the plant poles, (n_p, 2): the in-phase and the anti-phase filter
    f_at = np.zeros((lam_p.size, 2), dtype=complex)
    f_at[:, 0] = f_in.response(lam_p, speed)
    if f_anti.gain != 0:
        f_at[:, 1] = f_anti.response(lam_p, speed)
    h_road = plant.at(s_road)                                  # (n_r, n_out, n_in)
    delays = np.array(sorted({d for *_, d in inputs}))
    res = np.zeros((delays.size, lam.size, len(plant.outputs), 2), dtype=complex)
    for xi, rate, sign, delay in inputs:
        g = int(np.searchsorted(delays, delay))
        mix = np.array([1.0, sign])                            # xi_c = xi_s +- xi_a
        i_xi, i_rate = idx[xi], idx[rate]
        # plant poles: (C v_p)(u_p^T (b_xi + lambda_p b_rate)) F(lambda_p)
        drive = plant.left[:, i_xi] + lam_p * plant.left[:, i_rate]
        res[g, :lam_p.size] += plant.right.T[:, :, None] * \
            (drive[:, None] * f_at * mix)[:, None, :]
        # road poles: E_c(s_k) res_k, E_c = H_xi + s H_rate
        e_c = h_road[:, :, i_xi] + s_road[:, None] * h_road[:, :, i_rate]
        start = 0
        for j, (_, r) in enumerate(road_poles):
            stop = start + r.size
            col = 0 if parts[j] is f_in else 1
            res[g, lam_p.size + start:lam_p.size + stop, :, col] += \
                e_c[start:stop] * (r * mix[col])[:, None]
            start = stop
    return lam, res, delays


def _rms_modal(car: Car, plant: ModalPlant, road, speed: float, band_hz) -> dict:
    lo, hi = band_hz
    lam, res, delays = _axle_residues(car, plant, road, speed, (lo, hi))
    var = band_variance(lam, res, delays, (2 * math.pi * lo, 2 * math.pi * hi))
    if np.any(var < -1e-9 * np.abs(var).max()) or not np.all(np.isfinite(var)):
        raise ModelError(f"the modal band variance of {car.name!r} at {speed:g} m/s is not "
                         "non-negative and finite (ill-conditioned modes)")
    return {k: float(math.sqrt(max(v, 0.0))) for k, v in zip(plant.outputs, var)}


def _check_route(route):
    if route not in ROUTES:
        raise ParameterError("route", route, f"must be one of {', '.join(ROUTES)}")
    return route


def car_rms_h2(car: Car, road, speed: float, band_hz=(0.0, 20.0), sys=None,
               tol: float = 1e-4, route: str = "auto", plant: ModalPlant | None = None) -> dict:
    """RMS {key: value} of :func:`hisride.car.ride.car_rms_keys` over the band by
    band-limited H2 with the exact axle delay (module docstring).

    Parameters
    ----------
    car : Car
        Corners on two wheel paths (any number of axles for the modal route;
        a four-corner rectangle for the Pade route).
    road : Road
    speed : float
        [m/s]
    band_hz : (float, float)
        Finite band [Hz].
    sys : control.StateSpace, optional
        The car's LTI (default :func:`hisride.car.lti.car_lti` sized for the band).
    tol : float
        Phase accuracy [rad] of the Pade route's delay at the band edge.
    route : {"auto", "modal", "pade"}
    plant : ModalPlant, optional
        :func:`modal_plant` of the car, to reuse across speeds.

    Measured against :func:`hisride.car.ride.car_rms_quadrature` on the three
    full-car presets at 5, 10, 20, 30 and 40 m/s: within 0.11 % on every output
    by either route (tests/test_car_ride.py; the road fit's error).  The modal
    route takes milliseconds per speed, the Pade route seconds.
    """
    check_car(car)
    check_road(road)
    speed = check_speed(speed)
    band = check_band(band_hz, finite="for the H2 route with the axle delay")
    route = _check_route(route)
    if route != "pade":
        if plant is None:
            plant = modal_plant(car, sys, band)
        if plant.cond <= MODAL_COND_LIMIT:
            try:
                return _rms_modal(car, plant, road, speed, band)
            except ModelError:
                if route == "modal":
                    raise
        elif route == "modal":
            raise ModelError(f"the plant of {car.name!r} has ill-conditioned eigenvectors "
                             f"(cond {plant.cond:.3g} > {MODAL_COND_LIMIT:g}); use "
                             "route='pade'")
    import warnings
    system = car_ride_system(car, road, speed, sys, band, tol)
    with warnings.catch_warnings():
        # scipy's logm reports its own estimate of ~1e-11: far below what matters here
        warnings.filterwarnings("ignore", message="logm result may be inaccurate")
        return rms_h2(system, band)


def car_rms_h2_table(cars: dict, road, speeds, band_hz=(0.0, 20.0), systems: dict | None = None,
                     route: str = "auto") -> dict:
    """{car name: {f"{speed:g}": RMS dict}} by :func:`car_rms_h2`, each car's
    plant built (``systems`` {name: LTI} reused) and put in modal form once."""
    from ..ride import check_speeds
    speeds = check_speeds(speeds)
    band = check_band(band_hz, finite="for the H2 route with the axle delay")
    route = _check_route(route)
    out = {}
    for name, car in cars.items():
        sys = (systems or {}).get(name)
        plant = modal_plant(car, sys, band) if route != "pade" else None
        out[name] = {f"{v:g}": car_rms_h2(car, road, v, band, sys, route=route, plant=plant)
                     for v in speeds}
    return out
