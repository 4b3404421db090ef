"""`egm slam` and `egm eval`."""

from __future__ import annotations


def register(sub) -> None:  # filled in with the SLAM work
    pass
