"""Typed exceptions and warnings of graspkit.

Every error is a :class:`GraspkitError`, which is a :class:`ValueError`, so callers that
already catch ``ValueError`` keep working.  Messages name the bad value and what is valid.
"""

from __future__ import annotations

import contextlib
import warnings
from contextvars import ContextVar
from typing import Iterator

__all__ = [
    "GraspkitError",
    "InvalidCloudError",
    "EmptyCloudError",
    "CloudFormatError",
    "InvalidParameterError",
    "InvalidPoseError",
    "UnknownMethodError",
    "UnknownGripperError",
    "UnknownItemError",
    "MissingDependencyError",
    "ModelFileError",
    "GraspkitWarning",
    "UnitsWarning",
    "ExtraDataWarning",
    "FrameWarning",
    "warn_once",
    "warnings_once_per_call",
]


class GraspkitError(ValueError):
    """Base class of every graspkit error."""


class InvalidCloudError(GraspkitError):
    """Points that are not a usable ``(N, 3)`` finite float array."""


class EmptyCloudError(InvalidCloudError):
    """A cloud with no (finite) points, or fewer than a stage needs."""


class CloudFormatError(GraspkitError):
    """A point-cloud or image file that is truncated, corrupt or of an unsupported format."""


class InvalidParameterError(GraspkitError):
    """A parameter outside its valid range."""


class InvalidPoseError(GraspkitError):
    """A transform or rotation that is not a proper rigid transform."""


class UnknownMethodError(GraspkitError):
    """A planner or estimator name that graspkit does not provide."""


class UnknownGripperError(GraspkitError):
    """A gripper name that graspkit does not know."""


class UnknownItemError(GraspkitError):
    """An item name missing from the item catalog."""


class ModelFileError(GraspkitError):
    """A trained-model file that is missing, malformed or of the wrong version."""


class MissingDependencyError(GraspkitError, ImportError):
    """An optional dependency that the requested feature needs is not installed."""


class GraspkitWarning(UserWarning):
    """Base class of graspkit warnings."""


class UnitsWarning(GraspkitWarning):
    """Coordinates that look like millimetres where metres are expected."""


class ExtraDataWarning(GraspkitWarning):
    """A file whose data holds more rows than its header declares (the extra rows are ignored)."""


class FrameWarning(GraspkitWarning):
    """A cloud whose frame looks different from the one assumed (e.g. camera-framed with ``up = z``)."""


# Warning categories already issued in the current call (None outside a call).  A context
# variable, so that concurrent calls in other threads keep their own record.
_ISSUED: ContextVar[set[type[Warning]] | None] = ContextVar("graspkit_issued_warnings", default=None)


@contextlib.contextmanager
def warnings_once_per_call() -> Iterator[None]:
    """Within the block, :func:`warn_once` issues each warning category at most once.

    Nested blocks share the outermost record (one public call = one record).
    """
    token = _ISSUED.set(set()) if _ISSUED.get() is None else None
    try:
        yield
    finally:
        if token is not None:
            _ISSUED.reset(token)


def warn_once(message: str, category: type[Warning], stacklevel: int = 1) -> None:
    """:func:`warnings.warn`, but at most once per category inside :func:`warnings_once_per_call`.

    Parameters
    ----------
    message : str
    category : Warning subclass
    stacklevel : int
        As for :func:`warnings.warn`, counted from the caller of this function.
    """
    issued = _ISSUED.get()
    if issued is not None:
        if category in issued:
            return
        issued.add(category)
    warnings.warn(message, category, stacklevel=stacklevel + 1)
