# Thresholds calibrated by `tissueguard calibrate` on 30 trials of runs/paper3
# method: cost, P(failure|FP) = 0.500000
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: -171.781   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: -0.00303365   # request when u_R(1) is above [rad/step]
calibration:
  report: '{"position":{"auroc":0.4603174603174603,"fn":0,"fnr":0.0,"fp":9,"fpr":1.0,"threshold":-171.78081089639954,"tn":0,"tp":21},"rotation":{"auroc":0.48148148148148145,"fn":0,"fnr":0.0,"fp":9,"fpr":1.0,"threshold":-0.003033646484365854,"tn":0,"tp":21},"source":"runs/paper3","trials":30}'
