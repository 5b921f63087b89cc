"""Things every reader shares."""

from __future__ import annotations

__all__ = ["FormatWarning"]


class FormatWarning(UserWarning):
    """A file was read with a quirk handled (frame-count mismatch, short data, unnamed columns...)."""
