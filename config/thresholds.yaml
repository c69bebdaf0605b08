# Thresholds calibrated by `tissueguard calibrate` on 60 trials of runs/paper10
# method: cost, P(failure|FP) = 0.500000; with the completion check (--completion)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 2.64347   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: 0.0119221   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 1.74104   # request when Var_p there is above [mm^2]
calibration:
  report: '{"completion":{"auroc":0.9427083333333334,"fn":1,"fp":3,"threshold":1.741044634956348,"tn":45,"tp":7,"trials":56},"position":{"auroc":0.4489795918367347,"fn":9,"fnr":0.8181818181818182,"fp":1,"fpr":0.02040816326530612,"threshold":2.643474469077894,"tn":48,"tp":2},"rotation":{"auroc":0.62708719851577,"fn":10,"fnr":0.9090909090909091,"fp":1,"fpr":0.02040816326530612,"threshold":0.011922085954682755,"tn":48,"tp":1},"source":"runs/paper10","trials":60}'
