"""ament_python / setuptools build of athena_ros: the same file serves colcon and pip.

Three ways in (docs/install.md):

* ``pip install .`` (or the wheel): ``athena`` with its Python dependencies;
  ``pip install ".[ros]"`` adds the ROS 2 Jazzy wheels from PyPI so
  ``athena_twin``, ``athena play`` and ``athena demo`` run without a ROS
  install; ``pip install ".[dask]"`` adds Dask for ``athena sweep`` (ensembles
  on a local or remote Dask cluster, docs/ensembles.md).  The ROS wheels are an extra, not plain requirements, because on a
  rig with ROS installed rclpy and the messages come from that install (apt
  or a colcon workspace), where pip knows nothing about them.
* ``rosdep install`` + ``colcon build``: package.xml lists the same
  dependencies as rosdep keys; colcon installs the console scripts into
  ``lib/athena_ros`` (setup.cfg), so ``ros2 run athena_ros athena_twin`` and
  ``ros2 launch athena_ros twin.launch.py`` find them.
* the pinned development environment: ``requirements.txt`` (exact versions,
  the only place with ``==``), installed by ``scripts/setup_env.sh``.

Version ranges here are the compatible ones; the exact, tested versions are
pinned in requirements.txt, and ``scripts/check_wheel.sh`` builds the wheel
and runs it in a fresh venv with those.  The runtime lower bounds were run
too (a venv with numpy 2.0.2, numba 0.60.0, matplotlib 3.8.4, PyYAML 6.0.1,
pint 0.24.4, tqdm 4.60.0, zstandard 0.22.0, rosbags 0.11.9, mcap 1.6.0:
``athena simulate`` and test_units, test_scenario, test_bag,
test_reference_cases, test_cli, test_steady, test_friction gave the same
results as the pinned set).  Why not older: numpy 2.0 brings ``np.concat``;
numba 0.60 is the first for numpy 2; pint 0.24.0 does not import with the
current flexparser.  Upper bounds stop at the next major release; for
rosbags and pint, 0.x libraries whose minor releases change API, at the next
minor one; numba and zstandard have none (every release is a 0.x minor that
keeps the API, and numba must follow numpy).  Test and lint tools: at least
the pinned version's line.
"""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "athena_ros"

INSTALL_REQUIRES = [
    "numpy>=2.0,<3",
    "numba>=0.60",
    "matplotlib>=3.8.4,<4",
    "pyyaml>=6.0.1,<7",
    "pint>=0.24.4,<0.26",
    "tqdm>=4.60,<5",
    "zstandard>=0.22",
    "rosbags>=0.11.9,<0.12",
    "mcap>=1.6,<2",
    "scipy>=1.13",  # athena bench compares the engine with scipy.integrate.solve_ivp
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
        "ros-jazzy-sensor-msgs~=5.3",
        "foxglove-sdk>=0.30.3,<0.31",  # the node's live view (foxglove_port); its 0.x API changes between minors
    ],
    "test": [
        "pytest>=9",
        "pytest-timeout>=2.4",
        "mcap-ros2-support>=0.6",
        "setuptools>=80",
        "packaging>=26",
        "websockets>=17",  # the Foxglove protocol client of test_ros_foxglove
    ],
    # athena sweep and athena calibrate --scheduler: ensembles as Dask tasks (docs/ensembles.md).
    # Dask is calendar-versioned (YYYY.M.P), with no major line to stop at; distributed requires
    # the dask of its own release, so the two move together.
    "dask": [
        "dask>=2026.11",
        "distributed>=2026.11",
    ],
    "lint": [
        "ruff>=0.17",
        "mypy>=2.4",
        "types-pyyaml>=6.0",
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
