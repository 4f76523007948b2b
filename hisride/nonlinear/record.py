"""Ride records: a car driven over a seeded random road (and an event) in the
time domain, by the nonlinear model or its linear (or equivalent-linear)
counterpart, with the ride indices of the linear tables.

:func:`ride_record` is what ``hisride simulate`` runs.  The road is the
periodic two-track record of :func:`hisride.road.profiles` (content up to
``band_hz[1]``); ``warmup`` seconds of its end are played first and dropped,
so the record starts in the random steady state instead of at rest (by
default 7 time constants of the slowest mode of the linearised car: e^-7,
1e-3, of the start-up transient is left).  RMS
values are those of :data:`hisride.ride.RMS_KEYS` over ``band_hz``, from the
record's FFT (Parseval; the ISO 2631-1 weightings by their magnitudes, as in
eq. (2) of the frequency-domain tables), so they compare one-to-one with
:func:`hisride.rms_quadrature`; peaks are of the unfiltered record.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ModelError, ParameterError
from ..iso2631 import weighting_abs
from ..params import Vehicle
from ..ride import RMS_KEYS, check_road
from ..road import Road, check_speed, profiles
from ..vehicle import check_band, check_vehicle
from .inputs import Bump, ProfileInput, RoadInput, Shifted, Sum
from .model import NonlinearModel, linearised

__all__ = ["RideRecord", "ride_record", "parse_event", "MODELS"]

#: The models :func:`ride_record` can drive.
MODELS = ("nonlinear", "linear", "equivalent-linear")
#: Output rows of a record (:data:`hisride.mechanics.MECH_OUTPUTS` names).
_KEPT = ("bounce_acc", "roll_acc", "tyre_force_left", "tyre_force_right",
         "deflection_left", "deflection_right")
_WEIGHTED = {"bounce_acc_wk": ("bounce_acc", "Wk"), "roll_acc_we": ("roll_acc", "We")}


@dataclass(frozen=True)
class RideRecord:
    """One simulated ride record.

    Attributes
    ----------
    model : str
        One of :data:`MODELS`.
    t : ndarray (n,)
        Time [s] from the start of the record (the warm-up dropped).
    xi : ndarray (2, n)
        Road heights under the left and right tyres [m] (event included).
    outputs : dict
        {name: ndarray (n,)}: bounce and roll acceleration [m/s^2, rad/s^2],
        dynamic tyre forces [N], suspension deflections (strut extensions) [m].
    pressures : dict
        {circuit name: ndarray (n,)} the highest absolute chamber pressure of
        the circuit's ports at each sample [Pa] (static + dynamic).
    pressures_min : dict
        {circuit name: ndarray (n,)} the lowest one [Pa] (below 0: the model's
        cavitation-free assumption is broken).
    fs : float
        Output rate [Hz].
    speed : float
        [m/s]
    band_hz : tuple
        Band of :meth:`rms` [Hz].
    elapsed_s : float
        Wall time of the integration [s] (warm-up included).
    simulated_s : float
        Simulated time [s] (warm-up included).
    """

    model: str
    t: np.ndarray
    xi: np.ndarray
    outputs: dict
    pressures: dict
    pressures_min: dict
    fs: float
    speed: float
    band_hz: tuple
    elapsed_s: float
    simulated_s: float
    info: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Length of the record [s]."""
        return self.t.size / self.fs

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall time (> 1: faster than real time)."""
        return self.simulated_s / max(self.elapsed_s, 1e-12)

    def psd(self) -> tuple:
        """(freqs_hz, {name: one-sided periodogram [unit^2/Hz]}) of every output
        and of the weighted accelerations (rectangular window: the record's
        own frequency grid, df = 1 / duration)."""
        n = self.t.size
        f = np.fft.rfftfreq(n, 1 / self.fs)
        out = {}
        for k, y in self.outputs.items():
            spec = np.abs(np.fft.rfft(y - y.mean())) ** 2 * 2 / (n * self.fs)
            spec[0] /= 2
            if n % 2 == 0:
                spec[-1] /= 2
            out[k] = spec
        for key, (src, w) in _WEIGHTED.items():
            out[key] = out[src] * weighting_abs(w, np.maximum(f, 1e-9)) ** 2
        return f, out

    def rms(self) -> dict:
        """RMS over :attr:`band_hz` of every :data:`hisride.ride.RMS_KEYS` signal
        (SI), by Parseval on the record's periodogram (mean removed)."""
        f, psd = self.psd()
        lo, hi = self.band_hz
        inside = (f > lo) & (f <= hi) if lo > 0 else (f > 0) & (f <= hi)
        df = self.fs / self.t.size
        return {k: float(math.sqrt(np.sum(psd[k][inside]) * df)) for k in RMS_KEYS}

    def peak(self) -> dict:
        """Peaks of the unfiltered record: ``pressure_<circuit>_max`` and
        ``_min`` [Pa absolute], ``<output>_max`` = max |output| (SI)."""
        out = {}
        for name, p in self.pressures.items():
            out[f"pressure_{name}_max"] = float(np.max(p))
            out[f"pressure_{name}_min"] = float(np.min(self.pressures_min[name]))
        for k, y in self.outputs.items():
            out[f"{k}_max"] = float(np.max(np.abs(y)))
        return out

    def as_dict(self) -> dict:
        """The JSON form of ``hisride simulate --json``."""
        return {"model": self.model, "duration_s": self.duration, "speed": self.speed,
                "band_hz": list(self.band_hz), "fs": self.fs, "rms": self.rms(),
                "peak": self.peak(), "realtime_factor": self.realtime_factor,
                "elapsed_s": self.elapsed_s, **({"info": self.info} if self.info else {})}

    def plot(self, other: "RideRecord | None" = None, span_s: float = 5.0):
        """Time traces (first ``span_s`` seconds) and response PSDs, with
        ``other`` (e.g. the linear record of the same road) overlaid; returns
        (fig, axes)."""
        from ..plots_nonlinear import plot_record
        return plot_record(self, other, span_s)


