# wingtunnel session parameters for `ros2 launch wingtunnel_bringup session.launch.py` (ROS 2 parameter YAML).
# Same values as `wingtunnel session` with no arguments (config/builtin/session-default.yaml): wing-baseline at
# 57 m/s (above the open-loop flutter speed), white-noise gusts, LQG flutter suppression on both piezos.
# Keys and ranges: the PARAMETERS schemas in wingtunnel/nodes/{plant_sim,controller,stopper}.py; a bad key or value
# stops the node with a one-line error naming it. Nested keys are dotted ROS parameters (airspeed.kind, ...);
# list-of-lists values (airspeed.steps) are given as a YAML string, e.g. steps: "[[0.0, 40.0], [5.0, 57.0]]".
plant_sim:
  ros__parameters:
    model: wing-baseline
    seed: 1
    duration_s: 15.0            # simulated seconds; the launch ends when plant_sim exits (0 = run until Ctrl-C)
    wait_for_command_s: 120.0   # hold t=0 until the controller's first command (its LQG design takes a while)
    dt_ns: 500000               # 2 kHz internal ZOH step
    sensor_period_ns: 1000000   # 1 kHz lasers
    airspeed:
      kind: constant
      airspeed_m_s: 57.0
    gust:
      type: white
      rms_rad: 0.0017453292519943296
      seed: 2
    speed_down_rate_m_s2: 5.0
    stopper_travel_time_s: 0.1
    prewarm_speed_down: true    # speed-down models built before the loop, not in it
    statistics_start_s: 5.0     # suppression figures from t = 5 s (session suppression.settle_s)
controller:
  ros__parameters:
    mode: flutter
    compensator: lqg
    rate_hz: 500.0
    actuators: [piezo_inboard, piezo_outboard]
    model: wing-baseline
    initial_airspeed_m_s: 57.0
    gust_rms_rad: 0.0017453292519943296
    # the profile +- 7.5 m/s, and down to the speed-down target (nodes.lqg_schedule.extend_down)
    schedule_airspeeds_m_s: [2.5, 12.0, 21.5, 31.0, 40.5, 50.0, 52.5, 55.0, 57.5, 60.0, 62.5, 65.0]
    phase_offset_s: 0.0001      # ticks just after each period's laser samples arrive
stopper:
  ros__parameters:
    logic: supervisor           # every trigger of docs/safety.md; the displacement limit is the safety default
    speed_down_target_m_s: 0.0
    sensors: [tip_le, tip_te, mid_le, mid_te]
    monitored_sensors: [tip_le, tip_te]
