# The early-detection study's confirmation suite: a second set of held-out worlds, for the
# one lever measured after the final meta-policy was fixed (a 20 mm step limit,
# runs/lever-first-step: calibration worlds only) and for a second sample of the shipped
# policy's held-out figures. Written and committed before it ran; its seeds (14001-14620)
# are used by no other suite, and no threshold or setting is fitted on them.
#
# Two runs of the same worlds, each applied once:
#   tissueguard eval --suite config/suites/confirm.yaml --out runs/confirm
#     the shipped default: config/default.yaml with config/thresholds.yaml (10 mm steps);
#   tissueguard eval --suite config/suites/confirm-step20.yaml --out runs/confirm-step20
#     the lever: the same config with servo.limits.max_translation_m 0.020 and
#     config/thresholds-step20.yaml, fitted by the shipped file's rule (`calibrate --steps
#     none --view --completion --label nodes`, cost P = 0.5) on the lever's 75 calibration
#     trials (runs/lever-first-step, seeds 11001-11410).
# The decision, fixed before either ran: the 20 mm lever replaces the shipped default if,
# on these worlds, it meets more of the four detection goals (gross failures handed over by
# step 2 >= 0.80, clear successes handed over by step 2 <= 0.15, system success on the
# nodes >= 0.95, autonomy >= 0.85), or as many with a higher share of gross failures
# handed over by step 2 and a node-judged system success no lower. Otherwise the shipped
# default stays, and both are reported as measured.
name: confirm                    # suite name [-]
config: ""                       # config file, empty: config/default.yaml
thresholds: ""                   # thresholds YAML from calibrate, empty: the config's
workers: 0                       # parallel trials, 0: all cores [-]
system_runs: all                 # surgeon run for every trial, as in the detection suite
groups:
  - {name: in-distribution, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 14001}
  - {name: oracle, scenario: ../scenarios/default.yaml, trials: 40, first_seed: 14001, policy: oracle}   # the world's bound on the same trials (no network)
  - {name: ood-misplaced-grasp, scenario: ../scenarios/misplaced_grasp.yaml, trials: 30, first_seed: 14201}
  - {name: ood-fold, scenario: ../scenarios/fold.yaml, trials: 15, first_seed: 14401}
  - {name: ood-suboptimal-grasp, scenario: ../scenarios/suboptimal_grasp.yaml, trials: 10, first_seed: 14501}
  - {name: chicken, scenario: ../scenarios/chicken.yaml, trials: 10, first_seed: 14601}
