"""The static handling table: roll gradient, axle roll stiffness and lateral
load transfer of a car in a steady turn.

For a steady lateral acceleration a_y the loaded model
(:mod:`hisride.car.loads`) settles to D_L(0) Y = Q a_y.  From it:

* roll gradient theta / a_y [deg/g], the body's roll relative to the ground
  (tyres included); for a conventional car with rigid tyres it is
  m_s h_r / (K_roll - m_s g h_r) (tested);
* the lateral load transfer of axle a, Delta F_a = (F_right - F_left) / 2
  per g [N/g], of which (m_s,a h_rc,a + sum m_u h_u) / T_a per unit a_y is
  geometric (through the links and the wheels: roll centre and unsprung
  parts) and the rest elastic (through the springs, HIS and bars);
* the axle's roll stiffness K_a = T_a Delta F_a,elastic / theta_a [N m/rad],
  theta_a = (e_left - e_right) / T_a the suspension's roll angle at that
  axle: the roll moment the axle's suspension carries per radian in the
  turn's own deformation (with an HIS the circuits' coupling between the
  axles is in it);
* the front share of the lateral load transfer, Delta F_front /
  (Delta F_front + Delta F_rear) [-], geometric and unsprung parts included
  (Milliken's lateral load transfer distribution).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..car.loads import GRAVITY, body_loads, static_response
from ..car.params import Car, from_vehicle
from ..errors import ParameterError
from ..params import Vehicle

__all__ = ["HandlingTable", "as_car", "handling_table", "axle_table"]


def as_car(v) -> Car:
    """``v`` as a :class:`~hisride.car.Car` (a half-car Vehicle is converted)."""
    if isinstance(v, Vehicle):
        return from_vehicle(v)
    if isinstance(v, Car):
        return v
    raise ParameterError("vehicle", v, "must be a hisride Vehicle or Car")


@dataclass(frozen=True)
class HandlingTable:
    """Static handling of one car (module docstring); per-axle entries are
    keyed by axle name ("axle", or "front" and "rear").

    Attributes
    ----------
    roll_gradient_deg_per_g : float
    roll_stiffness : dict of float      [N m/rad] per axle
    load_transfer_per_g : dict of float [N/g] per axle
    geometric_transfer_per_g : dict of float [N/g] per axle (roll centre + unsprung)
    front_load_transfer_share : float or None (None with one axle)
    warp_stiffness : float or None      [N/m] (:func:`hisride.car.stiffness.stiffness`)
    """

    roll_gradient_deg_per_g: float
    roll_stiffness: dict
    load_transfer_per_g: dict
    geometric_transfer_per_g: dict
    front_load_transfer_share: float | None
    warp_stiffness: float | None

    def as_dict(self) -> dict:
        """The JSON layout of ``hisride handling``: a full car gives
        ``roll_gradient_deg_per_g, roll_stiffness_front, roll_stiffness_rear,
        front_load_transfer_share, warp_stiffness`` (then the load transfers
        ``load_transfer_<axle>_per_g``); a roll-plane half-car
        ``roll_gradient_deg_per_g, roll_stiffness, load_transfer_per_g``."""
        if self.front_load_transfer_share is None:
            (k,), (t,) = self.roll_stiffness.values(), self.load_transfer_per_g.values()
            return {"roll_gradient_deg_per_g": self.roll_gradient_deg_per_g,
                    "roll_stiffness": k, "load_transfer_per_g": t}
        out = {"roll_gradient_deg_per_g": self.roll_gradient_deg_per_g}
        out.update({f"roll_stiffness_{a}": k for a, k in self.roll_stiffness.items()})
        out["front_load_transfer_share"] = self.front_load_transfer_share
        if self.warp_stiffness is not None:
            out["warp_stiffness"] = self.warp_stiffness
        out.update({f"load_transfer_{a}_per_g": t for a, t in self.load_transfer_per_g.items()})
        return out


def axle_table(car: Car) -> dict:
    """Per unit a_y [1 m/s^2]: the static roll angle [rad] and per axle the
    load transfer, its geometric part [N] and the suspension roll angle [rad]."""
    loads = body_loads(car)
    r = static_response(car, loads)
    nc = len(car.corners)
    theta = r["dofs"][nc + 1, 0]
    q = loads.forcing[:, 0]
    out = {"theta": theta, "axles": {}}
    for k, a in enumerate(loads.axles):
        if len(a.corners) != 2:
            continue
        left, right = a.corners
        out["axles"][a.name] = {
            "transfer": r["load_transfer"][k, 0], "geometric": q[left],
            "suspension_roll": (r["deflection"][left, 0] - r["deflection"][right, 0]) / a.track,
            "track": a.track}
    return out


def handling_table(v) -> HandlingTable:
    """The :class:`HandlingTable` of ``v`` (a half-car Vehicle or a Car with
    corners spread laterally and ``body.cg_height`` given).

    Raises
    ------
    ParameterError
        Without ``body.cg_height``, or for a car with no roll DOF.
    ModelError
        When the car is statically unstable under gravity.
    """
    car = as_car(v)
    if not car.has_roll:
        raise ParameterError("Car.corners", car.corner_names,
                             "must be spread laterally for a roll-handling table")
    t = axle_table(car)
    stiff, transfer, geometric = {}, {}, {}
    for name, a in t["axles"].items():
        elastic = a["transfer"] - a["geometric"]
        stiff[name] = float(a["track"] * elastic / a["suspension_roll"])
        transfer[name] = float(a["transfer"] * GRAVITY)
        geometric[name] = float(a["geometric"] * GRAVITY)
    share = None
    if set(transfer) == {"front", "rear"}:
        share = transfer["front"] / (transfer["front"] + transfer["rear"])
    warp = None
    if car.has_pitch:
        from ..car.stiffness import stiffness
        warp = stiffness(car).get("warp")
    return HandlingTable(float(np.degrees(t["theta"]) * GRAVITY), stiff, transfer, geometric,
                         share, None if warp is None else float(warp))
