"""The typed error every reader raises, with a kind the HTTP layer maps to a status code."""

from __future__ import annotations

from typing import Literal

ErrorKind = Literal["unsupported_format", "malformed", "invalid_points", "too_many_points", "invalid_labels"]


class PointCloudError(ValueError):
    """A point cloud (or label file) that cannot be used, and a message saying how to fix it.

    ``kind``: ``unsupported_format`` (not PLY/NPY/NPZ/text), ``malformed`` (truncated, lying
    header, bad tokens), ``invalid_points`` (NaN/Inf, wrong shape, too few), ``too_many_points``
    (over the caller's limit) or ``invalid_labels``.
    """

    def __init__(self, kind: ErrorKind, message: str) -> None:
        super().__init__(message)
        self.kind: ErrorKind = kind
        self.message = message
