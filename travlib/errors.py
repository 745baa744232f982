"""Exceptions of travlib.

Every error a user can cause (a bad file, a bad flag, a map too small) is a
:class:`TravlibError`; the command line prints its message on one line and
exits with status 2, with no traceback.
"""


class TravlibError(Exception):
    """Base class of the errors that a user's input can cause."""


class HeightmapError(TravlibError, ValueError):
    """A heightmap cannot be read or is not usable (bad file, scale, size, no data)."""


class CacheError(TravlibError):
    """A cached artifact does not match what the caller asked for."""


class ModelError(TravlibError):
    """A model file is not a model, or a model does not fit the robot, patch or data it is used with."""
