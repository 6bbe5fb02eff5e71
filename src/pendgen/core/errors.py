"""Errors that the CLI turns into one clear line and an exit code (see the contract)."""

from __future__ import annotations

__all__ = ["PendgenError", "InputError", "ArtifactError"]


class PendgenError(Exception):
    """Base class; ``exit_code`` is what the CLI exits with."""

    exit_code = 2


class InputError(PendgenError, ValueError):
    """Bad usage or bad input: unknown name, unreadable or invalid file (exit 2)."""

    exit_code = 2


class ArtifactError(PendgenError, RuntimeError):
    """Stale, missing or corrupt ``generated/`` artifacts (exit 2); says ``make regenerate``."""

    exit_code = 2
