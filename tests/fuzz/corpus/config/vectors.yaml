servo:
  limits:
    workspace_min_m: [-0.1, -0.1, 0]
    workspace_max_m: [0.1, 0.1, 0.2]
  cloud: {crop_min_m: [0,0,0], crop_max_m: [1,1,1]}
ros: {dvrk_version: "2.1", base_from_camera: [0,0,0.4,0,0,0,1]}
