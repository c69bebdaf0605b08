# Thresholds calibrated by `tissueguard calibrate` on 60 trials of runs/paper7
# method: cost, P(failure|FP) = 0.500000; with the completion check (--completion)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 14.56   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: 4.14285e-05   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 8.19745   # request when Var_p there is above [mm^2]
calibration:
  report: '{"completion":{"auroc":0.7871900826446281,"fn":9,"fp":0,"threshold":8.19744708347895,"tn":44,"tp":2,"trials":55},"position":{"auroc":0.5582386363636364,"fn":12,"fnr":0.75,"fp":0,"fpr":0.0,"threshold":14.560026128111694,"tn":44,"tp":4},"rotation":{"auroc":0.4971590909090909,"fn":15,"fnr":0.9375,"fp":1,"fpr":0.022727272727272728,"threshold":4.142853597622481e-05,"tn":43,"tp":1},"source":"runs/paper7","trials":60}'
