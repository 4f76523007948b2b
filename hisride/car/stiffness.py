"""What a suspension resists: the bounce / pitch / roll / warp stiffness of a car.

Body stiffness (heave ``bounce`` [N/m], ``roll`` and ``pitch`` [N m/rad]):
a static generalised force f on one body coordinate q (heave force, roll or
pitch moment about the CG), the road held still, the wheels on their tyres
and every other coordinate free to settle; the stiffness is f over the
resulting motion of q,

    k_q(s) = 1 / [D(s)^-1]_qq,

at s = 0 for the table, at s = j omega for the dynamic stiffness.

Warp (articulation) stiffness [N/m]: the road under the corners of one
diagonal raised by u and under the other lowered by u (pattern w_i = +-1,
+1 at front-left/rear-right), the body free to settle; the generalised force
conjugate to u (the tyre forces weighted by w) per unit u,

    k_w(s) = w^T S(s) w,    S(s) = F(s) - F(s)^T [D(s)^-1]_ww F(s),

with F = diag(k_t + s c_t) and [D^-1]_ww the wheel block.  Tyres count in
series in every entry, so a very stiff suspension tends to the tyres' own
stiffness.  A half-car has only ``bounce`` and ``roll``; a warp pattern needs
corners on both sides of both axes.
"""

from __future__ import annotations

import numpy as np

from .model import check_car, dynamic_stiffness, road_forcing
from .params import Car

__all__ = ["STIFFNESS_UNITS", "warp_pattern", "stiffness", "dynamic_stiffness_table"]

#: Units of the entries of :func:`stiffness`.
STIFFNESS_UNITS = {"bounce": "N/m", "pitch": "N m/rad", "roll": "N m/rad", "warp": "N/m"}


def warp_pattern(car: Car) -> np.ndarray | None:
    """w_i = sign(x_i - mean x) sign(y_i - mean y), or None when a corner lies
    on an axis of symmetry or the car lacks roll or pitch."""
    if not (car.has_roll and car.has_pitch):
        return None
    x = np.array([c.x for c in car.corners])
    y = np.array([c.y for c in car.corners])
    w = np.sign(x - x.mean()) * np.sign(y - y.mean())
    if np.any(w == 0) or abs(w.sum()) > 0:
        return None
    return w


def _table(car: Car, s) -> dict:
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    d = dynamic_stiffness(car, s)
    comp = np.linalg.inv(d)
    n = len(car.corners)
    names = {"z": "bounce", "theta": "roll", "phi": "pitch"}
    out = {}
    for i, dof in enumerate(car.body_dofs):
        out[names[dof]] = 1.0 / comp[:, n + i, n + i]
    w = warp_pattern(car)
    if w is not None:
        f = road_forcing(car, s)[:, :n]
        sm = f - np.einsum("nji,njk,nkl->nil", f, comp[:, :n, :n], f)
        out["warp"] = np.einsum("i,nij,j->n", w, sm, w)
    order = ("bounce", "pitch", "roll", "warp")
    return {k: out[k] for k in order if k in out}


def stiffness(car) -> dict:
    """The static stiffness table {"bounce", "pitch", "roll", "warp"} (those the
    car has), in :data:`STIFFNESS_UNITS`; a half-car :class:`~hisride.Vehicle`
    is read as its two-corner :class:`Car`.

    Examples
    --------
    >>> import hisride
    >>> k = hisride.stiffness(hisride.preset("full_car_roll_his"))
    >>> sorted(k)
    ['bounce', 'pitch', 'roll', 'warp']
    >>> sorted(hisride.stiffness(hisride.typical()))
    ['bounce', 'roll']
    """
    car = _as_car(car)
    return {k: float(v[0].real) for k, v in _table(car, [0.0]).items()}


def dynamic_stiffness_table(car, freqs_hz) -> dict:
    """|k(j omega)| of each entry of :func:`stiffness` over ``freqs_hz`` [Hz];
    arrays of shape (n_freq,) in :data:`STIFFNESS_UNITS`."""
    from ..vehicle import check_freqs_hz
    car = _as_car(car)
    s = 2j * np.pi * check_freqs_hz(freqs_hz)
    return {k: np.abs(v) for k, v in _table(car, s).items()}


def _as_car(car) -> Car:
    from ..params import Vehicle
    from .params import from_vehicle
    if isinstance(car, Vehicle):
        return from_vehicle(car)
    return check_car(car)
