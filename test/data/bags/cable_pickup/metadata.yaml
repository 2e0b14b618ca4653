rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 2500000000
  starting_time:
    nanoseconds_since_epoch: 1704067200000000000
  message_count: 502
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
    message_count: 251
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
    message_count: 251
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - cable_pickup_0.mcap
  files:
  - path: cable_pickup_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1704067200000000000
    duration:
      nanoseconds: 2500000000
    message_count: 502
  custom_data:
    scenario: test/data/bags/scenarios/cable_pickup.yaml
    made_by: scripts/make_test_bags.py
    measurement_model: gain 1.02, offsets 200.0 N / 0.0 N*m, noise sd 50.0 N / 0.0
      N*m, seed 1
  ros_distro: jazzy
