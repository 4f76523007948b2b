"""The ride-handling trade-off: families of designs placed on roll gradient
against ride, with the Pareto front of each family.

Two families are built from one HIS car:

* ``"his"``: the car itself with every accumulator's gas volume scaled by
  ``gas_scale`` and every valve's resistance (edge and tap chains alike) by
  ``valve_scale``;
* ``"conventional"``: the bounce-equivalent conventional car of the HIS car
  (:func:`hisride.modes.car_fleet.car_equivalent`: the HIS removed and every
  corner given the spring k_e and damper c_e that put its bounce eigenvalue
  on the HIS car's), its springs scaled by ``spring_scale`` and one anti-roll
  bar of rate ``bar_rate`` [N/m] on every axle (the two corners of one x;
  ``left``-``right`` on a roll-plane half-car).

Each design is placed by its roll gradient [deg/g]
(:func:`hisride.handling.static.handling_table`) against its ISO 2631-1
Wk-weighted bounce acceleration RMS [m/s^2] and its largest tyre-force RMS
over the corners [N] (:func:`hisride.car.ride.car_rms_quadrature` at one
speed on one road, the design's exact modes as breakpoints).  Lower is better
on every axis, so a family's Pareto front is its designs that no other design
of the family matches or beats on both axes (:func:`pareto_mask`).

The matched bar rate b* is the one rate that gives the bounce-equivalent car
(springs unscaled) the HIS car's roll gradient (Brent's method on
``handling_table``); the default bar rates are 0, b*/2, b* and 2 b*.  When
no bar can match (the bounce-equivalent car already rolls no more than the
HIS car) the defaults are 0, k_e/2, k_e and 2 k_e instead and b* is None.

The fronts are compared as staircases: F(r), the lowest ride value of the
family's designs whose roll gradient is at most r, is what the family attains
at a roll-gradient budget r without assuming designs between the computed
ones (:meth:`Tradeoff.dominates`).

A design that fails (statically unstable under gravity, a scaled parameter
out of its range, no mode found, ...) is kept with its error text and no
numbers; the conventional family fails as a whole when the HIS car has no
bounce equivalent.
"""

from __future__ import annotations

import math
import numbers
import sys
import time
from dataclasses import dataclass, replace

import numpy as np

from ..car.params import AntiRollBar, Car, CarHydraulics, Edge, Network, Tap
from ..errors import HisrideError, ModelError, ParameterError
from ..params import Accumulator, Branch, Valve
from ..road import Road
from .static import as_car, handling_table

__all__ = ["Design", "Tradeoff", "FAMILIES", "RIDE_AXES", "pareto_mask", "tradeoff",
           "scaled_his", "conventional_design", "matched_bar_rate", "PARETO_DIGITS"]

#: The design families, in the order :func:`tradeoff` builds them.
FAMILIES = ("his", "conventional")
#: The ride axes a front may be taken on: {name: axis label}.
RIDE_AXES = {"bounce_acc_wk": "Wk bounce acceleration RMS [m/s$^2$]",
             "tyre_force": "largest tyre-force RMS [N]"}
#: Most values of one knob (gas, valve or spring scales, bar rates).
MAX_KNOB_VALUES = 50

_STYLE = {"his": dict(color="C3", marker="o", label="HIS"),
          "conventional": dict(color="C0", marker="s", label="conventional")}
#: Significant digits to which :meth:`Tradeoff.pareto` compares values (far
#: finer than the quadrature's tolerance, far coarser than rounding).
PARETO_DIGITS = 9
_RTOL_BETTER = 1e-9   # a front beats the other where it is lower by more than this, relatively


