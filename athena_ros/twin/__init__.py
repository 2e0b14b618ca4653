"""The live twin without ROS: the core, topic specs, parameters, messages and diagnostics.

``core`` (TwinCore: inputs, plausibility, staleness, alarms, clock lock over :mod:`athena_ros.run`),
``topics`` (topic specs and the QoS table), ``params`` (parameter schema and defaults),
``messages`` (one sample → its messages; the bag export of a simulation), ``diagnostics``
(DiagnosticEntry, DiagnosticArray) and ``joint_states`` (sensor_msgs/JointState → inputs).
Nothing here imports rclpy: :mod:`athena_ros.ros` adapts it to a node (test_architecture).
"""