def parse_event(text: str, speed: float, start: float) -> Bump:
    """``KIND:HEIGHT[:LENGTH[:TRACKS]]`` -> :class:`Bump` met at ``start`` [s].

    KIND is ``bump`` or ``pothole`` (a pothole of depth HEIGHT); HEIGHT and
    LENGTH in m (LENGTH default 0.5); TRACKS ``both`` (default), ``left`` or
    ``right``.  E.g. ``bump:0.05``, ``pothole:0.03:0.4:left``.
    """
    parts = str(text).split(":")
    kinds = {"bump": 1.0, "pothole": -1.0}
    tracks = {"both": (1.0, 1.0), "left": (1.0, 0.0), "right": (0.0, 1.0)}
    allowed = ("must be KIND:HEIGHT[:LENGTH[:TRACKS]] with KIND bump or pothole, HEIGHT and "
               "LENGTH in m (> 0) and TRACKS both, left or right, e.g. bump:0.05")
    if not 2 <= len(parts) <= 4 or parts[0] not in kinds:
        raise ParameterError("event", text, allowed)
    try:
        height = float(parts[1])
        length = float(parts[2]) if len(parts) > 2 else 0.5
    except ValueError:
        raise ParameterError("event", text, allowed) from None
    which = parts[3] if len(parts) > 3 else "both"
    if which not in tracks or not (math.isfinite(height) and 0 < height <= 1.0) or \
            not (math.isfinite(length) and 0 < length <= 100.0):
        raise ParameterError("event", text, allowed + " (HEIGHT at most 1 m, LENGTH at most 100 m)")
    return Bump(kinds[parts[0]] * height, length, speed, start, tracks[which])


def _model_car(v: Vehicle, kind: str, road: Road, speed: float, band) -> tuple:
    if kind == "nonlinear":
        return v, {}
    if kind == "linear":
        return linearised(v), {}
    from .equivalent import equivalent_linear
    eq = equivalent_linear(v, road, speed, band)
    return linearised(eq.car), {"equivalent_linear": eq.as_dict()}


