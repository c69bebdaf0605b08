# Camera drop-out: after two autonomous steps the camera delivers nothing for 5 s. The next
# tick finds no frame and holds the arm (HOLD "camera silent"); nothing more is commanded.
surgeon: none
max_ticks: 30
events:
  - {at_step: 2, action: fault, fault: camera_dropout, value: 5}
expect:
  final_state: HOLD
  hold_reason_contains: camera silent
