"""Exception types of rvhmpc; each message names the offending field and the fix."""

from __future__ import annotations

__all__ = ["ConfigError", "InfeasibleSetError", "TubeCertificateError", "RvhmpcError"]


class RvhmpcError(Exception):
    """Base class of every error raised on purpose by rvhmpc."""


class ConfigError(RvhmpcError, ValueError):
    """A configuration field is missing, of the wrong type or out of range."""


class InfeasibleSetError(RvhmpcError, ValueError):
    """A tightened constraint set (X - E or U - K E) is empty."""


class TubeCertificateError(RvhmpcError):
    """A tube failed its robust-positive-invariance certificate."""