@dataclass(frozen=True)
class Design:
    """One design of a family, placed on the trade-off.

    Attributes
    ----------
    family : str
        ``"his"`` or ``"conventional"``.
    label : str
        The knob values in words, e.g. ``"gas x0.5, valves x2"``.
    params : dict
        The knob values: ``{"gas_scale": .., "valve_scale": ..}`` [-] or
        ``{"spring_scale": .. [-], "bar_rate": .. [N/m]}`` (``bar_rate`` None
        when the conventional family could not be built).
    roll_gradient_deg_per_g : float or None
        Roll gradient [deg/g].
    bounce_acc_wk : float or None
        ISO 2631-1 Wk-weighted bounce acceleration RMS [m/s^2].
    tyre_force : float or None
        Largest tyre-force RMS over the corners [N].
    error : str or None
        Why the design failed; a failed design has no numbers, a design
        without an error has all three (finite).
    """

    family: str
    label: str
    params: dict
    roll_gradient_deg_per_g: float | None
    bounce_acc_wk: float | None
    tyre_force: float | None
    error: str | None = None

    def __post_init__(self):
        if self.family not in FAMILIES:
            raise ParameterError("Design.family", self.family,
                                 f"must be one of {', '.join(map(repr, FAMILIES))}")
        values = (self.roll_gradient_deg_per_g, self.bounce_acc_wk, self.tyre_force)
        if self.error is not None:
            if not isinstance(self.error, str) or not self.error:
                raise ParameterError("Design.error", self.error, "must be a non-empty str or None")
            if any(v is not None for v in values):
                raise ParameterError("Design.error", self.error,
                                     "a failed design carries no numbers (all None)")
            return
        for name in ("roll_gradient_deg_per_g", "bounce_acc_wk", "tyre_force"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                raise ParameterError(f"Design.{name}", v, "must be a finite number (a design "
                                     "without an error has all its numbers)")
            object.__setattr__(self, name, float(v))

    @property
    def ok(self) -> bool:
        """True when the design was evaluated (no error)."""
        return self.error is None

    def value(self, y: str) -> float | None:
        """The ride value on axis ``y`` (a key of :data:`RIDE_AXES`)."""
        return getattr(self, _check_axis(y))

    def as_dict(self) -> dict:
        """JSON-ready: every field, None for what a failed design lacks."""
        return {"family": self.family, "label": self.label, "params": dict(self.params),
                "roll_gradient_deg_per_g": self.roll_gradient_deg_per_g,
                "bounce_acc_wk": self.bounce_acc_wk, "tyre_force": self.tyre_force,
                "error": self.error}


def _rounded(values) -> np.ndarray:
    """``values`` to :data:`PARETO_DIGITS` significant digits."""
    a = np.asarray(values, dtype=float)
    with np.errstate(divide="ignore"):
        exp = np.where(a == 0, 0.0, np.floor(np.log10(np.abs(a))))
    scale = 10.0 ** (PARETO_DIGITS - 1 - exp)
    return np.round(a * scale) / scale


def _check_axis(y) -> str:
    if not isinstance(y, str) or y not in RIDE_AXES:
        raise ParameterError("y", y, f"must be one of {', '.join(map(repr, RIDE_AXES))}")
    return y


def _check_family(name) -> str:
    if not isinstance(name, str) or name not in FAMILIES:
        raise ParameterError("family", name, f"must be one of {', '.join(map(repr, FAMILIES))}")
    return name


def pareto_mask(x, y) -> np.ndarray:
    """The non-dominated points of (x, y), minimising both.

    Point i is dominated when some j has x_j <= x_i and y_j <= y_i with at
    least one strict; equal points do not dominate each other (both are kept).
    O(n log n): a sort by (x, y) and a running minimum.

    Parameters
    ----------
    x, y : array_like of float, shape (n,)
        Finite values.

    Returns
    -------
    ndarray of bool, shape (n,)
        True where the point is on the front.

    Examples
    --------
    >>> pareto_mask([1.0, 2.0, 2.0, 3.0], [3.0, 1.0, 2.0, 1.0]).tolist()
    [True, True, False, False]
    """
    xs, ys = (np.asarray(a, dtype=float) for a in (x, y))
    for name, a in (("x", xs), ("y", ys)):
        if a.ndim != 1:
            raise ParameterError(name, f"<array of shape {a.shape}>", "must be one-dimensional")
        if not np.all(np.isfinite(a)):
            raise ParameterError(name, a.tolist(), "must hold finite numbers only")
    if xs.size != ys.size:
        raise ParameterError("y", f"<{ys.size} values>", f"must match x ({xs.size} values)")
    n = xs.size
    if n == 0:
        return np.zeros(0, dtype=bool)
    order = np.lexsort((ys, xs))                    # by x, then y
    xo, yo = xs[order], ys[order]
    start = np.searchsorted(xo, xo, side="left")    # first index of each point's x group
    run = np.minimum.accumulate(yo)
    before = np.where(start > 0, run[np.maximum(start - 1, 0)], np.inf)  # min y at smaller x
    dominated = (before <= yo) | (yo > yo[start])   # smaller x and no worse y; same x, larger y
    mask = np.empty(n, dtype=bool)
    mask[order] = ~dominated
    return mask


def _staircase(fx: np.ndarray, fy: np.ndarray, r: np.ndarray) -> np.ndarray:
    """F(r) = min{fy_j : fx_j <= r} (inf where none) for a front sorted by x."""
    run = np.minimum.accumulate(fy)
    idx = np.searchsorted(fx, r, side="right") - 1
    return np.where(idx >= 0, run[np.maximum(idx, 0)], np.inf)


def _beaten(ax, ay, bx, by) -> np.ndarray:
    """For each point a: is it dominated by some point b (vectorised, O(n_a n_b))?"""
    if bx.size == 0:
        return np.zeros(ax.size, dtype=bool)
    le = (bx[None, :] <= ax[:, None]) & (by[None, :] <= ay[:, None])
    lt = (bx[None, :] < ax[:, None]) | (by[None, :] < ay[:, None])
    return np.any(le & lt, axis=1)


def _intervals(r: np.ndarray, flag: np.ndarray, hi: float) -> list:
    """Merged [a, b] intervals of the segments [r_k, r_k+1) where ``flag``."""
    ends = np.append(r[1:], hi)
    out = []
    for a, b, f in zip(r, ends, flag):
        if not f:
            continue
        if out and out[-1][1] == a:
            out[-1][1] = float(b)
        else:
            out.append([float(a), float(b)])
    return out


@dataclass(frozen=True)
class Tradeoff:
    """The designs of both families at one speed on one road.

    Attributes
    ----------
    speed : float
        [m/s]
    road : Road
    designs : tuple of Design
        The HIS family, then the conventional one, failed designs included.
    band_hz : tuple of float
        The ride band [Hz].
    car_name : str
        The HIS car's name.
    bar_rate_matched : float or None
        b* [N/m] (module docstring), None when no bar matches.
    """

    speed: float
    road: Road
    designs: tuple
    band_hz: tuple = (0.0, 20.0)
    car_name: str = ""
    bar_rate_matched: float | None = None

    def family(self, name: str) -> tuple:
        """The designs of family ``name`` ("his" or "conventional"), failed ones included."""
        name = _check_family(name)
        return tuple(d for d in self.designs if d.family == name)

    def failed(self) -> tuple:
        """The designs that could not be evaluated."""
        return tuple(d for d in self.designs if not d.ok)

    def base(self, family: str) -> Design | None:
        """The base design of ``family``, if it was evaluated: the HIS car
        itself (gas x1, valves x1), or the bounce equivalent with springs x1
        and the matched bar b* (bar 0 when b* is None)."""
        family = _check_family(family)
        for d in self.family(family):
            p = d.params
            if family == "his":
                hit = p.get("gas_scale") == 1.0 and p.get("valve_scale") == 1.0
            else:
                b = self.bar_rate_matched or 0.0
                hit = (p.get("spring_scale") == 1.0 and p.get("bar_rate") is not None
                       and math.isclose(p["bar_rate"], b, rel_tol=1e-9, abs_tol=1e-9))
            if hit and d.ok:
                return d
        return None

    def pareto(self, family: str, y: str = "bounce_acc_wk") -> tuple:
        """The non-dominated designs of ``family`` on (roll gradient, ``y``),
        both minimised (:func:`pareto_mask`), sorted by roll gradient then ``y``.

        Values are compared to :data:`PARETO_DIGITS` significant digits:
        designs that differ by rounding only (a bar changes the heave RMS of a
        symmetric car by ~1e-11 relative) tie, and of tied designs only the
        one with the smaller roll gradient is on the front.

        Parameters
        ----------
        family : {"his", "conventional"}
        y : {"bounce_acc_wk", "tyre_force"}
        """
        y = _check_axis(y)
        ok = [d for d in self.family(family) if d.ok]
        if not ok:
            return ()
        xs = _rounded([d.roll_gradient_deg_per_g for d in ok])
        ys = _rounded([d.value(y) for d in ok])
        keep = pareto_mask(xs, ys)
        front = [d for d, k in zip(ok, keep) if k]
        return tuple(sorted(front, key=lambda d: (d.roll_gradient_deg_per_g, d.value(y))))

    def dominates(self, y: str = "bounce_acc_wk") -> dict:
        """How the HIS front compares with the conventional one on (roll gradient, ``y``).

        Each family's front is read as its staircase F(r), the lowest ``y``
        of its designs with roll gradient at most r (infinite below its
        smallest roll gradient: no design of the family rolls so little).
        The range is the roll gradients either family's designs span, the
        shared range those both span.

        Returns
        -------
        dict
            JSON-ready:

            * ``range_deg_per_g``, ``shared_range_deg_per_g``: [low, high]
              [deg/g] (the shared one None when the families do not overlap);
            * ``his_better_deg_per_g``, ``conventional_better_deg_per_g``:
              the intervals [deg/g] of the range where that family's F is
              lower (a family that reaches roll gradients the other cannot
              is better there; both staircases are constant beyond the
              range, so a last interval [r, r] means: from r on);
              ``fraction_range_his_better`` the HIS share of the range's
              length;
            * ``conventional_beaten_by_his``: the conventional front's designs
              that some HIS design dominates (roll gradient and ``y`` no
              worse, one better), with ``fraction_conventional_beaten`` their
              share of the conventional front and
              ``fraction_conventional_beaten_shared`` their share of its
              designs in the shared range (None when it holds none);
              ``his_beaten_by_conventional`` and its fractions the other way
              round;
            * ``his_dominates``: True when the HIS F is nowhere above the
              conventional one and somewhere below (then every conventional
              front design is matched or beaten); ``conventional_dominates``
              likewise.

            Values are compared as in :meth:`pareto` (to
            :data:`PARETO_DIGITS` digits).  With a family without evaluated
            designs every comparison is None (lists empty).
        """
        y = _check_axis(y)
        fronts = {f: self.pareto(f, y) for f in FAMILIES}
        out = {"y": y, "his_front": len(fronts["his"]),
               "conventional_front": len(fronts["conventional"]),
               "range_deg_per_g": None, "shared_range_deg_per_g": None,
               "his_better_deg_per_g": [], "conventional_better_deg_per_g": [],
               "fraction_range_his_better": None,
               "conventional_beaten_by_his": [], "fraction_conventional_beaten": None,
               "fraction_conventional_beaten_shared": None,
               "his_beaten_by_conventional": [], "fraction_his_beaten": None,
               "fraction_his_beaten_shared": None,
               "his_dominates": None, "conventional_dominates": None}
        if not (fronts["his"] and fronts["conventional"]):
            return out
        xy = {f: (_rounded([d.roll_gradient_deg_per_g for d in ds]),
                  _rounded([d.value(y) for d in ds])) for f, ds in fronts.items()}
        (hx, hy), (cx, cy) = xy["his"], xy["conventional"]
        span = {f: _rounded([d.roll_gradient_deg_per_g for d in self.family(f) if d.ok])
                for f in FAMILIES}
        lows = [span[f].min() for f in FAMILIES]
        highs = [span[f].max() for f in FAMILIES]
        lo, hi = min(lows), max(highs)
        out["range_deg_per_g"] = [float(lo), float(hi)]
        s_lo, s_hi = max(lows), min(highs)
        shared = s_lo <= s_hi
        if shared:
            out["shared_range_deg_per_g"] = [float(s_lo), float(s_hi)]

        def beaten(ds, x, yy, bx, by):
            hit = _beaten(x, yy, bx, by)
            listed = [{"label": d.label, "roll_gradient_deg_per_g": d.roll_gradient_deg_per_g,
                       y: d.value(y)} for d, b in zip(ds, hit) if b]
            inside = (x >= s_lo) & (x <= s_hi) if shared else np.zeros(x.size, dtype=bool)
            n_in = int(inside.sum())
            return listed, float(hit.mean()), \
                (float(hit[inside].sum() / n_in) if n_in else None)

        (out["conventional_beaten_by_his"], out["fraction_conventional_beaten"],
         out["fraction_conventional_beaten_shared"]) = beaten(fronts["conventional"], cx, cy,
                                                              hx, hy)
        (out["his_beaten_by_conventional"], out["fraction_his_beaten"],
         out["fraction_his_beaten_shared"]) = beaten(fronts["his"], hx, hy, cx, cy)
        r = np.unique(np.concatenate([[lo], hx, cx]))    # every step of either staircase
        fh, fc = _staircase(hx, hy, r), _staircase(cx, cy, r)
        with np.errstate(invalid="ignore"):              # inf * (1 - tol)
            his_better = fh < fc * (1 - _RTOL_BETTER)
            conv_better = fc < fh * (1 - _RTOL_BETTER)
        out["his_better_deg_per_g"] = _intervals(r, his_better, hi)
        out["conventional_better_deg_per_g"] = _intervals(r, conv_better, hi)
        if hi > lo:
            widths = np.diff(np.append(r, hi))
            out["fraction_range_his_better"] = float(widths[his_better].sum() / (hi - lo))
        else:                                        # every design at one roll gradient
            out["fraction_range_his_better"] = float(his_better[0])
        out["his_dominates"] = bool(his_better.any() and not conv_better.any())
        out["conventional_dominates"] = bool(conv_better.any() and not his_better.any())
        return out

    def as_dict(self) -> dict:
        """JSON-ready: the setting, every design, each family's fronts (labels)
        and base design, and :meth:`dominates` on both ride axes."""
        return {
            "car": self.car_name, "speed": self.speed, "road": self.road.as_dict(),
            "band_hz": [float(b) for b in self.band_hz],
            "bar_rate_matched": self.bar_rate_matched,
            "designs": [d.as_dict() for d in self.designs],
            "base": {f: (None if self.base(f) is None else self.base(f).label) for f in FAMILIES},
            "pareto": {f: {y: [d.label for d in self.pareto(f, y)] for y in RIDE_AXES}
                       for f in FAMILIES},
            "dominates": {y: self.dominates(y) for y in RIDE_AXES},
        }

    def plot(self):
        """Roll gradient against the Wk bounce RMS and the tyre-force RMS.

        Each family's designs are scattered, its Pareto front drawn as the
        staircase it attains (module docstring), the base designs starred,
        and the roll gradients where the HIS front is lower shaded.  pyplot
        is imported lazily and the backend left as the caller set it (Agg in
        the CLI and the tests); the figure is returned, never shown.

        Returns
        -------
        fig : matplotlib Figure
        axes : ndarray of 2 Axes
        """
        from ..plots import _pyplot
        plt = _pyplot()
        fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4), constrained_layout=True,
                                 squeeze=False)
        axes = axes[0]
        x_end = max((d.roll_gradient_deg_per_g for d in self.designs if d.ok), default=0.0)
        for ax, y in zip(axes, RIDE_AXES):
            for f in FAMILIES:
                st = _STYLE[f]
                ok = [d for d in self.family(f) if d.ok]
                if ok:
                    ax.scatter([d.roll_gradient_deg_per_g for d in ok], [d.value(y) for d in ok],
                               s=22, color=st["color"], marker=st["marker"], alpha=0.45,
                               label=f"{st['label']} designs")
                front = self.pareto(f, y)
                if front:
                    fx = [d.roll_gradient_deg_per_g for d in front]
                    fy = [d.value(y) for d in front]
                    if x_end > fx[-1]:                  # the staircase holds to the right
                        fx, fy = fx + [x_end], fy + [fy[-1]]
                    ax.plot(fx, fy, color=st["color"], lw=1.6, drawstyle="steps-post",
                            label=f"{st['label']} Pareto front")
                b = self.base(f)
                if b is not None:
                    ax.scatter([b.roll_gradient_deg_per_g], [b.value(y)], s=160, marker="*",
                               color=st["color"], edgecolors="k", linewidths=0.8, zorder=5,
                               label=f"{st['label']} base ({b.label})")
            for k, (a, bnd) in enumerate(self.dominates(y)["his_better_deg_per_g"]):
                ax.axvspan(a, bnd, color="C3", alpha=0.07, lw=0,
                           label="HIS front lower" if k == 0 else None)
            ax.set_xlabel("roll gradient [deg/g]")
            ax.set_ylabel(RIDE_AXES[y])
            ax.grid(True, alpha=0.3)
        n_bad = len(self.failed())
        axes[0].legend(fontsize=7, title=f"{n_bad} design(s) failed" if n_bad else None,
                       title_fontsize=7)
        handles, labels = axes[1].get_legend_handles_labels()
        shade = [(h, t) for h, t in zip(handles, labels) if t == "HIS front lower"]
        if shade:                               # the right panel's own shading
            axes[1].legend(*zip(*shade), fontsize=7)
        fig.suptitle(f"{self.car_name or 'car'}: ride against roll at {self.speed:g} m/s "
                     f"(road c = {self.road.c:.3g}, w = {self.road.w:g})", fontsize=10)
        return fig, axes


