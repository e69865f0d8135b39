"""Errors raised by the solver: one root, one subclass per diagnosable problem.

Every error names what is wrong (photo, point, parameter) so that a user can fix the
block; no ``LinAlgError`` and no NaNs leave the solver.
"""

from __future__ import annotations


class SolverError(Exception):
    """Root of every error raised by :mod:`solver`."""


class ConfigError(SolverError):
    """An adjustment configuration that cannot be used (unknown key, bad value)."""


class BlockError(SolverError):
    """A block whose data cannot be adjusted as given (missing approximations, bad indices)."""


class DatumDefectError(SolverError):
    """The datum is not defined: too few control points and no usable GNSS centres."""


class WeakPhotoError(SolverError):
    """Photos whose orientation is not determined (too few image points, no GNSS/IMU).

    ``photos`` holds their ids.
    """

    def __init__(self, message: str, photos: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.photos = photos


class UndeterminableParameterError(SolverError):
    """Parameters that the observations do not determine (singular normal equations).

    ``parameters`` holds their names, e.g. ``"ap[RC30].a3"`` or ``"eo[1042].kappa"``.
    """

    def __init__(self, message: str, parameters: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.parameters = parameters


class NotConvergedError(SolverError):
    """The iterations diverged or produced non-finite values."""