def ride_record(v: Vehicle, road: Road, speed: float, duration: float,
                rng: np.random.Generator, model: str = "nonlinear", fs: float = 1000.0,
                event: str | RoadInput | None = None, event_start: float = 0.5,
                warmup: float | None = None, band_hz=(0.0, 20.0), smooth: bool = False,
                progress: bool = False, chunk_s: float = 5.0,
                max_step: float | None = None) -> RideRecord:
    """Drive ``v`` over a seeded random road (and an optional event).

    Parameters
    ----------
    v : Vehicle
        A half-car with hydraulics (its nonlinear elements, if any, are used by
        ``model="nonlinear"``).
    road : Road
    speed : float
        [m/s]
    duration : float
        Record length [s] (after the warm-up).
    rng : numpy.random.Generator
        The only randomness (the road's coefficients).
    model : {"nonlinear", "linear", "equivalent-linear"}
        The nonlinear model; its linearisation at rest (:func:`linearised`);
        or the linear model with the orifices at their equivalent resistances
        for this road and speed (:func:`hisride.nonlinear.equivalent_linear`).
        The same road record for all three with the same ``rng`` seed.
    fs : float
        Output rate [Hz].
    event : str or RoadInput, optional
        A bump or pothole (:func:`parse_event`, e.g. ``"bump:0.05"``) met
        ``event_start`` seconds into the record, or any road input (times
        from the start of the record), added to the road.
    warmup : float, optional
        Seconds of road played (and dropped) before the record [s], >= 0
        (default: 7 / min |Re lambda| of the linearised car, at least 1 s).
    band_hz : (float, float)
        Road content and RMS band [Hz].
    smooth : bool
        No random road: the event alone.
    progress : bool
        A progress bar (tqdm) over the pieces of the integration.
    chunk_s : float
        Piece length of the integration [s] (the state carries over).
    max_step : float, optional
        Longest integration step [s] (:func:`hisride.nonlinear.simulate`;
        default 1 ms, whose error in the ride band is ~1e-4 but which shifts
        the lightly damped fluid resonances at 220-250 Hz by ~8 %: pass
        2.5e-4 when peaks of the accelerations, which hold that content,
        matter).

    Returns
    -------
    RideRecord
    """
    from .simulate import simulate
    v = check_vehicle(v)
    if v.hydraulics is None:
        raise ParameterError("v", v.name, "must be an HIS car (the time-domain model of a "
                             "conventional car is hisride.simulate)")
    check_road(road)
    speed = check_speed(speed)
    if model not in MODELS:
        raise ParameterError("model", model, f"must be one of {', '.join(MODELS)}")
    band = check_band(band_hz, finite="for the road record")
    for name, value, low in (("duration", duration, 0.0), ("fs", fs, 0.0),
                             ("chunk_s", chunk_s, 0.0)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value <= low:
            raise ParameterError(name, value, "must be a finite number > 0")
    if warmup is not None and (isinstance(warmup, bool) or not isinstance(warmup, (int, float))
                               or not math.isfinite(warmup) or warmup < 0):
        raise ParameterError("warmup", warmup, "must be a finite number >= 0 [s]")
    if fs < 20 * band[1]:
        raise ParameterError("fs", fs, f"must be at least 20 x the band's upper edge "
                             f"({20 * band[1]:g} Hz) so the record resolves it")
    car, info = _model_car(v, model, road, speed, band)
    nl = NonlinearModel(car, band_hz=band)
    if warmup is None:
        warmup = settling_time(nl)
    # the periodic road, its last `warmup` seconds first
    n = int(round(duration * fs))
    nw = int(round(warmup * fs))
    warmup = nw / fs                       # on the sample grid, as the pieces below
    t, xi, _ = profiles(road, v.body.track_width, speed, duration, fs, rng, band[1])
    if smooth:
        xi = np.zeros_like(xi)
    idx = (np.arange(-nw, n + 1)) % n
    t_all = np.arange(-nw, n + 1) / fs
    parts = [ProfileInput(t_all + warmup, xi[:, idx])]
    if event is not None:
        bump = parse_event(event, speed, event_start) if isinstance(event, str) else event
        if not isinstance(bump, RoadInput):
            raise ParameterError("event", event, "must be an event string or a RoadInput")
        parts.append(Shifted(bump, -warmup))
    road_in = parts[0] if len(parts) == 1 else Sum(*parts)
    total = (nw + n) / fs
    # pieces of whole samples, so that every piece's last sample is the next one's first
    step = max(1, int(round(chunk_s * fs)))
    cuts = np.unique(np.append(np.arange(0, nw + n, step), nw + n))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=total, unit="s", desc=f"simulate {model}", leave=False)
    xs, x0 = [], None
    start = time.perf_counter()
    for ka, kb in zip(cuts[:-1], cuts[1:]):
        piece = simulate(nl, Shifted(road_in, ka / fs), (kb - ka) / fs, fs=fs, x0=x0,
                         outputs=False, max_step=max_step)
        if piece.x.shape[1] != kb - ka + 1:     # pragma: no cover - a grid bookkeeping error
            raise AssertionError("a piece of the record has the wrong number of samples")
        xs.append(piece.x if not xs else piece.x[:, 1:])
        x0 = piece.x[:, -1]
        if bar is not None:
            bar.update((kb - ka) / fs)
    elapsed = time.perf_counter() - start
    if bar is not None:
        bar.close()
    x = np.hstack(xs)[:, nw:nw + n]
    t_rec = np.arange(n) / fs
    u = road_in.many(t_rec + warmup)
    y = nl.outputs(x, u)
    outputs = {k: y[nl.mech_outputs.index(k)] for k in _KEPT}
    pressures, lows = _circuit_pressures(nl, x, u)
    return RideRecord(model, t_rec, u[:2], outputs, pressures, lows, float(fs), speed, band,
                      elapsed, total, info)


def settling_time(nl: NonlinearModel, decades: float = 7.0) -> float:
    """``decades`` time constants [s] of the slowest mode of ``nl`` linearised at
    rest (at least 1 s): the default warm-up of :func:`ride_record`."""
    a = nl.jacobian(0.0, np.zeros(nl.nstates), np.zeros(4))
    slowest = float(np.min(-np.linalg.eigvals(a).real))
    if not slowest > 0:
        raise ModelError(f"{nl.vehicle.name}: the linearised model is not stable "
                         f"(slowest decay rate {slowest:.3g} 1/s)")
    return max(1.0, decades / slowest)


def _circuit_pressures(nl: NonlinearModel, x, u) -> tuple:
    hyd = nl.vehicle.hydraulics
    ports = nl.port_pressures(x, u)
    high, low = {}, {}
    for circuit in hyd.circuits:
        static = _static_pressure(circuit)
        p = np.vstack([ports[f"p_{port.side}_{port.chamber}"] for port in circuit.ports]) + static
        high[circuit.name], low[circuit.name] = p.max(axis=0), p.min(axis=0)
    return high, low


def _static_pressure(circuit) -> float:
    """The circuit's static pressure [Pa]: its accumulators' mean pressure (0
    for a circuit without one: the record is then the dynamic part)."""
    from ..params import Branch
    means = [e.accumulator.pressure for e in circuit.elements if isinstance(e, Branch)]
    return float(means[0]) if means else 0.0

