# rosdep keys athena_ros needs that the rosdistro database does not define (its
# rosdep/python.yaml, checked in 2025, has python3-numpy, python3-numba, python3-yaml,
# python3-matplotlib, python3-tqdm, python3-rosbags-pip, python3-pytest, python3-scipy,
# but none of these). Register once, then rosdep resolves them like any other key:
#
#   echo "yaml file://$(pwd)/rosdep/athena_ros.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-athena-ros.list
#   rosdep update
#
# Distribution packages where Debian and Ubuntu ship a recent enough one, else pip (the PyPI name).
python3-pint-pip:
  # pip, not the distribution package: units.py needs pint >= 0.24.4 (setup.py), newer than
  # Debian 12's python3-pint (0.19).
  debian:
    pip:
      packages: [pint]
  ubuntu:
    pip:
      packages: [pint]
  fedora:
    pip:
      packages: [pint]
python3-zstandard:
  debian: [python3-zstandard]
  ubuntu: [python3-zstandard]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
  fedora:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
  fedora:
    pip:
      packages: [mcap-ros2-support]
python3-foxglove-sdk-pip:
  # the Foxglove SDK (live view of the node); on PyPI only
  debian:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
  fedora:
    pip:
      packages: [foxglove-sdk]
python3-distributed-pip:
  # athena sweep / calibrate --scheduler: Dask's distributed scheduler (it pulls dask itself);
  # pip, not Debian's python3-distributed, which lags the dask release distributed needs.
  debian:
    pip:
      packages: [distributed]
  ubuntu:
    pip:
      packages: [distributed]
  fedora:
    pip:
      packages: [distributed]
python3-websockets:
  # test only: the Foxglove protocol client of test/test_ros_foxglove.py
  debian: [python3-websockets]
  ubuntu: [python3-websockets]
