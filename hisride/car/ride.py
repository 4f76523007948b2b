"""Ride of any car on a random road: the road under every corner, response
PSDs and RMS by adaptive quadrature of the exact model.

The road under corners i and j (issue 11's four-wheel road): with G the
single-track one-sided spatial PSD (:class:`hisride.Road`) and kappa = f / V,

    S_ij(f) = G(kappa) / V * coh(d_ij, kappa) * exp(-j 2 pi kappa (x_j - x_i)),

d_ij = |y_i - y_j| the lateral offset of the two wheel paths, coh the road's
lateral coherence (:func:`hisride.road.track_coherence`: isotropic, full or
none; 1 on one path, d = 0) and x_j - x_i the longitudinal offset: a rear
wheel on the front wheel's path sees its road (x_f - x_r) / V later,
xi_r(t) = xi_f(t - (x_f - x_r) / V) (wheelbase filtering).  The half-car is
the case of no longitudinal offsets (its numbers do not change).

Response PSDs are S_y = H S H^H (H the exact output FRFs of
:mod:`hisride.car.model`, one row per output, one column per corner); the
outputs are :data:`car_rms_keys` of the car:

* ``bounce_acc_wk`` [m/s^2] (ISO 2631-1 Wk on the heave acceleration),
  ``roll_acc_we``, ``pitch_acc_we`` [rad/s^2] (We), and the unweighted
  ``bounce_acc``, ``roll_acc``, ``pitch_acc`` (the body DOFs the car has);
* ``tyre_force_<corner>`` [N], ``deflection_<corner>`` [m];
* ``point_acc_wk_<name>`` [m/s^2]: the Wk-weighted vertical acceleration at
  each :class:`~hisride.car.params.BodyPoint`, s^2 (z + y theta - x phi).
  The ISO 2631-1 point vibration total value needs the x and y axes too,
  which a vertical model does not have, so it is not formed.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..iso2631 import weighting_abs
from ..ride import adaptive_quad_psd, check_road
from ..road import check_speed, synthesis_grid, temporal_psd, track_coherence
from ..vehicle import check_band, check_freqs_hz
from .mechanics import geometry
from .model import _solve, check_car, output_names, outputs
from .params import Car

__all__ = ["car_rms_keys", "corner_spectral_matrix", "car_response_psd", "car_rms_quadrature",
           "car_rms_table", "corner_profiles", "wheelbase", "filtering_speeds",
           "rms_against_speed"]


def car_rms_keys(car: Car) -> tuple:
    """The RMS outputs of ``car`` in the order of :func:`car_rms_quadrature`."""
    body = [("bounce", "wk")] + ([("roll", "we")] if car.has_roll else []) + \
        ([("pitch", "we")] if car.has_pitch else [])
    keys = [f"{b}_acc_{w}" for b, w in body] + [f"{b}_acc" for b, _ in body]
    keys += [f"tyre_force_{c}" for c in car.corner_names]
    keys += [f"deflection_{c}" for c in car.corner_names]
    keys += [f"point_acc_wk_{p.name}" for p in car.body_points]
    return tuple(keys)


def corner_spectral_matrix(road, car: Car, freqs_hz, speed: float) -> np.ndarray:
    """The road spectral matrix S (n, n_c, n_c) [m^2/Hz] under the corners
    (module docstring), Hermitian positive semi-definite at every frequency."""
    check_road(road)
    check_car(car)
    speed = check_speed(speed)
    f = check_freqs_hz(freqs_hz)
    kappa = f / speed
    g = temporal_psd(road, f, speed)
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    n = x.size
    out = np.empty((f.size, n, n), dtype=complex)
    for i in range(n):
        for j in range(n):
            d = abs(y[i] - y[j])
            coh = np.ones_like(kappa) if d == 0 else track_coherence(road, kappa, d)
            out[:, i, j] = g * coh * np.exp(-2j * np.pi * kappa * (x[j] - x[i]))
    return out


def _output_rows(car: Car, s, t):
    """Rows of the RMS outputs before weighting: the model's outputs plus the
    body points' accelerations."""
    h = outputs(car, s, t)                                     # (n, n_out, n_c)
    if car.body_points:
        n = len(car.corners)
        g = geometry(car, car.body_points)
        pts = s[:, None, None] ** 2 * np.einsum("pb,nbk->npk", g, t[:, n:])
        h = np.concatenate([h, pts], axis=1)
    return h


