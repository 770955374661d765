"""The sweep's user errors."""

from __future__ import annotations

from ..core.errors import PhsBlocksError


class SweepError(PhsBlocksError):
    """A sweep that cannot run: a name that sets nothing, malformed values, no cluster.

    ``path`` names the offending parameter (as the user wrote it) or option.
    """
