"""Nonlinear time-domain model of the HIS half-car (issue 15).

:class:`NonlinearModel` is the right-hand side x' = f(x, u) with its analytic
Jacobian: the mechanics and network of :func:`hisride.lti`, with orifice
valves, the polytropic gas law of precharged accumulators and
stroke-dependent chambers; :meth:`NonlinearModel.nlsys` is a python-control
``nlsys`` of it.  :func:`simulate` integrates it with a stiff solver on a
road input (:mod:`hisride.nonlinear.inputs`: sine dwells, the seeded
two-track road profiles, half-sine bumps and potholes) and, for
``NonlinearModel(v, lateral=True)``, a step or ramp of lateral acceleration
(:class:`LateralStep`).  The default integrator is compiled
(:mod:`hisride.nonlinear.fast`: numba, a fixed-step L-stable SDIRK method);
scipy's Radau is the reference.

On random roads: :func:`equivalent_linear` replaces each orifice by its
statistical linearisation (:mod:`hisride.nonlinear.equivalent`),
:func:`ride_record` drives a car over a seeded road by the nonlinear, linear
or equivalent-linear model (``hisride simulate``), and :func:`validity_map`
says where the linear answers hold (:mod:`hisride.nonlinear.validity`).
"""

from .equivalent import EquivalentLinear, equivalent_linear, equivalent_rms_table, flow_rms
from .inputs import (Bump, LateralInput, LateralStep, ProfileInput, RoadInput, Shifted,
                     SineInput, Sum, random_road)
from .model import LATERAL_INPUT, ROAD_INPUTS, NonlinearModel, example_car, linearised
from .record import MODELS, RideRecord, parse_event, ride_record
from .simulate import NonlinearResult, simulate
from .validity import MAP_KEYS, ValidityMap, validity_map

__all__ = ["NonlinearModel", "example_car", "linearised", "ROAD_INPUTS", "RoadInput",
           "SineInput", "ProfileInput", "Bump", "Shifted", "Sum", "random_road", "simulate",
           "NonlinearResult", "EquivalentLinear", "equivalent_linear", "equivalent_rms_table",
           "flow_rms", "RideRecord", "ride_record", "parse_event", "MODELS", "ValidityMap",
           "validity_map", "MAP_KEYS", "LateralInput", "LateralStep", "LATERAL_INPUT"]