# --- building the families --------------------------------------------------------

def _scaled_elements(elements: tuple, valve_scale: float) -> tuple:
    return tuple(e.scaled(valve_scale) if isinstance(e, Valve) else e for e in elements)


def _scaled_tap(tap: Tap, gas_scale: float, valve_scale: float) -> Tap:
    b = tap.branch
    acc: Accumulator = b.accumulator
    branch = Branch(replace(acc, gas_volume=acc.gas_volume * gas_scale),
                    _scaled_elements(b.elements, valve_scale))
    return replace(tap, branch=branch)


def scaled_his(car: Car, gas_scale: float = 1.0, valve_scale: float = 1.0) -> Car:
    """``car`` with every accumulator's gas volume times ``gas_scale`` and every
    valve's resistance (edges and taps) times ``valve_scale``; ``car`` itself
    when both are 1.

    Raises
    ------
    ParameterError
        When ``car`` has no hydraulics, or a scaled value leaves its range.
    """
    if not isinstance(car, Car) or car.hydraulics is None:
        raise ParameterError("car", getattr(car, "name", car), "must be a Car with hydraulics")
    if gas_scale == 1.0 and valve_scale == 1.0:
        return car
    h: CarHydraulics = car.hydraulics
    nets = tuple(Network(n.name,
                         tuple(Edge(e.a, e.b, _scaled_elements(e.elements, valve_scale))
                               for e in n.edges),
                         tuple(_scaled_tap(t, gas_scale, valve_scale) for t in n.taps))
                 for n in h.circuits)
    return replace(car, hydraulics=replace(h, circuits=nets))


