# An in-distribution trial the shipped ensemble finishes alone: its spread falls after the
# first step (u_p(1) about -3 mm^2, below the paper's threshold), so the meta-policy lets it
# go on, and it stops by the rule within servo.success_chamfer_mm of the goal (about
# 1.1 mm). The ensemble alone succeeds in 40 % of the in-distribution trials; most of the
# others end just outside 1.5 mm. docs/RESULTS.md has the rates.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: simulated
expect:
  request: false
  final_state: DONE
  success: true
