"""The one exception hierarchy of athena_ros.

Every error says what went wrong, where (file and line, key, time and
node) and, where it can, how to fix it.  The CLI turns them into one line
and an exit code: :class:`ScenarioError` (and any bad input) exits 2,
:class:`ConvergenceError` and other run failures exit 1.
"""

from __future__ import annotations


class AthenaError(Exception):
    """Base of every error athena_ros raises on purpose."""

    exit_code = 1


class InputError(AthenaError):
    """Bad input from the user: exit status 2."""

    exit_code = 2


class ScenarioError(InputError):
    """A scenario file that cannot be used: malformed YAML, unknown key, wrong unit, bad value."""


class UnitError(ScenarioError):
    """A quantity whose unit does not fit the slot (e.g. a length given in lbf)."""


class BagError(InputError):
    """A rosbag2 directory or MCAP file that cannot be read or written."""


class ConvergenceError(AthenaError):
    """The run itself failed: divergence or a non-finite state, with time and place."""


class PulledOutError(AthenaError):
    """The surface pulled the string out of the hole past its top section (model.md §8).

    Raised by the engine before the step; ``athena simulate`` ends the run there with its outputs
    (exit 0, a warning), the live twin raises its PULLED OUT alarm.
    """
