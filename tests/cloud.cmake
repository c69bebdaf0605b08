tg_test(preprocess LIBS tg_cloud)
tg_test(cloud_file LIBS tg_cloud)
tg_test(shape_distance LIBS tg_cloud)
tg_test(goal_file LIBS tg_cloud)
