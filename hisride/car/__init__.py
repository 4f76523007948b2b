"""The general vehicle: any set of corners, anti-roll bars and hydraulic
networks of any shape (the half-car of the first wave is the two-corner case)."""

from .params import (AntiRollBar, Car, CarBody, CarCorner, CarHydraulics, Edge, Network, Tap,
                     from_vehicle)

__all__ = ["AntiRollBar", "Car", "CarBody", "CarCorner", "CarHydraulics", "Edge", "Network",
           "Tap", "from_vehicle"]
