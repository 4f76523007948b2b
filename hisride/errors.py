"""hisride's exception classes.

Every error hisride raises on purpose is a :class:`HisrideError`; the ones
caused by bad input are also the matching built-in (``ParameterError`` is a
``ValueError``), so ``except ValueError`` keeps working for callers who do
not know hisride.
"""

from __future__ import annotations

import reprlib

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 80
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = 6


def _short(value) -> str:
    """repr of ``value``, cut to about 80 characters (an error is one line)."""
    try:
        return _REPR.repr(value)
    except Exception:   # repr itself may fail (an int of > 4300 digits)
        return f"<{type(value).__name__}>"

__all__ = ["HisrideError", "ParameterError", "ConvergenceError", "ModelError"]


class HisrideError(Exception):
    """Base class of every exception hisride raises deliberately."""


class ParameterError(HisrideError, ValueError):
    """A parameter is missing, of the wrong type or out of its allowed range.

    Parameters
    ----------
    field : str
        Dotted path of the offending field, e.g. ``"body.mass"``.
    value : object
        The value that was given.
    allowed : str
        What would have been accepted, e.g. ``"a finite number > 0 [kg]"``.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {_short(value)}: {allowed}")

    def within(self, prefix: str) -> "ParameterError":
        """The same error with ``prefix`` prepended to the field path."""
        return ParameterError(f"{prefix}.{self.field}" if prefix else self.field,
                              self.value, self.allowed)


class ConvergenceError(HisrideError, ArithmeticError):
    """An iteration (root search, equivalent-car fit) did not converge."""


class ModelError(HisrideError, ArithmeticError):
    """A model is unusable for the requested analysis (unstable, improper, ...)."""
