# Thresholds calibrated by `tissueguard calibrate` on 60 trials of runs/paper8
# method: cost, P(failure|FP) = 0.500000; with the completion check (--completion)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 8.94351   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: 0.00219925   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 1.38161   # request when Var_p there is above [mm^2]
calibration:
  report: '{"completion":{"auroc":0.907608695652174,"fn":4,"fp":2,"threshold":1.3816091701869766,"tn":44,"tp":8,"trials":58},"position":{"auroc":0.5186335403726708,"fn":12,"fnr":0.8571428571428571,"fp":0,"fpr":0.0,"threshold":8.943506663010082,"tn":46,"tp":2},"rotation":{"auroc":0.7127329192546584,"fn":6,"fnr":0.42857142857142855,"fp":7,"fpr":0.15217391304347827,"threshold":0.0021992473088574133,"tn":39,"tp":8},"source":"runs/paper8","trials":60}'
