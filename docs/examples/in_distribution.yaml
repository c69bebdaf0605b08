# An in-distribution trial the shipped ensemble finishes alone: its spread falls after the
# first step (u_p(1) about -16 mm^2, below the calibrated threshold of config/thresholds.yaml),
# so the meta-policy lets it go on; it stops by the rule after 9 steps with the members
# agreeing (Var_p 0.29 mm^2, below the completion check's threshold), within
# servo.success_chamfer_mm of the goal (about 0.83 mm). The ensemble alone finishes all 20
# held-out in-distribution trials; docs/RESULTS.md has the rates.
scenario: config/scenarios/default.yaml
trial_seed: 2019
surgeon: simulated
expect:
  request: false
  final_state: DONE
  success: true
