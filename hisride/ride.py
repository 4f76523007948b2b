"""Ride under a random road: response PSDs and RMS by two independent methods.

* **Quadrature** (exact model): the one-sided response PSDs of eq. (2),
  S_R = H^* S_xi H^T, integrated over the band by vectorised adaptive
  Gauss-Kronrod (7/15) quadrature to a relative error of 1e-5.
* **H2** (LTI model): road shaping filters (:func:`hisride.road.road_block`),
  the vehicle's LTI model and the ISO 2631-1 weightings assembled with
  ``control.interconnect`` and driven by two unit-intensity white noises;
  the mean squares are the diagonal of C P C^T with P the controllability
  Gramian from one Lyapunov solve, restricted to the band by Gawronski's
  frequency-limited Gramian.

Both give the RMS of the same band-limited signals; the H2 result inherits the
shaping filters' fit error (hundredths of a dB) and the LTI model's (< 1 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy import linalg

from .errors import ModelError, ParameterError
from .iso2631 import weighting_abs, weighting_block
from .params import Vehicle, safe_name
from .road import Road, check_speed, fit_band_for, road_block, spectral_matrix
from .statespace import ROAD_INPUTS, vehicle_blocks
from .vehicle import OUTPUTS, check_band, check_freqs_hz, check_vehicle, output_frf

__all__ = ["RMS_KEYS", "check_road", "check_speeds", "finite_rms", "response_psd", "rms_quadrature", "ride_system", "weighted_vehicle", "weighted_blocks", "WEIGHTED",
           "rms_h2", "band_gramian", "adaptive_quad", "adaptive_quad_psd", "RideRMS", "rms_table", "Simulation",
           "simulate"]

#: Signals whose RMS hisride reports (SI: m/s^2, rad/s^2, N, m).
RMS_KEYS = ("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "tyre_force_right",
            "deflection_left", "deflection_right", "bounce_acc", "roll_acc")
_WEIGHTED = {"bounce_acc_wk": ("bounce_acc", "Wk"), "roll_acc_we": ("roll_acc", "We")}


def check_road(road, name: str = "road") -> Road:
    """``road`` if it is a :class:`~hisride.road.Road`, else ParameterError."""
    if not isinstance(road, Road):
        raise ParameterError(name, road, "must be a hisride Road (hisride.Road(), "
                                         "hisride.Road.iso8608('C'), ...)")
    return road


def _check_method(method, allowed: tuple) -> str:
    if not isinstance(method, str) or method not in allowed:
        raise ParameterError("method", method, f"must be one of {', '.join(map(repr, allowed))}")
    return method


def check_speeds(speeds, name: str = "speeds") -> tuple:
    """A non-empty sequence of distinct speeds, each within the plausible range [m/s]."""
    if isinstance(speeds, (str, bytes)) or not hasattr(speeds, "__iter__"):
        raise ParameterError(name, speeds, "must be a sequence of speeds [m/s], e.g. [10, 30]")
    out = tuple(check_speed(s, name) for s in speeds)
    if not out:
        raise ParameterError(name, speeds, "must hold at least one speed [m/s]")
    if len(set(out)) != len(out):
        raise ParameterError(name, speeds, "must be distinct speeds [m/s]")
    return out


def finite_rms(values: dict, v: Vehicle, road: Road, speed: float) -> dict:
    """``values`` if every RMS is finite, else ModelError naming the inputs."""
    bad = [k for k, x in values.items() if not math.isfinite(x)]
    if bad:
        raise ModelError(f"non-finite RMS of {', '.join(bad)} for vehicle {v.name!r} at "
                         f"{speed:g} m/s on the road c = {road.c:g}, w = {road.w:g}: an input "
                         "is outside the range the model can evaluate")
    return values


def response_psd(v: Vehicle, road: Road, speed: float, freqs_hz, method: str = "exact") -> dict:
    """One-sided response PSDs (eq. 2) of every signal in :data:`RMS_KEYS`.

    Parameters
    ----------
    v : Vehicle
    road : Road
    speed : float
        [m/s]
    freqs_hz : array_like
        Frequencies [Hz] (> 0 where the road PSD is finite).
    method : {"exact", "ss"}
        FRFs from the exact or the LTI model.

    Returns
    -------
    dict
        {name: ndarray (n,)} in unit^2/Hz: (m/s^2)^2/Hz, (rad/s^2)^2/Hz, N^2/Hz, m^2/Hz.
    """
    check_vehicle(v)
    check_road(road)
    check_speed(speed)
    f = check_freqs_hz(freqs_hz)
    h = output_frf(v, f, method=_check_method(method, ("exact", "ss")))   # (n, 6, 2)
    s_xi = spectral_matrix(road, f, speed, v.body.track_width)
    s_r = np.einsum("nij,njk,nik->ni", np.conj(h), s_xi, h).real
    out = {name: s_r[:, i] for i, name in enumerate(OUTPUTS)}
    for key, (src, wname) in _WEIGHTED.items():
        out[key] = out[src] * weighting_abs(wname, f) ** 2
    return {k: out[k] for k in RMS_KEYS}


# Gauss-Kronrod 7/15 on [-1, 1] (QUADPACK's qk15).
_XGK = np.array([0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
                 0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
                 0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
                 0.207784955007898467600689403773245, 0.0])
_WGK = np.array([0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
                 0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
                 0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
                 0.204432940075298892414161999234649, 0.209482141084727828012999174891714])
_WG = np.array([0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
                0.381830050505118944950369775488975, 0.417959183673469387755102040816327])
_NODES = np.concatenate([-_XGK[:-1], _XGK[::-1]])
_W15 = np.concatenate([_WGK[:-1], _WGK[::-1]])
_W7 = np.zeros(15)
_W7[1:7:2] = _WG[:3]
_W7[7] = _WG[3]
_W7[9:15:2] = _WG[2::-1]


def adaptive_quad(func, a: float, b: float, rtol: float = 1e-5, breakpoints=(),
                  max_intervals: int = 4000, atol=None):
    """Vectorised adaptive Gauss-Kronrod (7/15) quadrature of a vector integrand.

    All nodes of all open intervals go to ``func`` in one call per sweep;
    intervals are bisected until the summed |K15 - G7| estimates are at most
    ``rtol`` times |integral| for every component.

    Parameters
    ----------
    func : callable
        func(x) for x of shape (n,) returns an array (n, m).
    a, b : float
        Finite limits.
    rtol : float
        Relative tolerance per component.
    breakpoints : sequence of float
        Points inside (a, b) where the integrand has features (resonances).
    atol : array_like (m,), optional
        Absolute tolerance per component (default 0): a component whose
        integral is zero up to rounding (an output cancelled by symmetry) is
        converged once its error is below this.

    Returns
    -------
    value, error : ndarray (m,)
    """
    edges = np.unique(np.concatenate([[a, b], [p for p in breakpoints if a < p < b]]))
    lo, hi = edges[:-1], edges[1:]
    done_val, done_err = 0.0, 0.0
    for _ in range(60):
        mid, half = (lo + hi) / 2, (hi - lo) / 2
        x = (mid[:, None] + half[:, None] * _NODES[None, :]).ravel()
        fx = np.asarray(func(x)).reshape(lo.size, 15, -1)
        k15 = half[:, None] * np.einsum("j,ijm->im", _W15, fx)
        g7 = half[:, None] * np.einsum("j,ijm->im", _W7, fx)
        err = np.abs(k15 - g7)
        total = done_val + k15.sum(axis=0)
        total_err = done_err + err.sum(axis=0)
        scale = np.maximum(np.abs(total), np.finfo(float).tiny)
        if atol is not None:
            scale = np.maximum(scale, np.asarray(atol, dtype=float) / rtol)
        if np.all(total_err <= rtol * scale):
            return total, total_err
        # keep intervals whose error is well inside their share of the budget
        share = rtol * scale / (lo.size + 1)
        bad = np.any(err > 0.5 * share, axis=1)
        done_val = done_val + k15[~bad].sum(axis=0)
        done_err = done_err + err[~bad].sum(axis=0)
        if lo.size + bad.sum() > max_intervals:
            break
        m = mid[bad]
        lo, hi = np.concatenate([lo[bad], m]), np.concatenate([m, hi[bad]])
        if lo.size == 0:
            return total, total_err
    raise ModelError(f"adaptive quadrature did not reach rtol = {rtol:g} "
                     f"(estimated relative error {np.max(total_err / scale):.2e})")


def adaptive_quad_psd(func, lo: float, hi: float, rtol: float = 1e-5, breakpoints=(),
                      atol=None, features=()):
    """:func:`adaptive_quad` of one-sided PSDs over [lo, hi] Hz, any of which may
    grow like f^-1/2 towards 0 Hz.

    A response that follows the road's velocity at low frequency (an actuator
    force proportional to body velocity, the warp of a car on independent
    tracks) has a PSD ~ f^2 f^-2.5 = f^-1/2 near 0 Hz: integrable, but plain
    bisection refines towards 0 for twenty levels.  From ``lo = 0`` the first
    panel [0, f_s] (f_s the first breakpoint, else ``hi``) is integrated in
    f = f_s t^2, df = 2 f_s t dt, where the integrand is smooth; the rest as
    :func:`adaptive_quad`.  Each part meets ``rtol`` on its own integral.

    Parameters
    ----------
    func, lo, hi, rtol, breakpoints, atol
        As :func:`adaptive_quad` (frequencies in Hz).
    features : sequence of float, optional
        Frequencies [Hz] of features (e.g. the system's slow poles): panel
        edges too, at t = sqrt(f / f_s) inside the first panel, where a pole
        of 0.002 Hz would otherwise lie between the first nodes; they do not
        set f_s.

    Returns
    -------
    value, error : ndarray (m,)
    """
    cuts = [p for p in features if lo < p < hi]
    if lo > 0:
        return adaptive_quad(func, lo, hi, rtol=rtol, breakpoints=list(breakpoints) + cuts,
                             atol=atol)
    f_s = min([p for p in breakpoints if lo < p < hi] + [hi])
    head, head_err = adaptive_quad(lambda t: func(f_s * t * t) * (2 * f_s * t)[:, None],
                                   0.0, 1.0, rtol=rtol, atol=atol,
                                   breakpoints=[math.sqrt(p / f_s) for p in cuts if p < f_s])
    if f_s >= hi:
        return head, head_err
    tail, tail_err = adaptive_quad(func, f_s, hi, rtol=rtol,
                                   breakpoints=list(breakpoints) + cuts, atol=atol)
    return head + tail, head_err + tail_err


def rms_quadrature(v: Vehicle, road: Road, speed: float, band_hz=(0.0, 20.0),
                   rtol: float = 1e-5, method: str = "exact", resonances=None) -> dict:
    """RMS of every signal in :data:`RMS_KEYS` by quadrature of the response PSDs.

    Parameters
    ----------
    v : Vehicle
    road : Road
    speed : float
        [m/s]
    band_hz : (float, float)
        Integration band [Hz], finite (default the paper's 0-20 Hz).
    rtol : float
        Relative tolerance on each mean square (1e-5: the RMS to 5e-6).
    method : {"exact", "ss"}
        FRFs from the exact (default) or the LTI model.
    resonances : sequence of float, optional
        Frequencies [Hz] to use as breakpoints (e.g. the modal frequencies).

    Returns
    -------
    dict
        {name: RMS} in m/s^2, rad/s^2, N, m.
    """
    check_vehicle(v)
    check_road(road)
    lo, hi = check_band(band_hz, finite="for quadrature (the full-band RMS needs the H2 "
                                        "method)")
    speed = check_speed(speed)
    _check_method(method, ("exact", "ss"))
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-12 <= rtol <= 0.1:
        raise ParameterError("rtol", rtol, "must be a number in [1e-12, 0.1]")

    def integrand(f):
        psd = response_psd(v, road, speed, f, method=method)
        return np.column_stack([psd[k] for k in RMS_KEYS])

    bps = [f for f in (resonances or []) if math.isfinite(f)] + list(np.linspace(lo, hi, 9)[1:-1])
    with np.errstate(all="ignore"):   # a non-finite result is reported just below
        ms, _ = adaptive_quad(integrand, lo, hi, rtol=rtol, breakpoints=bps)
    return finite_rms({k: float(math.sqrt(max(m, 0.0))) if math.isfinite(m) else math.nan
                       for k, m in zip(RMS_KEYS, ms)}, v, road, speed)


def ride_system(v: Vehicle, road: Road, speed: float, sys=None, band_hz=(0.0, 20.0),
                **road_fit) -> control.StateSpace:
    """Road filters, vehicle LTI and ISO 2631-1 weightings in one LTI system.

    ::

        w_in, w_anti --> [road] --xi, xidot--> [vehicle] --bounce_acc--> [Wk] --> bounce_acc_wk
                                                          --roll_acc----> [We] --> roll_acc_we
                                                          --> tyre forces, deflections, accelerations

    Parameters
    ----------
    v : Vehicle
    road : Road
    speed : float
        [m/s]
    sys : control.StateSpace, optional
        The vehicle's :func:`hisride.lti` model (built if omitted).
    band_hz : (float, float)
        The band the system will be evaluated over [Hz]: the road filters are
        refitted over a wider spatial band when the default one does not cover
        it at this speed (:func:`hisride.road.fit_band_for`).
    **road_fit
        Passed to :func:`hisride.road.road_filters` (overrides the choice above).

    Returns
    -------
    control.StateSpace
        Inputs ``w_in``, ``w_anti`` (unit-intensity white noise), outputs
        :data:`RMS_KEYS`.
    """
    check_vehicle(v)
    check_road(road)
    speed = check_speed(speed)
    fit = road_fit or fit_band_for(speed, check_band(band_hz))
    # one flat interconnect (no nesting): it is the expensive step of a design sweep
    band = check_band(band_hz)
    blocks = [road_block(road, v.body.track_width, speed, **fit),
              *weighted_blocks(v, sys, band if math.isfinite(band[1]) else (0.0, 20.0))]
    return control.interconnect(blocks, inplist=["w_in", "w_anti"], outlist=list(RMS_KEYS),
                                inputs=["w_in", "w_anti"], outputs=list(RMS_KEYS),
                                name=safe_name(f"ride_{v.name}_{speed:g}"), check_unused=False)


def weighted_blocks(v: Vehicle, sys=None, band_hz=(0.0, 20.0)) -> list:
    """The vehicle's blocks (``sys``, else :func:`hisride.statespace.vehicle_blocks`
    sized for ``band_hz``) and the ISO 2631-1 weighting blocks on its
    accelerations (bounce_acc -> Wk -> bounce_acc_wk, roll_acc -> We ->
    roll_acc_we), for ``control.interconnect``."""
    vehicle = vehicle_blocks(v, band_hz=band_hz) if sys is None else [sys]
    return vehicle + [weighting_block("Wk", "bounce_acc", "bounce_acc_wk"),
                      weighting_block("We", "roll_acc", "roll_acc_we")]


WEIGHTED = ("bounce_acc_wk", "roll_acc_we")


def weighted_vehicle(v: Vehicle, sys=None, inputs=None, outputs=None) -> control.StateSpace:
    """The vehicle's LTI model with the ISO 2631-1 weightings on its accelerations.

    ::

        inputs --> [vehicle] --bounce_acc--> [Wk] --> bounce_acc_wk
                             --roll_acc----> [We] --> roll_acc_we
                             --> its other outputs

    Parameters
    ----------
    v : Vehicle
    sys : control.StateSpace, optional
        The vehicle's LTI model (default ``hisride.lti(v)``), e.g. one with
        actuators.
    inputs : sequence of str, optional
        Of ``sys``'s inputs (default :data:`hisride.statespace.ROAD_INPUTS`).
    outputs : sequence of str, optional
        Of ``sys``'s outputs and :data:`WEIGHTED` (default :data:`RMS_KEYS`).

    Returns
    -------
    control.StateSpace
        A plain state-space system, the interconnection flattened: joined into
        a loop by ``control.interconnect`` (which evaluates a nested
        interconnection block by block) it costs a third as much.
    """
    inputs = tuple(ROAD_INPUTS) if inputs is None else tuple(inputs)
    outputs = tuple(RMS_KEYS) if outputs is None else tuple(outputs)
    # the join once per car, model and signals; the model by its values and
    # labels, so a system changed in place is a new one
    key = (v, None if sys is None else (
        tuple(np.asarray(m, dtype=float).tobytes() for m in (sys.A, sys.B, sys.C, sys.D))
        + (tuple(sys.input_labels), tuple(sys.output_labels), tuple(sys.state_labels),
           sys.name)), inputs, outputs)
    joined = _WEIGHTED_JOINS.pop(key, None)
    if joined is None:
        # a fresh copy of the model into the join: a StateSpace evaluates its
        # dynamics with the matrices it was built with, not ones changed since
        model = None if sys is None else control.ss(sys)
        joined = control.ss(control.interconnect(
            weighted_blocks(v, model), inplist=list(inputs), outlist=list(outputs),
            inputs=list(inputs), outputs=list(outputs), name=safe_name(f"weighted_{v.name}"),
            check_unused=False))
    _WEIGHTED_JOINS[key] = joined                    # the most recent last
    while len(_WEIGHTED_JOINS) > _WEIGHTED_KEEP:
        _WEIGHTED_JOINS.pop(next(iter(_WEIGHTED_JOINS)))
    return control.ss(joined)                        # a copy: the caller may change it


#: Joins :func:`weighted_vehicle` keeps (least recently used dropped first).
_WEIGHTED_KEEP = 16
_WEIGHTED_JOINS: dict = {}


@dataclass(frozen=True)
class Simulation:
    """A time-domain ride simulation.

    Attributes
    ----------
    t : ndarray
        Time [s] (one period of the periodic road record, in steady state).
    xi : ndarray (2, n)
        Road heights under the left and right tyres [m].
    outputs : dict
        {signal: ndarray (n,)} for :data:`RMS_KEYS`, SI units.
    fs : float
        Sampling rate [Hz].
    """

    t: np.ndarray
    xi: np.ndarray
    outputs: dict
    fs: float

    def rms(self) -> dict:
        """RMS of each output over the record."""
        return {k: float(np.sqrt(np.mean(y ** 2))) for k, y in self.outputs.items()}

    def welch(self, nperseg: int = 4096) -> tuple[np.ndarray, dict]:
        """One-sided Welch PSD estimates (Hann window, 50 % overlap)."""
        from scipy import signal
        out = {}
        f = None
        for k, y in self.outputs.items():
            f, p = signal.welch(y, fs=self.fs, nperseg=min(nperseg, y.size))
            out[k] = p
        return f, out


def simulate(v: Vehicle, road: Road, speed: float, duration: float, fs: float,
             rng: np.random.Generator, f_max: float | None = 20.0, sys=None) -> Simulation:
    """Simulate the LTI vehicle on a random two-track road (``control.forced_response``).

    The road record (:func:`hisride.road.profiles`, periodic with period
    ``duration``) is played twice and the second period kept, so the result is
    the periodic steady state: no start-up transient.

    Parameters
    ----------
    v : Vehicle
    road : Road
    speed : float
        [m/s]
    duration : float
        Record length [s].
    fs : float
        Sampling rate [Hz].  forced_response holds the input linearly between
        samples, which lowers the amplitude of a line at f by about
        sinc^2(f / fs) and its power by sinc^4 (1.6 % at f = fs / 20): use
        fs >= 20 f_max.
    rng : numpy.random.Generator
    f_max : float
        Highest road frequency synthesised [Hz] (default 20, the paper's band).
    sys : control.StateSpace, optional
        The vehicle's LTI model.
    """
    from .road import profiles
    check_vehicle(v)
    check_road(road)
    speed = check_speed(speed)
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng", rng, "must be a numpy.random.Generator "
                                         "(numpy.random.default_rng(seed))")
    t, xi, xidot = profiles(road, v.body.track_width, speed, duration, fs, rng, f_max)
    system = weighted_vehicle(v, sys)
    u = np.vstack([xi, xidot])
    u2 = np.hstack([u, u])
    t2 = np.arange(u2.shape[1]) / fs
    resp = control.forced_response(system, t2, u2)
    y = np.asarray(resp.outputs)[:, t.size:]
    return Simulation(t, xi, {k: y[i] for i, k in enumerate(system.output_labels)}, fs)


_force_logm = False  # tests set it to exercise the matrix-logarithm path


def band_gramian(a: np.ndarray, b: np.ndarray, band_hz=(0.0, math.inf)) -> np.ndarray:
    """Controllability Gramian restricted to a band (Gawronski's frequency-limited Gramian).

    P(w) = (1/2 pi) int_{-w}^{w} (j v - A)^-1 B B^T (j v - A)^-H dv
         = S(w) P + P S(w)^H,   S(w) = (j / 2 pi) log[(A + j w)(A - j w)^-1],

    with P the full Gramian (A P + P A^T + B B^T = 0); the band [w1, w2]
    gives P(w2) - P(w1).  S is evaluated on the eigenvalues of A (principal
    logarithm, valid for Hurwitz A), or by ``scipy.linalg.logm`` when the
    eigenvectors are ill conditioned (cond > 1e10).

    Parameters
    ----------
    a, b : ndarray
        State and input matrices (A Hurwitz).
    band_hz : (float, float)
        Band [Hz]; ``(0, inf)`` gives the ordinary Gramian.

    Raises
    ------
    ModelError
        If A is not Hurwitz (the H2 norm would be infinite).
    """
    lo, hi = check_band(band_hz)
    a, b = np.asarray(a), np.asarray(b)
    with np.errstate(over="ignore"):   # an overflow is what this checks for
        bbt_finite = np.all(np.isfinite(b @ b.T))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and bbt_finite):
        raise ModelError("the system matrices are not finite (or B B^T overflows): "
                         "no Gramian")
    lam, vec = np.linalg.eig(a)
    if np.max(lam.real) >= 0:
        raise ModelError(f"system is not asymptotically stable (max Re(pole) = "
                         f"{np.max(lam.real):.3g} 1/s): its H2 norm is infinite")
    p = linalg.solve_continuous_lyapunov(a, -b @ b.T)
    p = 0.5 * (p + p.T)
    if lo == 0 and math.isinf(hi):
        return p
    eigen = np.linalg.cond(vec) < 1e10 and not _force_logm
    vinv = np.linalg.inv(vec) if eigen else None
    eye = np.eye(a.shape[0])

    def s_of(w_hz):
        if w_hz == 0:
            return np.zeros_like(vec)
        if math.isinf(w_hz):
            return 0.5 * eye
        w = 2 * math.pi * w_hz
        if eigen:
            d = (1j / (2 * math.pi)) * np.log((lam + 1j * w) / (lam - 1j * w))
            return (vec * d) @ vinv
        # nearly defective A: the matrix logarithm itself
        ratio = np.linalg.solve((a - 1j * w * eye).T, (a + 1j * w * eye).T).T
        return (1j / (2 * math.pi)) * linalg.logm(ratio)

    s = s_of(hi) - s_of(lo)
    pb = s @ p + p @ s.conj().T
    return 0.5 * (pb + pb.conj().T).real


def rms_h2(system: control.StateSpace, band_hz=(0.0, 20.0)) -> dict:
    """RMS of every output of a white-noise-driven system, from one Gramian.

    Parameters
    ----------
    system : control.StateSpace
        Driven by unit-intensity white noise at every input (e.g.
        :func:`ride_system`); must be Hurwitz with D = 0.
    band_hz : (float, float)
        Band [Hz]; ``(0, inf)`` for the full H2 norm.

    Returns
    -------
    dict
        {output name: RMS}: sqrt of diag(C P_band C^T).

    Raises
    ------
    ModelError
        If the system is unstable or has feedthrough (infinite variance).
    """
    if not isinstance(system, control.StateSpace):
        raise ParameterError("system", system, "must be a control.StateSpace "
                                               "(e.g. from hisride.ride_system)")
    a, b, c, d = (np.asarray(m) for m in (system.A, system.B, system.C, system.D))
    if np.any(d != 0):
        bad = [system.output_labels[i] for i in np.where(np.any(d != 0, axis=1))[0]]
        raise ModelError(f"outputs {bad} have feedthrough from white noise: infinite variance")
    p = band_gramian(a, b, band_hz)
    ms = np.einsum("ij,jk,ik->i", c, p, c)
    if np.any(ms < -1e-9 * np.max(np.abs(ms))) or not np.all(np.isfinite(ms)):
        raise ModelError("the band-limited Gramian is not positive semi-definite")
    return {name: float(math.sqrt(max(m, 0.0))) for name, m in zip(system.output_labels, ms)}


@dataclass(frozen=True)
class RideRMS:
    """RMS table of a study: ``values[vehicle][speed][signal]``.

    Attributes
    ----------
    method : str
        ``"quadrature"`` or ``"h2"``.
    band_hz : tuple of float
    road : Road
    speeds : tuple of float
        [m/s]
    values : dict
        {vehicle name: {speed: {signal: RMS}}} in SI units.
    """

    method: str
    band_hz: tuple
    road: Road
    speeds: tuple
    values: dict

    def plot(self, keys=("bounce_acc_wk", "roll_acc_we", "tyre_force_left", "deflection_left")):
        """Bar chart of the RMS values relative to the HIS car; returns (fig, axes)."""
        from .plots import plot_rms_bars
        return plot_rms_bars(self.values, self.speeds, keys)

    def as_dict(self) -> dict:
        """The JSON form of ``hisride rms --json`` (speed keys as f"{v:g}";
        an unbounded band is written with ``null`` as its upper edge)."""
        band = [b if math.isfinite(b) else None for b in self.band_hz]
        return {"band_hz": band, "method": self.method,
                "road": self.road.as_dict(),
                "vehicles": {name: {f"{s:g}": dict(per[s]) for s in self.speeds}
                             for name, per in self.values.items()}}


def rms_table(vehicles: dict, road: Road, speeds, band_hz=(0.0, 20.0),
              method: str = "quadrature", systems: dict | None = None,
              resonances: dict | None = None) -> RideRMS:
    """RMS of :data:`RMS_KEYS` for several vehicles and speeds.

    Parameters
    ----------
    vehicles : dict
        {name: Vehicle}.
    road : Road
    speeds : sequence of float
        [m/s]
    band_hz : (float, float)
    method : {"quadrature", "h2"}
    systems : dict, optional
        {name: LTI model} to reuse (H2 only).
    resonances : dict, optional
        {name: [f_hz, ..]} quadrature breakpoints.
    """
    if not isinstance(vehicles, dict) or not vehicles:
        raise ParameterError("vehicles", vehicles, "must be a non-empty dict {name: Vehicle}")
    for name, veh in vehicles.items():
        check_vehicle(veh, f"vehicles[{name!r}]")
    check_road(road)
    band = check_band(band_hz)
    speeds = check_speeds(speeds)
    _check_method(method, ("quadrature", "h2"))
    values = {}
    for name, veh in vehicles.items():
        per = {}
        for s in speeds:
            if method == "quadrature":
                per[s] = rms_quadrature(veh, road, s, band,
                                        resonances=(resonances or {}).get(name))
            else:
                sys = (systems or {}).get(name)
                per[s] = finite_rms(rms_h2(ride_system(veh, road, s, sys=sys, band_hz=band),
                                           band), veh, road, s)
        values[name] = per
    return RideRMS(method, band, road, speeds, values)