def car_response_psd(car: Car, road, speed: float, freqs_hz, bound: bool = False) -> dict:
    """One-sided response PSDs {key: (n,)} of :func:`car_rms_keys` [unit^2/Hz].

    ``bound``: instead, sum_jk |h_j| |S_jk| |h_k| (weighted alike), the size of
    the terms whose sum the PSD is; an output cancelled by symmetry (roll on
    identical tracks) has a PSD that is rounding noise against it."""
    check_car(car)
    f = check_freqs_hz(freqs_hz)
    s_xi = corner_spectral_matrix(road, car, f, speed)
    s = 2j * np.pi * f
    h = _output_rows(car, s, _solve(car, s))
    if bound:
        s_y = np.einsum("nij,njk,nik->ni", np.abs(h), np.abs(s_xi), np.abs(h))
    else:
        s_y = np.einsum("nij,njk,nik->ni", h, s_xi, np.conj(h)).real  # H S H^H, diagonal
    names = list(output_names(car)) + [f"point_acc_{p.name}" for p in car.body_points]
    raw = {name: s_y[:, i] for i, name in enumerate(names)}
    wk2, we2 = weighting_abs("Wk", f) ** 2, weighting_abs("We", f) ** 2
    out = {}
    for key in car_rms_keys(car):
        if key.endswith("_acc_wk") and key.startswith("bounce"):
            out[key] = raw["bounce_acc"] * wk2
        elif key.endswith("_acc_we"):
            out[key] = raw[key[:-3]] * we2
        elif key.startswith("point_acc_wk_"):
            out[key] = raw["point_acc_" + key[len("point_acc_wk_"):]] * wk2
        else:
            out[key] = raw[key]
    return out


def car_rms_quadrature(car: Car, road, speed: float, band_hz=(0.0, 20.0), rtol: float = 1e-5,
                       resonances=None) -> dict:
    """RMS {key: value} of :func:`car_rms_keys` by adaptive Gauss-Kronrod
    quadrature of the exact response PSDs over ``band_hz`` (each mean square to
    ``rtol``), in m/s^2, rad/s^2, N and m.

    Parameters
    ----------
    car : Car
    road : Road
    speed : float
        [m/s]
    band_hz : (float, float)
        Finite band [Hz] (default 0-20 Hz).
    rtol : float
        Relative tolerance on each mean square, in [1e-12, 0.1].
    resonances : sequence of float, optional
        Breakpoints [Hz] (default: the car's exact modal frequencies).
    """
    check_car(car)
    check_road(road)
    lo, hi = check_band(band_hz, finite="for quadrature")
    speed = check_speed(speed)
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 1e-12 <= rtol <= 0.1:
        raise ParameterError("rtol", rtol, "must be a number in [1e-12, 0.1]")
    keys = car_rms_keys(car)
    if resonances is None:
        from ..modes.roots import exact_modes
        resonances = [m.f_hz for m in exact_modes(car)]

    def integrand(f):
        psd = car_response_psd(car, road, speed, f)
        return np.column_stack([psd[k] for k in keys])

    bps = [f for f in resonances if math.isfinite(f)] + list(np.linspace(lo, hi, 9)[1:-1])
    # Rounding floor per output: 1e-12 of the terms its PSD sums (a cancelled
    # output converges once its error is below that, not relative to its noise).
    grid = np.linspace(max(lo, 1e-3 * hi), hi, 200)
    terms = car_response_psd(car, road, speed, grid, bound=True)
    dg = np.diff(grid)
    atol = [1e-12 * float(np.sum(0.5 * (terms[k][1:] + terms[k][:-1]) * dg)) for k in keys]
    with np.errstate(all="ignore"):
        # from 0 Hz in f = f_s t^2: the warp of a car on independent tracks
        # (coherence "none") has PSDs growing like f^-1/2 towards 0 Hz
        ms, _ = adaptive_quad_psd(integrand, lo, hi, rtol=rtol, breakpoints=bps, atol=atol)
    out = {k: float(math.sqrt(max(m, 0.0))) if math.isfinite(m) else math.nan
           for k, m in zip(keys, ms)}
    bad = [k for k, val in out.items() if not math.isfinite(val)]
    if bad:
        from ..errors import ModelError
        raise ModelError(f"non-finite RMS of {', '.join(bad)} for {car.name!r} at {speed:g} m/s")
    return out


