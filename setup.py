"""ament_python / setuptools build of athena_ros: the same file serves colcon and pip.

Three ways in (docs/install.md):

* ``pip install .`` (or the wheel): ``athena`` with its Python dependencies;
  ``pip install ".[ros]"`` adds the ROS 2 Jazzy wheels from PyPI so
  ``athena_twin``, ``athena play`` and ``athena demo`` run without a ROS
  install.  The ROS wheels are an extra, not plain requirements, because on a
  rig with ROS installed rclpy and the messages come from that install (apt
  or a colcon workspace), where pip knows nothing about them.
* ``rosdep install`` + ``colcon build``: package.xml lists the same
  dependencies as rosdep keys; colcon installs the console scripts into
  ``lib/athena_ros`` (setup.cfg), so ``ros2 run athena_ros athena_twin`` and
  ``ros2 launch athena_ros twin.launch.py`` find them.
* the pinned development environment: ``requirements.txt`` (exact versions,
  the only place with ``==``), installed by ``scripts/setup_env.sh``.

Version ranges here are the compatible ones: a lower bound is the oldest
release the code is known to need (numpy 2.0 for ``np.concat``, numba 0.60
for numpy 2) or, where no older release has been tried, the one
requirements.txt pins; the upper bound stops at the next major release
(the next minor one for the 0.x libraries, whose minor releases change API).
``scripts/check_wheel.sh`` builds the wheel and runs it in a fresh venv
with the pinned versions.
"""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "athena_ros"

INSTALL_REQUIRES = [
    "numpy>=2.0,<3",
    "numba>=0.60",
    "matplotlib>=3.8,<4",
    "pyyaml>=6.0,<7",
    "pint>=0.24,<0.26",
    "tqdm>=4.60,<5",
    "zstandard>=0.22",
    "rosbags>=0.11.9,<0.12",
    "mcap>=1.6,<2",
]

EXTRAS_REQUIRE = {
    # ROS 2 Jazzy from PyPI (Python 3.11): what athena_ros/ros/ imports, and an RMW.
    "ros": [
        "ros-jazzy-rclpy~=7.1",
        "ros-jazzy-std-msgs~=5.3",
        "ros-jazzy-diagnostic-msgs~=5.3",
        "ros-jazzy-rosgraph-msgs~=2.0",
        "ros-jazzy-rcl-interfaces~=2.0",
        "ros-jazzy-ament-index-python~=1.8",
        "ros-jazzy-domain-coordinator~=0.12",
        "ros-jazzy-rmw-fastrtps-cpp~=8.4",
    ],
    "test": [
        "pytest>=8",
        "pytest-timeout>=2.3",
        "scipy>=1.13",
        "mcap-ros2-support>=0.5",
        "setuptools>=64",
        "packaging>=23",
    ],
    "lint": [
        "ruff>=0.15",
        "mypy>=1.15",
        "types-pyyaml",
    ],
}


def _tree(folder: str) -> list[tuple[str, list[str]]]:
    """data_files entries installing every file under ``folder`` into share/PACKAGE/folder."""
    entries: dict[str, list[str]] = {}
    for path in sorted(Path(folder).rglob("*")):
        if path.is_file() and "__pycache__" not in path.parts:
            entries.setdefault(f"share/{PACKAGE}/{path.parent.as_posix()}", []).append(path.as_posix())
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *_tree("launch"),  # twin.launch.py (ros2 launch athena_ros twin.launch.py)
        *_tree("config"),  # twin.yaml, scenarios/, bags/ (the demo's well and surface-motion bag), ...
    ],
    python_requires=">=3.11",
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS_REQUIRE,
    zip_safe=False,
    maintainer="athena_ros developers",
    maintainer_email="dev@athena-ros.invalid",
    description="Real-time digital twin of a well-intervention string",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "athena = athena_ros.cli:main",
            "athena_twin = athena_ros.ros.node:main",
            "twin = athena_ros.ros.node:main",
        ],
    },
)
