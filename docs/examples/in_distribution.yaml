# An in-distribution trial that the shipped ensemble finishes on its own: it never asks for
# the surgeon, and after the step limit the camera's view of the tissue is within
# servo.success_chamfer_mm (4 mm) of the goal. Few trials go this way: on most
# in-distribution trials the shipped ensemble is uncertain at t = 1 and asks (trial 2003,
# for one), and some end without asking and without success (trial 2001); docs/RESULTS.md
# has the rates.
scenario: config/scenarios/default.yaml
trial_seed: 2002
surgeon: simulated
expect:
  request: false
  final_state: DONE
  success: true
