"""Random road: single-slope spectra, isotropic two-track coherence, shaping
filters and time-domain profiles.

Conventions
-----------
* Spatial frequency kappa in cycles/m; temporal frequency f = V kappa in Hz.
* PSDs are **one-sided** (defined for kappa, f >= 0, integrating to the
  variance) unless stated.  The seed paper's eq. (1), S(kappa) = c |kappa|^-2w,
  is read as one-sided by default; ``Road(sided="two")`` reads c as a
  two-sided density instead, which doubles the one-sided PSD, the road
  variance, and every response variance (RMS x sqrt 2).
* White noise w(t) of unit intensity: E[w(t) w(t')] = delta(t - t'), whose
  one-sided PSD is 2 per Hz.  A filter F driven by it gives the one-sided
  output PSD 2 |F(j 2 pi f)|^2, and its H2 norm squared is the output
  variance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy import special
from scipy.optimize import least_squares

from .errors import ModelError, ParameterError
from .params import _number

__all__ = ["COHERENCES", "track_coherence", "Road", "ISO8608_CLASSES", "FIT_BAND",
           "fit_band_for", "check_speed", "coherence", "temporal_psd", "spectral_matrix",
           "track_psds", "RoadFilter", "road_filters", "road_block", "profiles"]

#: ISO 8608 road classes: geometric-mean G_d(n0) [m^3] at n0 = 0.1 cycles/m
#: (PSD exponent 2, i.e. w = 1 in S = c kappa^-2w).
ISO8608_CLASSES = {k: 16e-6 * 4 ** i for i, k in enumerate("ABCDEFGH")}
ISO8608_N0 = 0.1


#: Coherence choices of :class:`Road` (:func:`track_coherence`).
COHERENCES = ("isotropic", "full", "none")
#: Largest roughness coefficient accepted [m^2 (cycles/m)^(2w-1)]: 60x ISO 8608 class H.
C_MAX = 1e-2


@dataclass(frozen=True)
class Road:
    """A single-slope road, S(kappa) = c |kappa|^-2w (seed paper, eq. 1).

    Attributes
    ----------
    c : float
        Roughness coefficient [m^2 (cycles/m)^(2w - 1)], 0 < c <= :data:`C_MAX`; the paper's
        m^0.5 cycle^1.5 for w = 1.25.  Default: the paper's "average" road,
        50e-8.
    w : float
        Waviness [-], 0.5 < w <= 3 (default 1.25; ISO 8608's PSD exponent 2 is w = 1).
    sided : {"one", "two"}
        How to read c: ``"one"`` (default) as a one-sided PSD; ``"two"`` as a
        two-sided one (one-sided PSD = 2 S).
    coherence : {"isotropic", "full", "none"}
        How the two tracks relate (:func:`track_coherence`): samples of one
        isotropic surface (default, the seed paper's model), identical tracks
        (a pure bounce input), or independent tracks.
    """

    c: float = 50e-8
    w: float = 1.25
    sided: str = "one"
    coherence: str = "isotropic"

    def __post_init__(self):
        _number(self, "c", unit="m^2 (cycle/m)^(2w-1)")
        _number(self, "w", unit="-")
        if not self.c <= C_MAX:
            raise ParameterError("Road.c", self.c, f"must lie in (0, {C_MAX:g}] "
                                 "[m^2 (cycle/m)^(2w-1)] (ISO 8608 class H is 1.6e-4)")
        if not 0.5 < self.w <= 3.0:
            raise ParameterError("Road.w", self.w, "must lie in (0.5, 3] (an isotropic "
                                 "single-slope road needs w > 0.5)")
        if self.sided not in ("one", "two"):
            raise ParameterError("Road.sided", self.sided, "must be 'one' or 'two'")
        if self.coherence not in COHERENCES:
            raise ParameterError("Road.coherence", self.coherence,
                                 f"must be one of {', '.join(map(repr, COHERENCES))}")

    @classmethod
    def iso8608(cls, road_class: str) -> "Road":
        """ISO 8608 class A-H: G_d(n) = G_d(n0) (n / n0)^-2, n0 = 0.1 cycles/m (one-sided).

        ISO 8608's waviness w = 2 is the exponent of the PSD itself; in the
        seed paper's form c |kappa|^-2w it is w = 1, c = G_d(n0) n0^2.
        """
        if road_class not in ISO8608_CLASSES:
            raise ParameterError("road class", road_class,
                                 f"must be one of {', '.join(ISO8608_CLASSES)} (ISO 8608)")
        return cls(c=ISO8608_CLASSES[road_class] * ISO8608_N0 ** 2, w=1.0, sided="one")

    @property
    def one_sided_c(self) -> float:
        """The coefficient of the one-sided PSD [m^2 (cycle/m)^(2w-1)]."""
        return self.c * (2.0 if self.sided == "two" else 1.0)

    def spatial_psd(self, kappa) -> np.ndarray:
        """One-sided spatial PSD G(kappa) [m^3/cycle] = [m^2 / (cycle/m)]."""
        kappa = np.asarray(kappa, dtype=float)
        with np.errstate(divide="ignore"):
            return self.one_sided_c * np.abs(kappa) ** (-2 * self.w)

    def as_dict(self) -> dict:
        """{"c": .., "w": .., "sided": ..}: the JSON form (plus ``"coherence"``
        when it is not the default ``"isotropic"``, so that the first wave's
        JSON stays as it was)."""
        out = {"c": self.c, "w": self.w, "sided": self.sided}
        if self.coherence != "isotropic":
            out["coherence"] = self.coherence
        return out


def coherence(kappa, track_width: float, w: float) -> np.ndarray:
    """Isotropic coherence of two parallel tracks (real, the cross-spectrum ratio).

    gamma(kappa) = 2^(1-w) / Gamma(w) x^w K_w(x),  x = 2 pi kappa B,

    for the single-slope spectrum of waviness w (K_w the modified Bessel
    function of the second kind); gamma(0) = 1 and gamma -> 0 for kappa B >> 1.

    Parameters
    ----------
    kappa : array_like
        Spatial frequency [cycles/m], >= 0.
    track_width : float
        Track separation B [m].
    w : float
        Waviness of the road [-].
    """
    x = 2 * np.pi * np.abs(np.asarray(kappa, dtype=float)) * track_width
    out = np.ones_like(x)
    pos = x > 0
    xp = x[pos]
    # kve = K e^x keeps large x finite; x^w e^-x underflows harmlessly to 0
    out[pos] = 2 ** (1 - w) / special.gamma(w) * np.exp(w * np.log(xp) - xp) * special.kve(w, xp)
    return out


def track_coherence(road: Road, kappa, track_width: float) -> np.ndarray:
    """Coherence of the two tracks of ``road`` at spatial frequency ``kappa``.

    ``"isotropic"``: :func:`coherence` at the track width; ``"full"``: 1
    (identical tracks); ``"none"``: 0 (independent tracks).
    """
    kappa = np.asarray(kappa, dtype=float)
    if road.coherence == "full":
        return np.ones_like(kappa)
    if road.coherence == "none":
        return np.zeros_like(kappa)
    return coherence(kappa, track_width, road.w)


def temporal_psd(road: Road, freqs_hz, speed: float) -> np.ndarray:
    """One-sided temporal PSD of one track at speed V: G(f / V) / V.

    Parameters
    ----------
    road : Road
    freqs_hz : array_like
        Frequencies f [Hz].
    speed : float
        Vehicle speed V [m/s].

    Returns
    -------
    ndarray
        [m^2/Hz]; infinite at f = 0 (the single-slope spectrum diverges).
    """
    check_speed(speed)
    f = np.asarray(freqs_hz, dtype=float)
    return road.spatial_psd(f / speed) / speed


#: Plausible vehicle speeds [m/s]: 0.1 m/s (walking pace / 14) to 150 m/s (540 km/h).
SPEED_RANGE = (0.1, 150.0)


def check_speed(speed, name: str = "speed") -> float:
    """Validate a vehicle speed [m/s]: a number within :data:`SPEED_RANGE`."""
    lo, hi = SPEED_RANGE
    allowed = f"must be a number in [{lo:g}, {hi:g}] [m/s]"
    if isinstance(speed, bool) or not isinstance(speed, (int, float, np.integer, np.floating)):
        raise ParameterError(name, speed, allowed)
    try:
        x = float(speed)
    except OverflowError:
        raise ParameterError(name, speed, allowed) from None
    if not lo <= x <= hi:   # also refuses NaN
        raise ParameterError(name, speed, allowed)
    return x


def spectral_matrix(road: Road, freqs_hz, speed: float, track_width: float) -> np.ndarray:
    """The 2x2 one-sided road spectral matrix S_xi of eq. (2).

    S_xi = G(f) [[1, gamma], [gamma, 1]]: equal direct spectra (homogeneity)
    and a real cross-spectrum fixed by the track width (isotropy), or by the
    road's other coherence choice (:func:`track_coherence`).

    Parameters
    ----------
    road : Road
    freqs_hz : array_like
        Frequencies [Hz].
    speed : float
        Vehicle speed [m/s].
    track_width : float
        Track separation B [m].

    Returns
    -------
    ndarray, shape (n, 2, 2)
        [m^2/Hz], rows and columns (left, right).
    """
    f = np.asarray(freqs_hz, dtype=float)
    g = temporal_psd(road, f, speed)
    gam = track_coherence(road, f / speed, track_width)
    out = np.empty(f.shape + (2, 2))
    out[..., 0, 0] = out[..., 1, 1] = g
    out[..., 0, 1] = out[..., 1, 0] = g * gam
    return out


def track_psds(road: Road, kappa, track_width: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided spatial PSDs of the in-phase part (xi_l + xi_r)/2 and the
    anti-phase part (xi_l - xi_r)/2: G (1 + gamma)/2 and G (1 - gamma)/2.

    The two parts are uncorrelated (the direct spectra are equal and gamma is
    real), so each can be shaped from its own white noise.
    """
    g = road.spatial_psd(kappa)
    if road.coherence != "isotropic":
        gam = track_coherence(road, kappa, track_width)
        return g * (1 + gam) / 2, g * (1 - gam) / 2
    gam = coherence(kappa, track_width, road.w)
    # 1 - gamma cancels for small x: use the exact series there
    if abs(road.w - round(road.w)) > 0.05:
        one_minus = np.where(gam < 0.999, 1 - gam,
                             _one_minus_gamma_series(kappa, track_width, road.w))
    else:  # integer w: logarithmic series; the direct difference loses < 1e-8 here
        one_minus = 1 - gam
    return g * (1 + gam) / 2, g * one_minus / 2


def _one_minus_gamma_series(kappa, track_width, w):
    """1 - gamma(x) for small x (x^2 < 0.01), from the series of x^w K_w(x), non-integer w."""
    x = 2 * np.pi * np.abs(np.asarray(kappa, dtype=float)) * track_width
    # x^w K_w(x) 2^(1-w)/Gamma(w) = 1 - x^2/(4(w-1)) + x^4/(32 (w-1)(w-2))
    #                               + Gamma(-w)/Gamma(w) (x/2)^(2w) (1 + x^2/(4(w+1))) + ...
    h = (x / 2) ** 2
    series = h / (w - 1) - h ** 2 / (2 * (w - 1) * (w - 2)) \
        - special.gamma(-w) / special.gamma(w) * h ** w * (1 + h / (w + 1))
    return series


# ---------------------------------------------------------------------------
# Shaping filters
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class RoadFilter:
    """A stable, minimum-phase spatial shaping filter F(p), p in rad/m.

    Driven by unit-intensity white noise in distance, its one-sided output PSD
    is 2 |F(j 2 pi kappa)|^2, with
    F(p) = gain prod(1 + p / zeros) / prod(1 + p / poles).  All poles and zeros
    are real and negative.

    Attributes
    ----------
    gain : float
    zeros, poles : ndarray
        Corner frequencies [rad/m] (the roots are at -zeros, -poles).
    band : tuple of float
        Fitted band [cycles/m].
    max_error_db : float
        Largest |10 log10(PSD_fit / PSD_target)| over the band [dB].
    """

    gain: float
    zeros: np.ndarray = field(repr=False)
    poles: np.ndarray = field(repr=False)
    band: tuple
    max_error_db: float

    def psd(self, kappa) -> np.ndarray:
        """One-sided spatial PSD of the filter's output [m^2 / (cycle/m)]."""
        om = 2 * np.pi * np.asarray(kappa, dtype=float)
        if self.gain == 0:   # the anti-phase part of identical tracks
            return np.zeros_like(om)
        out = 2 * np.exp(2 * _log_mag(np.log(self.gain), np.log(self.zeros),
                                      np.log(self.poles), om.ravel()))
        return out.reshape(om.shape)

    def ss(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, C) of the temporal filter at ``speed`` [m/s], as a cascade.

        F_V(s) = F(s / V) / sqrt(V): frequencies scale with V and the output
        PSD with 1/V.  The state vector is a chain of first-order sections
        (each pole with the zero next to it), ordered low to high frequency.
        """
        v = check_speed(speed)
        poles, zeros = np.sort(self.poles) * v, np.sort(self.zeros) * v
        n = poles.size
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        c = np.zeros((1, n))
        # F(p) = gain prod(1 + p/z) / prod(1 + p/p_k), as unit-DC-gain sections:
        # (1 + s/z)/(1 + s/p) = p/z + (p/z)(z - p)/(s + p) while zeros last, then
        # p/(s + p).  Section k is fed by the output y_{k-1} = prev_c x + prev_d u.
        k_total = self.gain / math.sqrt(v)
        prev_c, prev_d = np.zeros(0), 1.0
        for k in range(n):
            p = poles[k]
            if k < zeros.size:
                z = zeros[k]
                sec_c, sec_d = p / z * (z - p), p / z
            else:
                sec_c, sec_d = p, 0.0
            a[k, k] = -p
            a[k, :k] = prev_c
            b[k, 0] = prev_d
            prev_c = np.append(sec_d * prev_c, sec_c)
            prev_d = sec_d * prev_d
        c[0, :] = prev_c * k_total
        if prev_d != 0:
            raise ModelError("a road filter must be strictly proper")
        return a, b, c

    def response(self, s, speed: float) -> np.ndarray:
        """F_V(s) = F(s / V) / sqrt(V) of the temporal filter at complex ``s`` [rad/s]."""
        v = check_speed(speed)
        s = np.asarray(s, dtype=complex)[..., None]
        num = np.prod(1 + s / (v * self.zeros), axis=-1)
        return self.gain / math.sqrt(v) * num / np.prod(1 + s / (v * self.poles), axis=-1)

    def pole_residues(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Poles s_k = -V p_k [rad/s] of the temporal filter and its residues there,

        res_k = (gain / sqrt V) V p_k prod_j (1 - p_k / z_j) / prod_{l != k} (1 - p_k / p_l),

        so that F_V(s) = sum_k res_k / (s - s_k) (relative degree >= 1, simple poles).
        """
        v = check_speed(speed)
        p, z = self.poles, self.zeros
        ratio = 1 - p[:, None] / p[None, :]
        np.fill_diagonal(ratio, 1.0)
        res = self.gain / math.sqrt(v) * v * p * np.prod(1 - p[:, None] / z[None, :], axis=1) \
            / np.prod(ratio, axis=1)
        return -v * p, res


def _log_mag(log_gain, log_zeros, log_poles, om):
    om = np.asarray(om, dtype=float)[:, None]
    z, p = np.exp(log_zeros)[None, :], np.exp(log_poles)[None, :]
    return log_gain + 0.5 * np.sum(np.log1p((om / z) ** 2), axis=1) \
        - 0.5 * np.sum(np.log1p((om / p) ** 2), axis=1)


def _fit(target_psd, band, n_poles: int, n_zeros: int) -> RoadFilter:
    lo, hi = band
    kappa = np.logspace(np.log10(lo), np.log10(hi), 400)
    om = 2 * np.pi * kappa
    target = 0.5 * np.log(target_psd(kappa) / 2)     # log |F|
    # start: poles and zeros log-spaced over a slightly wider band, interleaved
    span = np.log(2 * np.pi * np.array([lo / 3, hi * 3]))
    lp = np.linspace(span[0], span[1], n_poles)
    lz = np.linspace(span[0], span[1], n_zeros + 2)[1:-1] if n_zeros else np.zeros(0)

    def residual(theta):
        lz_, lp_ = theta[:n_zeros], theta[n_zeros:]
        shape = _log_mag(0.0, lz_, lp_, om)
        return (shape - target) - np.mean(shape - target)

    # corners stay within a decade of the band: no near-integrators, no
    # corners far above it (they would only cost conditioning)
    bounds = (np.log(2 * np.pi * lo / 10), np.log(2 * np.pi * hi * 10))
    start = np.clip(np.concatenate([lz, lp]), bounds[0] + 1e-9, bounds[1] - 1e-9)
    sol = least_squares(residual, start, method="trf", bounds=bounds, x_scale=1.0,
                        xtol=1e-12, ftol=1e-12, max_nfev=4000)
    lz_, lp_ = sol.x[:n_zeros], sol.x[n_zeros:]
    log_gain = -np.mean(_log_mag(0.0, lz_, lp_, om) - target)
    err_db = 20 / np.log(10) * np.max(np.abs(residual(sol.x)))
    return RoadFilter(float(np.exp(log_gain)), np.exp(lz_), np.exp(lp_), (lo, hi), float(err_db))


#: Default fitted band of the shaping filters [cycles/m]: 0.01-100 Hz at 10 m/s.
FIT_BAND = (1e-3, 10.0)


def fit_band_for(speed: float, band_hz) -> dict:
    """Fit settings whose spatial band covers ``band_hz`` at ``speed``.

    The default :data:`FIT_BAND` (9 poles, 7 zeros) is kept whenever it spans
    0.03 Hz (below which the response PSDs, ~f^1.5, carry nothing) to 1.5
    times the band's upper edge; otherwise the band is widened and two poles
    and zeros are added per extra decade, keeping the fit error at hundredths
    of a dB.

    Returns
    -------
    dict
        Keyword arguments for :func:`road_filters` / :func:`road_block`.
    """
    v = check_speed(speed)
    hi = float(band_hz[1])
    k_lo = min(FIT_BAND[0], 0.03 / v)
    k_hi = FIT_BAND[1] if not math.isfinite(hi) else max(FIT_BAND[1], 1.5 * hi / v)
    if (k_lo, k_hi) == FIT_BAND:
        return {}
    extra = math.log10(k_hi / k_lo) - math.log10(FIT_BAND[1] / FIT_BAND[0])
    n_poles = 9 + 2 * math.ceil(extra)
    return {"band": (k_lo, k_hi), "n_poles": n_poles, "n_zeros": n_poles - 2}


@functools.lru_cache(maxsize=32)
def road_filters(road: Road, track_width: float, band: tuple = FIT_BAND,
                 n_poles: int = 9, n_zeros: int = 7) -> tuple[RoadFilter, RoadFilter]:
    """Fitted shaping filters of the in-phase and anti-phase road parts.

    Each is fitted in log magnitude (least squares over 400 log-spaced points
    of ``band``) to the exact one-sided spatial PSD of :func:`track_psds`;
    the poles and zeros are real and negative by construction (corner
    frequencies are parametrised by their logarithms), so the filters are
    stable and minimum phase.  ``n_poles - n_zeros >= 2`` makes them roll off
    at least as 1/f^2 above the band, so that the road velocity is a proper
    output.  Their dB error is reported in ``max_error_db``.

    Parameters
    ----------
    road : Road
    track_width : float
        Track separation B [m].
    band : (float, float)
        Fitted band [cycles/m].
    n_poles, n_zeros : int
    """
    if n_poles - n_zeros < 2:
        raise ParameterError("n_poles - n_zeros", n_poles - n_zeros,
                             "must be >= 2 (the road velocity must be a proper output)")
    _number(type("Track", (), {"track_width": track_width})(), "track_width", unit="m")
    fits = [_fit(lambda k, i=i: track_psds(road, k, track_width)[i], band, n_poles, n_zeros)
            if not (i == 1 and road.coherence == "full") else None for i in (0, 1)]
    if fits[1] is None:   # identical tracks: no anti-phase part, a filter of gain 0
        fits[1] = RoadFilter(0.0, fits[0].zeros, fits[0].poles, fits[0].band, 0.0)
    return tuple(fits)


def road_block(road: Road, track_width: float, speed: float, name: str = "road",
               **fit) -> control.StateSpace:
    """The two-track road as an LTI block driven by two unit white noises.

    ::

        w_in  --> [F_in(s)]  --> xi_s  --+--> xi_l = xi_s + xi_a,  xidot_l
        w_anti--> [F_anti(s)]--> xi_a  --+--> xi_r = xi_s - xi_a,  xidot_r

    Parameters
    ----------
    road : Road
    track_width : float
        Track separation B [m].
    speed : float
        Vehicle speed V [m/s].
    **fit
        Passed to :func:`road_filters`.

    Returns
    -------
    control.StateSpace
        Inputs ``w_in``, ``w_anti`` (unit-intensity white noise); outputs
        ``xi_l``, ``xi_r`` [m] and ``xidot_l``, ``xidot_r`` [m/s]; D = 0.
    """
    f_in, f_anti = road_filters(road, float(track_width), **fit)
    (a1, b1, c1), (a2, b2, c2) = f_in.ss(speed), f_anti.ss(speed)
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [np.zeros((n2, n1)), a2]])
    b = np.block([[b1, np.zeros((n1, 1))], [np.zeros((n2, 1)), b2]])
    cs = np.hstack([c1, np.zeros((1, n2))])
    ca = np.hstack([np.zeros((1, n1)), c2])
    pos = np.vstack([cs + ca, cs - ca])
    vel = pos @ a     # strictly proper with relative degree >= 2: C B = 0
    if np.max(np.abs(pos @ b)) > 1e-12 * np.max(np.abs(vel)):
        raise ModelError("road filter has relative degree < 2; xidot would need feedthrough")
    return control.ss(a, b, np.vstack([pos, vel]), np.zeros((4, 2)),
                      inputs=["w_in", "w_anti"], outputs=["xi_l", "xi_r", "xidot_l", "xidot_r"],
                      name=name)


