# Thresholds calibrated by `tissueguard calibrate` on 30 trials of runs/paper
# method: cost, P(failure|FP) = 0.500000
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: -111.581   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: -0.00584555   # request when u_R(1) is above [rad/step]
calibration:
  report: '{"position":{"auroc":null,"fn":0,"fnr":0.0,"fp":0,"fpr":null,"threshold":-111.58133115619935,"tn":0,"tp":30},"rotation":{"auroc":null,"fn":0,"fnr":0.0,"fp":0,"fpr":null,"threshold":-0.005845545000379977,"tn":0,"tp":30},"source":"runs/paper","trials":30}'
