rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 2590085
  starting_time:
    nanoseconds_since_epoch: 1797374635122470704
  message_count: 20
  topics_with_message_count:
  - topic_metadata:
      name: /demonstrations
      type: trajectory_msgs/msg/JointTrajectory
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1000
        reliability: reliable
        durability: transient_local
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
      type_description_hash: RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
    message_count: 20
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - demonstrations_20_0.mcap
  files:
  - path: demonstrations_20_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797374635122470704
    duration:
      nanoseconds: 2590085
    message_count: 20
  custom_data: null
  ros_distro: jazzy