def car_rms_table(cars: dict, road, speeds, band_hz=(0.0, 20.0), rtol: float = 1e-5,
                  resonances: dict | None = None) -> dict:
    """{car name: {f"{speed:g}": RMS dict}} by :func:`car_rms_quadrature`;
    ``resonances`` {car name: [Hz]} (default: each car's exact modes, found
    once per car, not once per speed)."""
    from ..modes.roots import exact_modes
    from ..ride import check_speeds
    speeds = check_speeds(speeds)
    out = {}
    for name, car in cars.items():
        res = (resonances or {}).get(name)
        if res is None:
            res = [m.f_hz for m in exact_modes(check_car(car))]
        out[name] = {f"{v:g}": car_rms_quadrature(car, road, v, band_hz, rtol, res)
                     for v in speeds}
    return out


def corner_profiles(road, car: Car, speed: float, duration: float, fs: float,
                    rng: np.random.Generator, f_max: float | None = None):
    """Road profiles under every corner in time: one realisation of the Gaussian
    four-wheel road, by spectral synthesis with the cross-spectra of
    :func:`corner_spectral_matrix`.

    On the grid f_k = k / duration (k >= 1, up to ``f_max``, default fs / 2)
    each bin's complex amplitudes are c_k = L_k (z1 - j z2) sqrt(df), L_k L_k^H
    = S(f_k) (from its eigen-decomposition, so rank-deficient matrices, e.g.
    rear wheels on the front wheels' paths, are exact), z1, z2 independent
    standard normal vectors drawn from ``rng``; xi(t) = Re sum_k c_k e^{j 2 pi
    f_k t}.  Each bin then carries the cross-spectrum S(f_k) df, the delays
    between axles included; the record is periodic with period ``duration``.

    Returns
    -------
    t : ndarray (n,)
        Time [s].
    xi, xidot : ndarray (n_corners, n)
        Heights [m] and their rates [m/s], rows in corner order.
    """
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng", rng, "must be a numpy.random.Generator (seeded)")
    check_car(car)
    v = check_speed(speed)
    n, df, k = synthesis_grid(duration, fs, f_max)
    f = k * df
    s_mat = corner_spectral_matrix(road, car, f, v)
    lam, vec = np.linalg.eigh(s_mat)
    fac = vec * np.sqrt(np.clip(lam, 0.0, None))[:, None, :]       # L = U sqrt(Lambda)
    nc = len(car.corners)
    z = rng.standard_normal((f.size, nc)) - 1j * rng.standard_normal((f.size, nc))
    coef = np.einsum("kij,kj->ki", fac, z) * math.sqrt(df)          # (n_f, n_c)
    spec = np.zeros((nc, n // 2 + 1), dtype=complex)
    spec[:, k] = coef.T * n / 2                   # irfft: x = Re sum c e^{j w t}
    xi = np.fft.irfft(spec, n, axis=1)
    xidot = np.fft.irfft(spec * 2j * np.pi * np.arange(spec.shape[1]) * df, n, axis=1)
    return np.arange(n) / fs, xi, xidot


def wheelbase(car: Car) -> float:
    """Distance between the frontmost and the rearmost corners [m]."""
    x = [c.x for c in car.corners]
    return float(max(x) - min(x))


def filtering_speeds(car: Car, modes, speed_range=(2.0, 40.0)) -> dict:
    """Speeds [m/s] at which wheelbase filtering removes a body mode's input.

    With wheelbase L the front and rear inputs at frequency f are in phase when
    f L / V is an integer and in anti-phase at half-integers: the heave input
    vanishes at V = f_bounce L / (k + 1/2), the pitch input at V = f_pitch L / k
    (k >= 1), f the mode's natural frequency.  Returns {"bounce": [..],
    "pitch": [..]} within ``speed_range``.
    """
    length = wheelbase(car)
    lo, hi = speed_range
    out = {}
    for label, offset in (("bounce", 0.5), ("pitch", 0.0)):
        if label not in getattr(modes, "labels", ()) or length == 0:
            out[label] = []
            continue
        f = modes[label].f_hz
        vals = [f * length / (k + offset) for k in range(0 if offset else 1, 200)]
        out[label] = sorted(v for v in vals if lo <= v <= hi)
    return out


def rms_against_speed(cars: dict, road, speeds, band_hz=(0.0, 20.0), keys=None,
                      resonances: dict | None = None, rtol: float = 1e-4) -> dict:
    """{car: {key: ndarray over speeds}} by :func:`car_rms_quadrature` (for the
    wheelbase-filtering figure); ``resonances`` {car: [Hz]} saves the mode search."""
    out = {}
    for name, car in cars.items():
        res = None if resonances is None else resonances.get(name)
        rows = [car_rms_quadrature(car, road, v, band_hz, rtol, resonances=res) for v in speeds]
        want = keys if keys is not None else rows[0].keys()
        out[name] = {k: np.array([r[k] for r in rows]) for k in want}
    return out
