backend: sim
servo:
  max_steps: 3
  meta_policy: {mode: either, steps: list, step_list: [1, 2]}
policy: {kind: mc_dropout, mc_samples: 8}
