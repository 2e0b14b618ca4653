"""What a step is told and what it reports back: :class:`SurfaceCommand` and :class:`Event`.

Kept apart from engine.py so that the engine's helpers (payout.py, geometry_update.py) can use
them without importing the engine (test_architecture: no import cycles); ``engine`` re-exports
both.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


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


def command_arrays(commands: Sequence[SurfaceCommand]) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                                NDArray[np.float64]]:
    """``Engine.advance``'s per-step (position, velocity, rotary) arrays from one command per step:
    a field not given is NaN, a rotary speed not given is 0 (the surface held in rotation)."""
    position = np.array([math.nan if c.position is None else c.position for c in commands], dtype=float)
    velocity = np.array([math.nan if c.velocity is None else c.velocity for c in commands], dtype=float)
    rotary = np.array([c.rotary_speed or 0.0 for c in commands], dtype=float)
    return position, velocity, rotary
