"""The twin's per-step plausibility and load-alarm screen: one compiled pass over a step's element values.

:class:`~athena_ros.twin.core.TwinCore` checks *every* model step (docs/ros.md "Alarms",
core.py "Model plausibility"): tension within ``breaking_load_factor`` × each element's
estimated breaking load, tension, torque and hook load finite, torque within each section's
make-up torque, no compression at the cablehead, tension within the safe working load.  At
1 kHz with 1,000 elements the numpy form of those checks (about fifteen array operations, each a
temporary and a dispatch) cost more than the engine's step itself.  :func:`screen` does the
same tests in one loop over the elements, allocates nothing and answers with a bit set:

* ``0``: nothing to report; the step's load ratio (largest ``|T|/breaking load``) is returned
  with it, exactly as the numpy form computes it (a maximum of the same products);
* otherwise the bits of the conditions that may hold (:data:`IMPLAUSIBLE`, :data:`MAKEUP`,
  :data:`CABLE_COMPRESSION`, :data:`SAFE_WORKING_LOAD`).  The core then runs its original numpy
  checks on that step, which decide and word the alarms: the screen only ever skips steps on
  which those checks would have found nothing, so alarms, their texts and stamps and the
  re-initialisation on an implausible state are those of the full checks.

The screen is conservative where the numpy form's floating point could differ from a loop:
``np.sum(torque)`` (pairwise) overflowing to infinity on finite torques is flagged by any
``|torque|`` above :data:`TORQUE_SANE` (a torque no string could carry; the full check then
runs np.sum itself).  Not ``nogil``: a call takes ~2 µs, and releasing the GIL would only let
another thread take it and make the tick wait to get it back.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

#: Bits of :func:`screen`'s answer.
IMPLAUSIBLE = 1
MAKEUP = 2
CABLE_COMPRESSION = 4
SAFE_WORKING_LOAD = 8

#: Above this |torque| (N·m) the screen leaves the finiteness of Σ torque to the full check.
TORQUE_SANE = 1e300


@numba.njit(cache=True)
def screen(
    tension: NDArray[np.float64],
    torque: NDArray[np.float64],
    hookload: float,
    inverse_breaking: NDArray[np.float64],
    factor: float,
    makeup_first: NDArray[np.int64],
    makeup_last: NDArray[np.int64],
    makeup_limit: NDArray[np.float64],
    cablehead: int,
    swl: float,
) -> tuple[int, float]:
    """(bits, load ratio) of one step's element ``tension`` (N) and ``torque`` (N·m) (module docstring).

    ``makeup_*``: the sections with a make-up torque, their element range ``[first, last)`` and
    limit; ``cablehead`` the node at the bottom of the cable (its element above is checked; < 1:
    none); ``swl`` the safe working load (NaN: off).
    """
    bits = 0
    ratio = 0.0
    n = tension.size
    for e in range(n):
        r = abs(tension[e]) * inverse_breaking[e]
        if not r <= factor:  # beyond the limit, or NaN
            bits |= IMPLAUSIBLE
        if r > ratio or r != r:
            ratio = r
        q = torque[e]
        if not abs(q) <= TORQUE_SANE:  # infinite, NaN or absurd
            bits |= IMPLAUSIBLE
    if not math.isfinite(hookload):
        bits |= IMPLAUSIBLE
    for s in range(makeup_limit.size):
        limit = makeup_limit[s]
        for e in range(makeup_first[s], makeup_last[s]):
            if abs(torque[e]) > limit:
                bits |= MAKEUP
                break
    if cablehead > 0 and tension[cablehead - 1] < 0.0:
        bits |= CABLE_COMPRESSION
    if swl == swl:
        for e in range(n):
            if tension[e] > swl:
                bits |= SAFE_WORKING_LOAD
                break
    return bits, ratio