def _axles(car: Car) -> list:
    """The (left, right) corner-name pairs of the axles with two corners."""
    groups: dict = {}
    for c in car.corners:
        groups.setdefault(c.x, []).append(c)
    return [tuple(c.name for c in sorted(cs, key=lambda c: -c.y))
            for cs in groups.values() if len(cs) == 2]


def conventional_design(equivalent: Car, spring_scale: float = 1.0,
                        bar_rate: float = 0.0) -> Car:
    """``equivalent`` (a conventional car) with its springs times
    ``spring_scale`` and an anti-roll bar of ``bar_rate`` [N/m] on each axle
    (replacing any bars it had); no bar when ``bar_rate`` is 0."""
    corners = tuple(replace(c, spring_stiffness=c.spring_stiffness * spring_scale)
                    for c in equivalent.corners)
    bars = () if bar_rate == 0 else tuple(AntiRollBar(pair, bar_rate)
                                          for pair in _axles(equivalent))
    return replace(equivalent, corners=corners, anti_roll_bars=bars)


def matched_bar_rate(equivalent: Car, target_deg_per_g: float) -> float | None:
    """b* [N/m]: the bar rate on every axle that gives ``equivalent`` the roll
    gradient ``target_deg_per_g``; None when even no bar rolls it less.

    Bracketed from the mean spring rate upwards (the roll gradient falls as
    the bar stiffens) and closed by Brent's method on :func:`handling_table`.
    """
    from scipy.optimize import brentq

    def gap(b):
        return handling_table(conventional_design(equivalent, 1.0, b)).roll_gradient_deg_per_g \
            - target_deg_per_g

    g0 = gap(0.0)
    if g0 <= 0:
        return None
    # bracket from the mean spring rate up: a bar adds roll stiffness monotonically
    hi = max(float(np.mean([c.spring_stiffness for c in equivalent.corners])), 1.0)
    while gap(hi) > 0:
        hi *= 4.0
        if hi > 1e14:
            return None
    return float(brentq(gap, 0.0, hi, xtol=1e-9 * hi, rtol=1e-12))


