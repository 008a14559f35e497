"""Typed exceptions and warnings of graspkit.

Every error is a :class:`GraspkitError`, which is a :class:`ValueError`, so callers that
already catch ``ValueError`` keep working.  Messages name the bad value and what is valid.
"""

from __future__ import annotations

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
    "FrameWarning",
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


class FrameWarning(GraspkitWarning):
    """A cloud whose frame looks different from the one assumed (e.g. camera-framed with ``up = z``)."""
