# Arm disconnect: after two steps the PSM stops answering for 5 s (no state updates). The
# next tick sees it disconnected (or its heartbeat older than servo.arm_heartbeat_s): HOLD.
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: arm_disconnect, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: disconnected
