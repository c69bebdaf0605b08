# Thresholds calibrated by `tissueguard calibrate` on 30 trials of runs/paper4
# method: cost, P(failure|FP) = 0.500000
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 9.86855   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: -0.000214323   # request when u_R(1) is above [rad/step]
calibration:
  report: '{"position":{"auroc":0.7083333333333334,"fn":3,"fnr":0.5,"fp":2,"fpr":0.08333333333333333,"threshold":9.868545991861827,"tn":22,"tp":3},"rotation":{"auroc":0.3055555555555556,"fn":5,"fnr":0.8333333333333334,"fp":1,"fpr":0.041666666666666664,"threshold":-0.00021432321870365858,"tn":23,"tp":1},"source":"runs/paper4","trials":30}'
