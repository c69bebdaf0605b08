# Test fixture, not an example: run by tests/fault_injection_test.cpp under a file-size
# limit on the process (`ulimit -f`), so that a write of the episode record fails part way
# through the episode. Without that limit it does not hold. Nothing moves without a
# record: the failed write is a fault (HOLD), and the command it would have recorded is
# never sent.
surgeon: none
max_ticks: 60
expect:
  final_state: HOLD
  hold_reason_contains: episode record failed
