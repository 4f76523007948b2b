"""Handling: roll under lateral acceleration, load transfer, a yaw-roll model
and the ride-handling trade-off (the body-load model of
:mod:`hisride.car.loads`)."""

from .static import HandlingTable, as_car, handling_table
from .roll import RollResponse, roll_frf, roll_response
from .yaw import (SplitStudy, SteerResponse, axle_cornering_stiffness, split_study, step_steer,
                  understeer_gradient, yaw_roll_lti)
from .tradeoff import Tradeoff, pareto_mask, tradeoff

__all__ = ["HandlingTable", "as_car", "handling_table", "RollResponse", "roll_frf", "roll_response",
           "SteerResponse", "axle_cornering_stiffness", "step_steer", "understeer_gradient",
           "yaw_roll_lti", "SplitStudy", "split_study", "Tradeoff", "pareto_mask", "tradeoff"]