def _knobs(name: str, values, allow_zero: bool = False) -> tuple:
    if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
        raise ParameterError(name, values, "must be a sequence of numbers")
    allowed = f"must hold finite numbers {'>= 0' if allow_zero else '> 0'}"
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise ParameterError(name, values, allowed)
        try:
            x = float(v)
        except OverflowError:
            raise ParameterError(name, values, allowed) from None
        if not math.isfinite(x) or not (x > 0 or (allow_zero and x == 0)):
            raise ParameterError(name, values, allowed)
        out.append(x)
    if not 1 <= len(out) <= MAX_KNOB_VALUES:
        raise ParameterError(name, values, f"must hold 1 to {MAX_KNOB_VALUES} values")
    if len(set(out)) != len(out):
        raise ParameterError(name, values, "must hold distinct values")
    return tuple(out)


def _evaluate(car: Car, family: str, label: str, params: dict, road: Road, speed: float,
              band_hz: tuple, rtol: float) -> Design:
    from ..car.ride import car_rms_quadrature
    from ..modes.roots import exact_modes
    try:
        roll = handling_table(car).roll_gradient_deg_per_g
        if not math.isfinite(roll):
            raise ModelError(f"non-finite roll gradient ({roll})")
        res = [m.f_hz for m in exact_modes(car)]
        rms = car_rms_quadrature(car, road, speed, band_hz, rtol, res)
        tyre = max(rms[f"tyre_force_{c}"] for c in car.corner_names)
        return Design(family, label, params, roll, rms["bounce_acc_wk"], tyre)
    except (HisrideError, np.linalg.LinAlgError) as err:
        return Design(family, label, params, None, None, None, f"{type(err).__name__}: {err}")


