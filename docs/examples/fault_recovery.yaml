# A fault, then the surgeon: the camera drops out after one step (HOLD "camera silent"), the
# fault clears after 1 s, the surgeon resumes at t = 10 s and autonomy carries on until the
# episode ends (DONE).
surgeon: none
max_ticks: 60
events:
  - {at_step: 1, action: fault, fault: camera_dropout, value: 1}
  - {at_time_s: 10, action: resume}
expect:
  final_state: DONE
  hold_reason_contains: camera silent
