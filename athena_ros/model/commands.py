"""What a step is told and what it reports back: :class:`SurfaceCommand` and :class:`Event`.

Kept apart from engine.py so that the engine's helpers (payout.py, geometry_update.py) can use
them without importing the engine (test_architecture: no import cycles); ``engine`` re-exports
both.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, kw_only=True)
class SurfaceCommand:
    """What the surface does during one step (SI).

    ``velocity`` (m/s, + into the hole) is integrated by the engine;
    ``position`` (m, + into the hole) is the depth-counter change since t = 0;
    neither: the surface is held where it is.  ``rotary_speed`` (rad/s, +
    clockwise from above); None: the surface is held in rotation.
    """

    velocity: float | None = None
    position: float | None = None
    rotary_speed: float | None = None


@dataclass(frozen=True, kw_only=True)
class Event:
    """A discrete change the step detected: jar fire/impact/re-cock, top-drive switch, bottom release."""

    time: float
    kind: str
    detail: str
