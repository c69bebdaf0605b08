# Disk full under the episode record: run by tests/fault_injection_test.cpp with a file-size
# limit on the process, so that a write of the record fails part way through the episode.
# Nothing moves without a record: the failed write is a fault (HOLD), and the command it
# would have recorded is never sent.
surgeon: none
max_ticks: 60
expect:
  final_state: HOLD
  hold_reason_contains: episode record failed
