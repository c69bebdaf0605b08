#pragma once
// A synthetic camera frame for the loop's unit tests: a 6 x 6 cm grid of 40 x 40 points at
// z = 2 cm in the base frame, plenty of valid points after pre-processing.
#include "tissueguard/core/point_cloud.h"

namespace tg_test_support {

inline tissueguard::CameraFrame grid_frame(double stamp_s = 1.0, long sequence = 1) {
  tissueguard::CameraFrame f;
  f.points_m.resize(3, 40 * 40);
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j)
      f.points_m.col(i * 40 + j) = Eigen::Vector3f(-0.03f + 0.0015f * i, -0.03f + 0.0015f * j, 0.02f);
  f.stamp_s = stamp_s;
  f.sequence = sequence;
  return f;
}

}  // namespace tg_test_support
