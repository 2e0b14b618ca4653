"""The node's parameters as ``launch/twin.launch.py`` hands them over (no launch or rclpy import here).

Why the launch file does not just pass the params file: ``ros2 launch``
gives a node its file with ``--params-file``, and rcl matches the file's node
keys against the node's fully qualified name, so a file keyed ``athena_twin:``
(as ``config/twin.yaml`` is) never reaches ``/rig1/athena_twin``.  The launch
file therefore reads the file here (:func:`athena_ros.twin.params.load_params_file`,
which takes the ``athena_twin``, ``/athena_twin`` and ``/**`` blocks and checks
every value) and gives the node the values as one dict: the same file works
under any namespace, and a bad value stops the launch with one line before
any process starts.

Launch arguments named in :data:`OVERRIDES` left empty keep the file's value;
a non-empty one replaces it, typed like the parameter (``record:=false`` is a
bool, ``publish_rate``-like numbers are floats) and checked against its range.
"""

from __future__ import annotations

from collections.abc import Mapping

from athena_ros.errors import InputError
from athena_ros.twin import params
from athena_ros.twin.params import ParamValue

#: Launch arguments that override a parameter of the params file when not empty.
OVERRIDES: tuple[str, ...] = ("scenario", "record", "record_dir", "use_sim_time")

#: rclpy's own parameters (not in :data:`athena_ros.twin.params.PARAMS`) and their kind.
_ROS_PARAMS: Mapping[str, type] = {"use_sim_time": bool}

_TRUE = frozenset({"true", "1", "yes", "on"})
_FALSE = frozenset({"false", "0", "no", "off"})


def _typed(name: str, text: str) -> ParamValue:
    """The launch argument ``text`` as a value of parameter ``name``'s kind."""
    spec = params.BY_NAME.get(name)
    kind = spec.kind if spec is not None else _ROS_PARAMS.get(name, str)
    if kind is bool:
        word = text.strip().lower()
        if word in _TRUE | _FALSE:
            return word in _TRUE
        raise InputError(f"launch argument {name}:={text!r} must be true or false")
    if kind in (float, int):
        try:
            return kind(text)  # type: ignore[no-any-return]
        except ValueError:
            raise InputError(f"launch argument {name}:={text!r} must be a {'number' if kind is float else 'whole number'}") from None
    return text


def node_parameters(params_file: str, overrides: Mapping[str, str]) -> dict[str, ParamValue]:
    """The ``athena_twin`` parameters of ``params_file`` with the non-empty ``overrides`` applied.

    Raises :class:`~athena_ros.errors.InputError` naming the file or the launch argument
    for an unreadable file, a value of the wrong kind or one outside its range.
    """
    values = params.load_params_file(params_file)
    for name, text in overrides.items():
        if name not in OVERRIDES:
            raise InputError(f"launch argument {name} does not override a parameter (those that do: {', '.join(OVERRIDES)})")
        if text == "":
            continue
        value = _typed(name, text)
        spec = params.BY_NAME.get(name)
        problem = spec.check(value) if spec is not None else None
        if problem:
            raise InputError(f"launch argument {name}:={text}: {problem}")
        values[name] = value
    return values
