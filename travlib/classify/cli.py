"""Command line of :mod:`travlib.classify` (commands added as the stage lands)."""

from __future__ import annotations


def register(subparsers) -> None:
    """Add this stage's commands (none yet)."""
