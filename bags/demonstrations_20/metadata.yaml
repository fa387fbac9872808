rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 66999789
  starting_time:
    nanoseconds_since_epoch: 1797203376360829305
  message_count: 20
  topics_with_message_count:
    - topic_metadata:
        name: /demonstrations
        type: trajectory_msgs/msg/JointTrajectory
        serialization_format: cdr
        offered_qos_profiles:
          - history: 1
            depth: 1000
            reliability: 1
            durability: 1
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: 1
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
      message_count: 20
  compression_format: ""
  compression_mode: ""
  relative_file_paths:
    - demonstrations_20_0.mcap
  files:
    - path: demonstrations_20_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1797203376360829305
      duration:
        nanoseconds: 66999789
      message_count: 20
  custom_data: ~
  ros_distro: jazzy
