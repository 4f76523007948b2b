"""Road inputs for the nonlinear model: u(t) = [xi_l, xi_r, xidot_l, xidot_r];
lateral inputs a_y(t) for its lateral form (``NonlinearModel(v, lateral=True)``).

Every road input gives consistent heights and rates (xidot = d xi / dt
exactly), so the road's work on the tyres is the work of the heights the
tyres see, and lists its ``breakpoints`` (times where the rate jumps) for
the solver to stop at.  A :class:`LateralInput` gives the body's lateral
acceleration a_y [m/s^2] (ISO 8855: > 0 a left turn) and its breakpoints
(where it, or its rate, jumps); :func:`hisride.nonlinear.simulate` takes one
beside the road (``lateral=``) and samples it like the road, as the fifth
input row.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

__all__ = ["RoadInput", "SineInput", "ProfileInput", "Bump", "Shifted", "Sum", "random_road",
           "LateralInput", "LateralStep"]


def _finite(name, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value) or (positive and value <= 0):
        raise ParameterError(name, value, "must be a finite number" + (" > 0" if positive else ""))
    return float(value)


def _tracks(tracks):
    w = np.asarray(tracks, dtype=float)
    if w.shape != (2,) or not np.all(np.isfinite(w)):
        raise ParameterError("tracks", tracks, "must be two finite weights (left, right), "
                             "e.g. (1, 1) both wheels, (1, 0) the left one, (1, -1) anti-phase")
    return w


class RoadInput:
    """Base class: ``u(t)`` -> ndarray (4,) [m, m, m/s, m/s]."""

    breakpoints: tuple = ()

    def __call__(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __add__(self, other):
        return Sum(self, other)

    def many(self, t) -> np.ndarray:
        """u at each time of ``t``: shape (4, n)."""
        return np.column_stack([self(float(s)) for s in np.atleast_1d(t)])


class SineInput(RoadInput):
    """A sine dwell xi = amplitude * tracks * sin(2 pi f t + phase) [m]."""

    def __init__(self, amplitude: float, freq_hz: float, tracks=(1.0, 1.0), phase: float = 0.0):
        self.amplitude = _finite("amplitude", amplitude)
        self.freq_hz = _finite("freq_hz", freq_hz, positive=True)
        self.tracks = _tracks(tracks)
        self.phase = _finite("phase", phase)

    def __call__(self, t):
        w = 2 * math.pi * self.freq_hz
        arg = w * t + self.phase
        a = self.amplitude * self.tracks
        return np.concatenate([a * math.sin(arg), a * w * math.cos(arg)])

    def many(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2 * math.pi * self.freq_hz
        arg = w * t + self.phase
        a = self.amplitude * self.tracks[:, None]
        return np.vstack([a * np.sin(arg), a * w * np.cos(arg)])


class ProfileInput(RoadInput):
    """Sampled two-track heights xi (2, n) at times t (n,), as a cubic spline
    (rates its exact derivative); zero before t[0], held after t[-1]."""

    def __init__(self, t, xi):
        from scipy.interpolate import CubicSpline
        t = np.asarray(t, dtype=float)
        xi = np.asarray(xi, dtype=float)
        if t.ndim != 1 or t.size < 4 or xi.shape != (2, t.size) or \
                not np.all(np.isfinite(xi)) or not np.all(np.diff(t) > 0):
            raise ParameterError("profile", xi.shape, "must be heights (2, n), n >= 4, at "
                                 "increasing times (n,)")
        self.t = t
        self.spline = CubicSpline(t, xi, axis=1)
        self.rate = self.spline.derivative()

    def __call__(self, t):
        t = min(max(t, self.t[0]), self.t[-1])
        return np.concatenate([self.spline(t), self.rate(t)])

    def many(self, t):
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), self.t[0], self.t[-1])
        return np.vstack([self.spline(t), self.rate(t)])


class Bump(RoadInput):
    """A half-sine bump (``height`` > 0) or pothole (< 0) of ``length`` [m],
    met at ``speed`` [m/s] from time ``start`` [s] by the tracks weighted by
    ``tracks`` ((1, 1) both wheels, (1, 0) the left one)."""

    def __init__(self, height: float, length: float, speed: float, start: float = 0.0,
                 tracks=(1.0, 1.0)):
        self.height = _finite("height", height)
        self.length = _finite("length", length, positive=True)
        self.speed = _finite("speed", speed, positive=True)
        self.start = _finite("start", start)
        self.tracks = _tracks(tracks)
        self.end = self.start + self.length / self.speed
        self.breakpoints = (self.start, self.end)

    def __call__(self, t):
        return self.many(np.array([t]))[:, 0]

    def many(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = math.pi * self.speed / self.length
        arg = k * (t - self.start)
        on = (t > self.start) & (t < self.end)
        a = self.height * self.tracks[:, None]
        return np.vstack([a * np.where(on, np.sin(arg), 0.0),
                          a * k * np.where(on, np.cos(arg), 0.0)])


class Shifted(RoadInput):
    """``base`` seen from ``t0`` on: u(t) = base(t + t0) (a record in pieces)."""

    def __init__(self, base: RoadInput, t0: float):
        if not isinstance(base, RoadInput):
            raise ParameterError("base", base, "must be a RoadInput")
        self.base, self.t0 = base, _finite("t0", t0)
        self.breakpoints = tuple(b - self.t0 for b in base.breakpoints)

    def __call__(self, t):
        return self.base(t + self.t0)

    def many(self, t):
        return self.base.many(np.asarray(t, dtype=float) + self.t0)


class Sum(RoadInput):
    """The sum of road inputs."""

    def __init__(self, *parts):
        for p in parts:
            if not isinstance(p, RoadInput):
                raise ParameterError("input", p, "must be a RoadInput")
        self.parts = parts
        self.breakpoints = tuple(sorted({b for p in parts for b in p.breakpoints}))

    def __call__(self, t):
        return sum(p(t) for p in self.parts)

    def many(self, t):
        return sum(p.many(t) for p in self.parts)


def random_road(v, road, speed: float, duration: float, rng: np.random.Generator,
                fs: float = 1000.0, f_max: float | None = 20.0) -> ProfileInput:
    """The seeded two-track road of :func:`hisride.simulate` (:func:`hisride.road.profiles`:
    same ``rng`` draws), as a spline input over [0, duration]."""
    from ..road import profiles
    t, xi, _ = profiles(road, v.body.track_width, speed, duration, fs, rng, f_max)
    # close the period so the spline covers [0, duration]
    t = np.append(t, duration)
    xi = np.hstack([xi, xi[:, :1]])
    return ProfileInput(t, xi)


class LateralInput:
    """Base class of lateral inputs: ``a_y(t)`` -> float [m/s^2].

    ``left=True`` asks for the left limit at a breakpoint (the value just
    before a jump); elsewhere it changes nothing.
    """

    breakpoints: tuple = ()

    def __call__(self, t: float, left: bool = False) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def many(self, t) -> np.ndarray:
        """a_y at each time of ``t`` [m/s^2]: shape (n,)."""
        return np.array([self(float(s)) for s in np.atleast_1d(t)])


class LateralStep(LateralInput):
    """A step, or a ramp over ``rise`` seconds, of lateral acceleration.

    a_y(t) = 0 before ``start``, ``a_y`` from ``start + rise`` on, linear in
    between (``rise`` > 0); with ``rise`` = 0 a step, a_y from ``start`` on
    (right-continuous).

    Parameters
    ----------
    a_y : float
        Final lateral acceleration [m/s^2] (> 0 a left turn; 0.3 g =
        0.3 * :data:`hisride.car.loads.GRAVITY`).
    start : float
        Time the step or ramp begins [s].
    rise : float
        Ramp time [s], >= 0.

    Attributes
    ----------
    breakpoints : tuple of float
        ``(start,)`` for a step, ``(start, start + rise)`` for a ramp [s].
    """

    def __init__(self, a_y: float, start: float = 0.0, rise: float = 0.0):
        self.a_y = _finite("a_y", a_y)
        self.start = _finite("start", start)
        self.rise = _finite("rise", rise)
        if self.rise < 0:
            raise ParameterError("rise", rise, "must be >= 0 [s] (0: a step)")
        self.end = self.start + self.rise
        self.breakpoints = (self.start,) if self.rise == 0 else (self.start, self.end)

    def __call__(self, t, left=False):
        if self.rise == 0:
            on = t > self.start if left else t >= self.start
            return self.a_y if on else 0.0
        return self.a_y * min(max((t - self.start) / self.rise, 0.0), 1.0)

    def many(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.rise == 0:
            return np.where(t >= self.start, self.a_y, 0.0)
        return self.a_y * np.clip((t - self.start) / self.rise, 0.0, 1.0)


class _WithLateral(RoadInput):
    """A road input and a lateral one as the 5 inputs of a lateral model:
    u(t) = [xi_l, xi_r, xidot_l, xidot_r, a_y] (``road`` None: a flat road;
    ``lateral`` None: a_y = 0)."""

    def __init__(self, road, lateral):
        self.road, self.lateral = road, lateral
        self.breakpoints = tuple(sorted(set(() if road is None else road.breakpoints)
                                        | set(() if lateral is None else lateral.breakpoints)))

    def __call__(self, t, left=False):
        xi = np.zeros(4) if self.road is None else self.road(t)
        ay = 0.0 if self.lateral is None else self.lateral(t, left)
        return np.append(xi, ay)

    def many(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        xi = np.zeros((4, t.size)) if self.road is None else self.road.many(t)
        ay = np.zeros(t.size) if self.lateral is None else self.lateral.many(t)
        return np.vstack([xi, ay[None, :]])
