"""hisride: ride and handling analysis of vehicles with hydraulically interconnected suspensions.

The public API, re-exported here:

* parameters: :class:`Vehicle` (the roll-plane half-car) and its parts,
  :func:`typical`, :func:`load_vehicle`, :func:`save_vehicle`; :class:`Car`
  (any corners, anti-roll bars, hydraulic networks of any shape),
  :func:`preset`, :func:`from_vehicle`;
* full cars: :func:`exact_modes` and :func:`car_fleet` (equivalents),
  :func:`stiffness` (bounce / pitch / roll / warp), :mod:`hisride.car.model`
  (exact FRFs);
* exact model: :func:`frf` (displacement FRFs, eq. 5), :func:`output_frf`
  (accelerations, tyre forces, deflections, eqs. 6-8);
* modes: :func:`exact_modes`, :func:`equivalent`, :func:`fleet`;
* state space: :func:`lti` (the car as a named-signal ``control.StateSpace``,
  its pipe-model order chosen by :func:`lti_order` to meet 1 % / 1 deg),
  :func:`lti_modes`, and ``frf(..., method="ss")``;
* ride: :class:`Road`, :func:`response_psd`, :func:`rms_quadrature`,
  :func:`ride_system` + :func:`rms_h2`, :func:`rms_table`, :func:`simulate`,
  and the ISO 2631-1 :func:`weighting`.

Subpackages, imported by name: :mod:`hisride.handling` (roll gradient, load
transfer, the yaw-roll model, the ride-handling trade-off),
:mod:`hisride.sweep` (batched evaluation, sweeps and NSGA-II on Dask; the
``sweep`` extra), :mod:`hisride.nonlinear` (orifice valves, the gas law and
stroke-dependent chambers in the time domain).

>>> import hisride
>>> car = hisride.typical()
>>> modes = hisride.exact_modes(car)
>>> modes.roll.f_hz > modes.bounce.f_hz
True
"""

__version__ = "0.1.0"

from .errors import ConvergenceError, HisrideError, ModelError, ParameterError
from .io import load_vehicle, save_vehicle, typical, vehicle_to_toml
from .modes import (Equivalent, Fleet, Mode, Modes, equivalent, equivalents, exact_modes,
                    fleet)
from .params import (Accumulator, Body, Branch, Circuit, Corner, Cylinder, Fluid,
                     Hydraulics, Pipe, Port, Valve, Vehicle)
from .vehicle import OUTPUTS, frf, output_frf
from .statespace import ROAD_INPUTS, lti
from .order import AccuracyWarning, LtiOrder, lti_order
from .reduce import reduction
from .modes import lti_modes
from .road import Road
from .ride import RMS_KEYS, response_psd, rms_h2, rms_quadrature, rms_table, ride_system, simulate
from .iso2631 import weighting
from . import controllers
from .controllers import ClosedLoopRMS, closed_loop_rms
from . import car
from .car import (AntiRollBar, Car, CarBody, CarCorner, CarHydraulics, Edge, Network, Tap,
                  from_vehicle)
from .car.io import PRESETS, preset
from .car.stiffness import stiffness
from .modes.car_fleet import CarFleet, car_fleet

__all__ = [
    "__version__", "HisrideError", "ParameterError", "ConvergenceError", "ModelError",
    "load_vehicle", "save_vehicle", "typical", "vehicle_to_toml",
    "Vehicle", "Body", "Corner", "Fluid", "Cylinder", "Valve", "Pipe", "Accumulator",
    "Branch", "Port", "Circuit", "Hydraulics",
    "frf", "output_frf", "OUTPUTS", "lti", "ROAD_INPUTS", "lti_modes",
    "AccuracyWarning", "LtiOrder", "lti_order", "reduction",
    "Road", "RMS_KEYS", "response_psd", "rms_quadrature", "rms_h2", "rms_table", "ride_system",
    "simulate", "weighting", "controllers", "ClosedLoopRMS", "closed_loop_rms",
    "Mode", "Modes", "Equivalent", "Fleet", "exact_modes", "equivalent", "equivalents", "fleet",
    "car", "Car", "CarBody", "CarCorner", "AntiRollBar", "CarHydraulics", "Network", "Edge",
    "Tap", "from_vehicle", "PRESETS", "preset", "stiffness", "CarFleet", "car_fleet",
]
