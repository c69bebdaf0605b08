# Thresholds calibrated by `tissueguard calibrate` on 60 trials of runs/paper15
# method: cost, P(failure|FP) = 0.500000; with the completion check (--completion); the slope check at every step (--steps every)
meta_policy:
  mode: position                 # position | rotation | both | either
  position_threshold_mm2: 18.1953   # request when u_p(1) is above [mm^2/step]
  rotation_threshold_rad: 0.0107555   # request when u_R(1) is above [rad/step]
  completion_check: true   # also check Var_p where the loop stops on its rule
  completion_threshold_mm2: 2.09209   # request when Var_p there is above [mm^2]
  steps: every   # the u(1) thresholds are checked at: first (t = 1, the paper) | every step
  progress_check: false   # also check at t = 1 that |p-hat| fell with the tool's first move
calibration:
  report: '{"completion":{"auroc":0.9826388888888888,"fn":0,"fp":2,"threshold":2.092085936575308,"tn":46,"tp":6,"trials":54},"position":{"auroc":0.5120593692022264,"fn":8,"fnr":0.7272727272727273,"fp":1,"fpr":0.02040816326530612,"threshold":18.195259317256927,"tn":48,"tp":3},"rotation":{"auroc":0.4805194805194805,"fn":10,"fnr":0.9090909090909091,"fp":0,"fpr":0.0,"threshold":0.010755524563684261,"tn":49,"tp":1},"source":"runs/paper15","trials":60}'
