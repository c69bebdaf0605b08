# Thresholds calibrated by `tissueguard calibrate` on 30 trials of runs/paper5
# method: cost, P(failure|FP) = 0.500000; with the completion check (--completion)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 27.9119   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: 0.000566129   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 1.33166   # request when Var_p there is above [mm^2]
calibration:
  report: '{"completion":{"auroc":0.9855072463768116,"fn":0,"fp":1,"threshold":1.331660158477023,"tn":22,"tp":6,"trials":29},"position":{"auroc":0.453416149068323,"fn":7,"fnr":1.0,"fp":0,"fpr":0.0,"threshold":27.91189034915835,"tn":23,"tp":0},"rotation":{"auroc":0.4161490683229814,"fn":7,"fnr":1.0,"fp":0,"fpr":0.0,"threshold":0.0005661293611212906,"tn":23,"tp":0},"source":"runs/paper5","trials":30}'
