"""Modes of the half-cars and the 'equivalent' conventional cars.

* :mod:`~hisride.modes.identify`: which root is which mode (modal participation);
* :mod:`~hisride.modes.roots`: exact roots of det D(s) and LTI poles;
* :mod:`~hisride.modes.equivalents`: the equivalent conventional cars and the fleet.
"""

from .equivalents import EQUIVALENTS, Equivalent, Fleet, equivalent, equivalents, fleet
from .identify import MODE_LABELS, Mode, Modes, assign, participation, peaks
from .roots import (conventional_modes, exact_modes, exact_residues, lti_modes,
                    lti_residues)

__all__ = ["MODE_LABELS", "EQUIVALENTS", "Mode", "Modes", "Equivalent", "Fleet",
           "participation", "peaks", "assign", "conventional_modes", "exact_modes",
           "exact_residues", "lti_modes", "lti_residues", "equivalent", "equivalents", "fleet"]
