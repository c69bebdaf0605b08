# Thresholds calibrated by `tissueguard calibrate` on 30 trials of build/eval-paper2
# method: cost, P(failure|FP) = 0.500000
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: -65.3659   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: -0.00467082   # request when u_R(1) is above [rad/step]
calibration:
  report: '{"position":{"auroc":null,"fn":0,"fnr":0.0,"fp":0,"fpr":null,"threshold":-65.36590371294301,"tn":0,"tp":30},"rotation":{"auroc":null,"fn":0,"fnr":0.0,"fp":0,"fpr":null,"threshold":-0.004670817951053629,"tn":0,"tp":30},"source":"build/eval-paper2","trials":30}'
