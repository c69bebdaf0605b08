# An in-distribution trial under supervision: the shipped ensemble's spread rises after its
# first step, the meta-policy asks for the surgeon at t = 1, and the simulated surgeon
# acknowledges, takes over and finishes the task, within servo.success_chamfer_mm of the
# goal. The shipped ensemble alone does not converge on most in-distribution trials (it was
# trained on targets that only point forward); docs/RESULTS.md has the rates.
scenario: config/scenarios/default.yaml
trial_seed: 2003
surgeon: simulated
expect:
  request: true
  request_by_step: 1
  final_state: DONE
  success: true
