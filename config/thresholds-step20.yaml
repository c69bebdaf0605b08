# Thresholds calibrated by `tissueguard calibrate` on 75 trials of runs/lever-first-step
# method: cost, P(failure|FP) = 0.500000; with the view check (--view); intervention needed judged on the surface nodes (--label nodes); with the completion check (--completion); no slope check (--steps none)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: -0.31   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: -0.487   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 10.6525   # request when Var_p there is above [mm^2]
  steps: none   # the u(1) thresholds are checked at: first (t = 1, the paper) | every step | none (not checked; u(t) is still recorded)
  progress_check: false   # also check at t = 1 that |p-hat| fell with the tool's first move
  view_check: true   # also check at t = 1, 2 that the view approached the goal as the tool followed
  view_min_ratio: 0.596316   # request when its progress ratio is below this [-]
calibration:
  report: '{"completion":{"auroc":0.8636363636363636,"fn":2,"fp":0,"threshold":10.65252327717808,"tn":44,"tp":1,"trials":47},"label":"nodes","position":{"auroc":0.625,"threshold":null},"rotation":{"auroc":0.6273148148148148,"threshold":null},"source":"runs/lever-first-step","trials":75,"view":{"auroc":0.9224806201550387,"fn":4,"fp":4,"min_ratio":0.5963156153623755,"tn":39,"tp":23,"trials":70}}'
