<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>athena_ros</name>
  <version>0.1.0</version>
  <description>Real-time digital twin of a well-intervention string: dynamic soft-string FE model (wireline, coiled tubing, drill string) with a ROS 2 node, MCAP recording and replay.</description>
  <maintainer email="dev@athena-ros.invalid">athena_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!--
    Every dependency is a rosdep key, one per package that athena_ros/ or launch/ imports
    (test/test_packaging.py checks the list against the imports, both ways).
    Keys marked "custom" are not in the rosdistro database (rosdep/python.yaml as of 2025):
    rosdep/athena_ros.yaml of this repository defines them; docs/install.md says how to
    register it with rosdep before rosdep install and colcon build.
  -->

  <!-- ROS 2 -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>           <!-- surface/joint_states -->
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>domain_coordinator</exec_depend>    <!-- athena demo: a free ROS_DOMAIN_ID -->
  <exec_depend>launch</exec_depend>                <!-- launch/twin.launch.py -->
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>            <!-- the `ros2 launch` verb -->

  <!-- Python -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>                       <!-- athena bench: the solve_ivp comparison; tests' references -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>      <!-- custom -->
  <exec_depend>python3-pint-pip</exec_depend>      <!-- custom -->
  <exec_depend>python3-zstandard</exec_depend>     <!-- custom -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>  <!-- custom; the live view (foxglove_port) -->
  <exec_depend>python3-distributed-pip</exec_depend>   <!-- custom; athena sweep: Dask ensembles (setup.py's [dask] extra) -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>       <!-- custom; decodes our bags in tests -->
  <test_depend>python3-setuptools</test_depend>                  <!-- test_packaging runs setup.py -->
  <test_depend>python3-packaging</test_depend>                   <!-- test_packaging reads requirements -->
  <test_depend>python3-websockets</test_depend>                  <!-- custom; Foxglove protocol client in tests -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
