"""Errors of the point-cloud pipeline: why a part was not found."""

from __future__ import annotations

import enum

from perception.errors import PerceptionError


class NotFoundCause(enum.Enum):
    """Why :class:`~perception.pointcloud.locate.PartLocator` returned no pose."""

    NO_POINTS = "no_points"  #: too few valid depth pixels (in the region of interest)
    NO_PLANE = "no_plane"  #: no table plane with enough support
    NO_CLUSTER = "no_cluster"  #: nothing left above the table, or only specks
    NO_CANDIDATE = "no_candidate"  #: no cluster of the model's size
    VERIFICATION = "verification"  #: the best aligned hypothesis does not explain the cluster


class PartNotFound(PerceptionError):
    """The part was not found; ``cause`` says at which step, ``detail`` gives the numbers.

    Attributes:
        cause: one :class:`NotFoundCause`.
        detail: a sentence with the measured figure and the threshold.
    """

    def __init__(self, cause: NotFoundCause, detail: str) -> None:
        super().__init__(f"part not found ({cause.value}): {detail}")
        self.cause = cause
        self.detail = detail

    def __reduce__(self) -> tuple[type[PartNotFound], tuple[NotFoundCause, str]]:
        """Pickled with its cause and detail (it may cross a process boundary)."""
        return (type(self), (self.cause, self.detail))
