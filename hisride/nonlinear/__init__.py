"""Nonlinear time-domain model of the HIS half-car (issue 15).

:class:`NonlinearModel` is the right-hand side x' = f(x, u) with its analytic
Jacobian: the mechanics and network of :func:`hisride.lti`, with orifice
valves, the polytropic gas law of precharged accumulators and
stroke-dependent chambers; :meth:`NonlinearModel.nlsys` is a python-control
``nlsys`` of it.  :func:`simulate` integrates it with a stiff solver on a
road input (:mod:`hisride.nonlinear.inputs`: sine dwells, the seeded
two-track road profiles, half-sine bumps and potholes).
"""

from .inputs import Bump, ProfileInput, RoadInput, SineInput, Sum, random_road
from .model import ROAD_INPUTS, NonlinearModel, example_car
from .simulate import NonlinearResult, simulate

__all__ = ["NonlinearModel", "example_car", "ROAD_INPUTS", "RoadInput", "SineInput",
           "ProfileInput", "Bump", "Sum", "random_road", "simulate", "NonlinearResult"]
