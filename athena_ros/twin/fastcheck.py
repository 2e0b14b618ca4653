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

The compiled function is ``kernel.screen_loads`` (in kernel.py, so that ``kernel.advance`` can run the
screen after each step of a compiled run without a cross-file numba call: the live core steps a tick's
steps in one ``Engine.advance`` and comes back to Python only at a step the screen flags,
twin/core.py "Stepping"); this module is its name and its documentation for the twin.
"""

from __future__ import annotations

from athena_ros.model import kernel

#: Bits of :func:`screen`'s answer.
IMPLAUSIBLE = kernel.SCREEN_IMPLAUSIBLE
MAKEUP = kernel.SCREEN_MAKEUP
CABLE_COMPRESSION = kernel.SCREEN_CABLE_COMPRESSION
SAFE_WORKING_LOAD = kernel.SCREEN_SAFE_WORKING_LOAD

#: Above this |torque| (N·m) the screen leaves the finiteness of Σ torque to the full check.
TORQUE_SANE = kernel.SCREEN_TORQUE_SANE

#: ``screen(tension, torque, hookload, inverse_breaking, factor, makeup_first, makeup_last, makeup_limit,
#: cablehead, swl) -> (bits, load ratio)`` of one step (module docstring; ``makeup_*``: the sections with
#: a make-up torque, their element range ``[first, last)`` and limit; ``cablehead`` the node at the
#: bottom of the cable, < 1: none; ``swl`` the safe working load, NaN: off).
screen = kernel.screen_loads
