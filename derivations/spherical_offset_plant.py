"""Full off-centre spherical plant: ``spherical_offset`` driven by the three motors.

This is what the ``spherical-offset`` closed loop is simulated on: the model of
``spherical_offset`` (same coordinates, conventions and parameters) with the omni robot's
wheels and motor back-EMF as its drive, ``u = [u1, u2, u3]``; ``p`` adds Lc, Rw, Kt, Ra, n.
"""

from __future__ import annotations

from . import spherical_offset

__all__ = ["model"]


def model(drive: str = "voltages") -> dict:
    """The off-centre plant, q = [x, y, phi, alpha, beta] (see ``spherical_offset``)."""
    out = spherical_offset.model(drive)
    out["doc"] = __doc__ + "\n" + spherical_offset.__doc__
    return out
