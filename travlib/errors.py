"""Exceptions of travlib.

Every error a user can cause (a bad file, a bad flag, a map too small) is a
:class:`TravlibError`; the command line prints its message on one line and
exits with status 2, with no traceback. :func:`require_positive` and :func:`comma_floats` check
what users type.
"""

import math
import numbers


class TravlibError(Exception):
    """Base class of the errors that a user's input can cause."""


class HeightmapError(TravlibError, ValueError):
    """A heightmap cannot be read or is not usable (bad file, scale, size, no data)."""


class CacheError(TravlibError):
    """A cached artifact does not match what the caller asked for."""


class ModelError(TravlibError):
    """A model file is not a model, or a model does not fit the robot, patch or data it is used with."""


def require_positive(value, what: str, *, unit: str = "", error: type[TravlibError] = TravlibError,
                     integer: bool = False, allow_zero: bool = False):
    """``value`` if it is a finite positive number (an integer with ``integer``, or zero with
    ``allow_zero``), else ``error`` naming ``what``: the one "must be positive" check of travlib.

    ``what`` names the value as a user knows it (``"RunConfig.speed_mps"``, ``"stride"``);
    ``unit`` is appended to the value in the message.
    """
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value >= 0 if allow_zero else value > 0) and (not integer or value == int(value))
    if not ok:
        kind = "a positive integer" if integer else ">= 0" if allow_zero else "positive"
        raise error(f"{what} must be {kind}, got {value}{' ' + unit if unit else ''}")
    return value


def comma_floats(text: str, what: str, n: int | None = None) -> tuple[float, ...]:
    """``"1,-2.5,0"`` as finite floats; ``n``: exactly that many. Anything else is a one-line
    :class:`TravlibError` naming ``what`` (the flag)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or (n is not None and len(values) != n) or not all(math.isfinite(v) for v in values):
        count = "" if n is None else f"{n} "
        raise TravlibError(f"{what} must be {count}comma-separated numbers, got {text!r}")
    return values
