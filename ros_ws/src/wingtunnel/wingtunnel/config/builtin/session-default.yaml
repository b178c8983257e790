# Default wind-tunnel session: `wingtunnel session` with no arguments.
# Every key is optional (defaults in wingtunnel/config/session.py); unknown keys are errors.
model: wing-baseline
duration_s: 15.0            # simulated seconds (real time on dds)
backend: auto               # auto = rclpy where it imports, else dds; or dds | inproc | rclpy
seed: 1
airspeed:
  kind: constant            # constant | ramp | steps
  airspeed_m_s: 57.0        # above the open-loop flutter speed (53.5 m/s stowed): the LQG holds it
gust:
  type: white               # none | white | dryden | one-minus-cosine | sine
  rms_rad: 0.0017453292519943296   # 0.1 deg RMS white to 50 Hz (thesis sec. 5.5; model/disturbance.py)
controller:
  enabled: true
  mode: flutter
  actuators: [piezo_inboard, piezo_outboard]
  rate_hz: 500.0
stopper:
  enabled: true
  logic: supervisor          # every trigger of docs/safety.md (the first version, v1, was retired)
  displacement_limit_m: null # null = the safety default, 0.04 m (lasers' +/-50 mm less deploy growth)
  persistence_samples: null  # null = the safety default, 3 samples
  monitored_sensors: [tip_le, tip_te]   # the lasers the stopper watches, with every trigger
  travel_time_s: 0.1
  speed_down_target_m_s: 0.0
  speed_down_rate_m_s2: 5.0
bag:
  enabled: true
  dir: ""                   # "" = bags/<YYYYmmdd-HHMMSS>
