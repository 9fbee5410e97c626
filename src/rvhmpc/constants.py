"""Physical constants shared by every layer (written once)."""

from __future__ import annotations

__all__ = ["GRAVITY"]

#: Standard gravity [m/s^2]; equal to the value hard-coded in RotorPy's ``Multirotor``, so the linear
#: models, the controller and the RotorPy plant share one g.
GRAVITY = 9.81
