rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 60000000000
  starting_time:
    nanoseconds_since_epoch: 1704067200000000000
  message_count: 4804
  topics_with_message_count:
  - topic_metadata:
      name: /surface/winch/velocity
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 1201
  - topic_metadata:
      name: /surface/top_drive/speed
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 1201
  - topic_metadata:
      name: /surface/hookload
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 1201
  - topic_metadata:
      name: /surface/torque
      type: std_msgs/msg/Float64
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: best_effort
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
    message_count: 1201
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - calibration_trip_0.mcap
  files:
  - path: calibration_trip_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1704067200000000000
    duration:
      nanoseconds: 60000000000
    message_count: 4804
  custom_data:
    made_by: athena_ros.synthetic.synthesize_bag
    scenario: Trip in an S-shaped well
    measurement_model: "hook load 1.02\xB7predicted + 200 N + N(0, 50 N); torque 1\xB7predicted
      + 30 N*m + N(0, 10 N*m); seed 11"
    friction: mu_d 0.27, mu_s 0.32
  ros_distro: jazzy
