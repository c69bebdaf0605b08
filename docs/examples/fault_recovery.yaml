# A fault, then the surgeon: the camera drops out after one step (HOLD "camera silent"), the
# fault clears after 1 s, the surgeon resumes once the arm has been held for 9 s (however long
# the first step took) and autonomy carries on until the episode ends (DONE): by the step
# limit, or by the simulated surgeon finishing the task if the meta-policy asks for it after
# the resume.
# An in-distribution trial that the shipped ensemble drives without asking for the surgeon,
# so that the fault meets an arm under autonomy.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: simulated
max_ticks: 60
events:
  - {at_step: 1, action: fault, fault: camera_dropout, value: 1}
  - {at_state: HOLD, after_s: 9, action: resume}
expect:
  final_state: DONE
  hold_reason_contains: camera silent