def synthesis_grid(duration: float, fs: float, f_max: float | None = None):
    """(n, df, k): samples of a record of ``duration`` [s] at ``fs`` [Hz], its
    frequency step [Hz] and the synthesised bins k (1 <= k < n / 2, k df <=
    ``f_max``, default fs / 2) of the spectral synthesis of road profiles."""
    for name, value in (("duration", duration), ("fs", fs)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value) or value <= 0:
            raise ParameterError(name, value, "must be a finite number > 0 [s, Hz]")
    n = int(round(duration * fs))
    if not 4 <= n <= 2 ** 26:
        raise ParameterError("duration * fs", duration * fs, "must give at least 4 samples (and at most 2^26)")
    df = fs / n
    f_max = fs / 2 if f_max is None else min(f_max, fs / 2)
    k = np.arange(1, int(f_max / df) + 1)
    return n, df, k[k < n // 2]


def profiles(road: Road, track_width: float, speed: float, duration: float, fs: float,
             rng: np.random.Generator, f_max: float | None = None):
    """Correlated two-track road profiles in time: one realisation of the
    Gaussian road, by spectral synthesis.

    The in-phase and anti-phase parts are sums of cosines and sines on the
    grid f_k = k / duration (k >= 1, up to ``f_max``, default fs / 2) with
    independent normal coefficients of variance G(f_k) df (G from
    :func:`track_psds` at speed V); the tracks are xi_l = xi_s + xi_a and
    xi_r = xi_s - xi_a, so their cross-spectrum is G gamma.  The record is
    periodic with period ``duration``.

    Parameters
    ----------
    road : Road
    track_width : float
        [m]
    speed : float
        [m/s]
    duration : float
        Record length T [s].
    fs : float
        Sampling rate [Hz].
    rng : numpy.random.Generator
        The only source of randomness (seed it for reproducible profiles).
    f_max : float, optional
        Highest synthesised frequency [Hz].

    Returns
    -------
    t : ndarray (n,)
        Time [s].
    xi, xidot : ndarray (2, n)
        Heights [m] and their rates [m/s], rows left and right.
    """
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng", rng, "must be a numpy.random.Generator (seeded)")
    v = check_speed(speed)
    n, df, k = synthesis_grid(duration, fs, f_max)
    f = k * df
    t = np.arange(n) / fs
    parts, rates = [], []
    for g in track_psds(road, f / v, track_width):
        sigma = np.sqrt(g / v * df)
        coef = sigma * (rng.standard_normal(f.size) - 1j * rng.standard_normal(f.size))
        spec = np.zeros(n // 2 + 1, dtype=complex)
        spec[k] = coef * n / 2          # irfft: x = sum A cos(2 pi f t) + B sin(2 pi f t)
        parts.append(np.fft.irfft(spec, n))
        rates.append(np.fft.irfft(spec * 2j * np.pi * np.arange(spec.size) * df, n))
    xi = np.vstack([parts[0] + parts[1], parts[0] - parts[1]])
    xidot = np.vstack([rates[0] + rates[1], rates[0] - rates[1]])
    return t, xi, xidot