def _reporter(progress, total: int):
    if progress is False or progress is None:
        return lambda k, d: None
    if callable(progress):
        return lambda k, d: progress(k, total, d)
    if progress is True:
        t0 = time.perf_counter()

        def report(k, d):
            state = "ok" if d.ok else "failed"
            print(f"hisride tradeoff: [{k}/{total}] {d.family}: {d.label} {state} "
                  f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
        return report
    raise ParameterError("progress", progress,
                         "must be True, False or a callable(done, total, design)")


def tradeoff(v, speed: float = 20.0, road: Road | None = None, gas_scales=(0.5, 1.0, 2.0),
             valve_scales=(0.5, 1.0, 2.0), spring_scales=(0.7, 1.0, 1.4), bar_rates=None,
             band_hz=(0.0, 20.0), progress=False, rtol: float = 1e-5) -> Tradeoff:
    """Both design families of the HIS car ``v`` on the ride-handling trade-off
    (module docstring).

    Parameters
    ----------
    v : Vehicle or Car
        An HIS car (a half-car Vehicle is converted) with ``body.cg_height``.
    speed : float
        [m/s]
    road : Road, optional
        Default ``Road()`` (the seed paper's average road).
    gas_scales, valve_scales : sequence of float
        Factors (> 0) on every accumulator's gas volume and every valve's
        resistance; the HIS family is their grid (gas-major).
    spring_scales : sequence of float
        Factors (> 0) on the bounce-equivalent springs.
    bar_rates : sequence of float, optional
        Anti-roll bar rates [N/m] (>= 0, one bar of that rate per axle);
        default 0, b*/2, b*, 2 b* (module docstring).  The conventional family
        is the grid spring scale x bar rate (spring-major).
    band_hz : (float, float)
        Finite ride band [Hz].
    progress : bool or callable
        True prints one line per design on stderr; a callable is called as
        ``progress(done, total, design)`` after each design.
    rtol : float
        Relative tolerance of each mean square (:func:`car_rms_quadrature`).

    Returns
    -------
    Tradeoff

    Raises
    ------
    ParameterError
        For a car without hydraulics or ``body.cg_height``, or bad arguments.
        A design's own failure is recorded in it, not raised.
    """
    from ..ride import check_road
    from ..road import check_speed
    from ..vehicle import check_band
    car = as_car(v)
    if car.hydraulics is None:
        raise ParameterError("vehicle", car.name, "must have hydraulics (an HIS car): the "
                             "trade-off compares the HIS family with its conventional one")
    if car.body.cg_height is None:
        raise ParameterError("body.cg_height", None, "must be given: the roll gradient needs "
                             "the height of the body's centre of mass [m]")
    if not car.has_roll:
        raise ParameterError("Car.corners", car.corner_names,
                             "must be spread laterally: the trade-off needs a roll gradient")
    speed = check_speed(speed)
    road = Road() if road is None else check_road(road)
    band = check_band(band_hz, finite="for quadrature")
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-12 <= rtol <= 0.1:
        raise ParameterError("rtol", rtol, "must be a number in [1e-12, 0.1]")
    gas = _knobs("gas_scales", gas_scales)
    valves = _knobs("valve_scales", valve_scales)
    springs = _knobs("spring_scales", spring_scales)
    bars = None if bar_rates is None else _knobs("bar_rates", bar_rates, allow_zero=True)
    if bars is not None and any(b > 1e14 for b in bars):
        raise ParameterError("bar_rates", bar_rates, "must lie in [0, 1e14] N/m")

    # the conventional family's base: the bounce equivalent, and b*
    from ..modes.car_fleet import car_equivalent
    equivalent, matched, conv_error = None, None, None
    try:
        equivalent = car_equivalent(car, "bounce")
        target = handling_table(car).roll_gradient_deg_per_g
        matched = matched_bar_rate(equivalent.car, target)
    except (HisrideError, np.linalg.LinAlgError) as err:
        conv_error = f"no conventional family ({type(err).__name__}: {err})"
    if bars is None and equivalent is not None:
        ref = matched if matched is not None else equivalent.k
        bars = (0.0, 0.5 * ref, ref, 2.0 * ref)

    jobs = [("his", f"gas x{g:g}, valves x{r:g}", {"gas_scale": g, "valve_scale": r})
            for g in gas for r in valves]
    for s in springs:
        for b in (bars if bars is not None else (None,)):
            text = "bar ?" if b is None else f"bar {b / 1e3:.4g} kN/m"
            jobs.append(("conventional", f"springs x{s:g}, {text}",
                         {"spring_scale": s, "bar_rate": b}))
    report = _reporter(progress, len(jobs))
    designs = []
    for k, (family, label, params) in enumerate(jobs, 1):
        if family == "conventional" and conv_error is not None:
            d = Design(family, label, params, None, None, None, conv_error)
        else:
            try:
                if family == "his":
                    design_car = scaled_his(car, params["gas_scale"], params["valve_scale"])
                else:
                    design_car = conventional_design(equivalent.car, params["spring_scale"],
                                                     params["bar_rate"])
            except HisrideError as err:
                d = Design(family, label, params, None, None, None,
                           f"{type(err).__name__}: {err}")
            else:
                d = _evaluate(design_car, family, label, params, road, speed, band, rtol)
        designs.append(d)
        report(k, d)
    return Tradeoff(speed, road, tuple(designs), band, car.name, matched)
