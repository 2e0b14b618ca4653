"""Launch the athena_ros live twin: ``ros2 launch athena_ros twin.launch.py [NAME:=VALUE ...]``.

Needs a ROS 2 Jazzy install (apt or a colcon workspace, sourced): ``launch``,
``launch_ros`` and ``ros2 launch`` are not on PyPI, so in a plain pip venv run
the node directly instead (``athena_twin --ros-args ...``, docs/interface.md).

Launch arguments:

* ``params_file`` — the node's parameters (default: the installed
  ``share/athena_ros/config/twin.yaml``); read by
  :func:`athena_ros.ros.launching.node_parameters`, so it works under any
  ``namespace`` and a bad value stops the launch with one line;
* ``namespace`` — e.g. ``rig1``: topics become ``/rig1/surface/...``;
* ``scenario``, ``record``, ``record_dir``, ``use_sim_time`` — override the
  file's value when given (empty keeps it);
* ``log_level`` — the node's ROS log level.
"""

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from athena_ros.ros.launching import OVERRIDES, node_parameters


def _twin(context: LaunchContext) -> list[Node]:
    parameters = node_parameters(
        LaunchConfiguration("params_file").perform(context),
        {name: LaunchConfiguration(name).perform(context) for name in OVERRIDES},
    )
    return [
        Node(
            package="athena_ros",
            executable="athena_twin",
            name="athena_twin",
            namespace=LaunchConfiguration("namespace"),
            parameters=[parameters],
            ros_arguments=["--log-level", LaunchConfiguration("log_level")],
            output="screen",
            emulate_tty=True,
        )
    ]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file",
            default_value=PathJoinSubstitution([FindPackageShare("athena_ros"), "config", "twin.yaml"]),
            description="parameters of the athena_twin node (ROS 2 params YAML)",
        ),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its topics"),
        DeclareLaunchArgument("scenario", default_value="", description="scenario YAML; empty: the params file's"),
        DeclareLaunchArgument("record", default_value="", description="true/false: record an MCAP bag; empty: the params file's"),
        DeclareLaunchArgument("record_dir", default_value="", description="where bags go; empty: the params file's"),
        DeclareLaunchArgument("use_sim_time", default_value="", description="true: follow /clock; empty: the params file's"),
        DeclareLaunchArgument("log_level", default_value="info", description="ROS log level of the node"),
        OpaqueFunction(function=_twin),
    ])
