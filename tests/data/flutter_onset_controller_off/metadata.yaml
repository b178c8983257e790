rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 3000000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 14145
  topics_with_message_count:
  - topic_metadata:
      name: /wing/laser/tip_le
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 3000
  - topic_metadata:
      name: /wing/laser/tip_te
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 3000
  - topic_metadata:
      name: /wing/laser/mid_le
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 3000
  - topic_metadata:
      name: /wing/laser/mid_te
      type: sensor_msgs/msg/Range
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_b42b62562e93cbfe9d42b82fe5994dfa3d63d7d5c90a317981703f7388adff3a
    message_count: 3000
  - topic_metadata:
      name: /wing/command
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 1499
  - topic_metadata:
      name: /tunnel/airspeed
      type: geometry_msgs/msg/TwistStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 300
  - topic_metadata:
      name: /tunnel/speed_request
      type: geometry_msgs/msg/TwistStamped
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
    message_count: 1
  - topic_metadata:
      name: /stopper/command
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 1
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
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 2
  - topic_metadata:
      name: /stopper/state
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 300
  - topic_metadata:
      name: /safety/state
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 33
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
        reliability: reliable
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
      type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
    message_count: 10
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - flutter_onset_controller_off_0.mcap
  files:
  - path: flutter_onset_controller_off_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 3000000000
    message_count: 14145
  custom_data:
    wingtunnel_node_parameters.plant_sim: '{"airspeed": {"airspeed_m_s": 56.0, "end_m_s": 0.0, "kind": "constant", "ramp_end_s": 10.0, "ramp_start_s": 0.0, "start_m_s": 0.0, "steps": []}, "airspeed_step_m_s": 0.25, "coarse_airspeed_step_m_s": 1.0, "command_timeout_s": 0.05, "diagnostics_period_s": 1.0, "dt_ns": 500000, "duration_s": 3.0, "flap_limit_rad": null, "flap_rate_rad_s": null, "gust": {"amplitude_rad": 0.0005, "bandwidth_hz": 50.0, "duration_s": 0.1, "frequency_hz": 5.0, "length_scale_m": 0.5, "period_s": 0.0, "rms_rad": 0.0017453292519943296, "seed": 4, "sigma_m_s": 0.2, "start_s": 0.1, "type": "one-minus-cosine"}, "initial_state": [], "lasers": [], "max_catchup_steps": 40, "model": "wing-baseline", "model_overrides": {}, "piezo_limit_v": null, "piezo_slew_v_s": null, "prewarm": true, "prewarm_speed_down": false, "publish_clock": true, "seed": 3, "sensor_period_ns": 1000000, "slow_decimation": 0, "speed_down_rate_m_s2": 5.0, "state_decimation": 0, "stopper_step": 0.02, "stopper_travel_time_s": 0.1, "tip_sensors": [], "wait_for_command_s": 0.0}'
    wingtunnel_node_parameters.controller: '{"actuators": ["piezo_inboard", "piezo_outboard"], "compensator": "lqg", "deployed_threshold": 0.5, "diagnostics_period_s": 1.0, "gust_rms_rad": 0.0017453292519943296, "initial_airspeed_m_s": 56.0, "mode": "off", "model": "wing-baseline", "model_overrides": {}, "phase_lock": true, "rate_hz": 500.0, "sample_timeout_s": 0.05, "schedule_airspeeds_m_s": [47.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5], "schedule_file": "", "sensors": ["tip_le", "tip_te", "mid_le", "mid_te"]}'
    wingtunnel_node_parameters.stopper: '{"diagnostics_period_s": 1.0, "displacement_limit_m": null, "logic": "supervisor", "model": "wing-baseline", "model_overrides": {}, "monitored_sensors": ["tip_le", "tip_te"], "persistence_samples": null, "safety": {}, "sensors": ["tip_le", "tip_te", "mid_le", "mid_te"], "speed_down_target_m_s": 0.0, "state_period_s": 0.1, "tick_period_s": 0.001}'
  ros_distro: jazzy
