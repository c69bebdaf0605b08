# Latency spike: after two steps frames arrive 2 s late, four times servo.max_frame_age_s.
# The frame-age watchdog holds the arm (HOLD "camera stale").
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_latency, value: 2.0}
expect:
  final_state: HOLD
  hold_reason_contains: camera stale
