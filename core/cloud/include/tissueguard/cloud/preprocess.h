#pragma once
// From a raw depth frame to the network's input, in the robot base frame:
//   camera -> base (extrinsics) -> drop NaN/inf -> crop to the workspace box -> remove the
//   table plane -> remove statistical outliers -> farthest-point sample to P points ->
//   manipulation channel (1 on the k nearest points to each grasp point).
// Frames: CameraFrame points are in the camera frame; everything returned is in the base
// frame [m]. Clouds with too few valid points throw CloudError, never a guess.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "tissueguard/core/network_input.h"
#include "tissueguard/core/point_cloud.h"
#include "tissueguard/core/sampling.h"

namespace tissueguard::cloud {

struct PreprocessOptions {
  Eigen::Vector3d crop_min_m{-0.15, -0.15, -0.005};
  Eigen::Vector3d crop_max_m{0.15, 0.15, 0.15};
  bool remove_table_plane{true};
  double table_distance_m{0.003};
  /// Only a plane whose normal is within this angle of the base z axis and that holds at
  /// least this share of the points is taken for the table (a tissue top is not a table).
  double table_max_tilt_rad{0.2};
  double table_min_fraction{0.3};
  bool remove_outliers{true};
  int outlier_neighbours{16};
  double outlier_stddev{2.0};
  int min_valid_points{300};
  int manipulation_neighbours{50};
};

/// What pre-processing did, for the record and the screen.
struct PreprocessReport {
  int input_points{0};
  int finite_points{0};
  int cropped_points{0};
  int table_points_removed{0};
  int outliers_removed{0};
  int kept_points{0};
  double elapsed_ms{0};
};

/// The base-frame cloud after filtering (before sampling). Throws CloudError naming the
/// stage when fewer than min_valid_points remain.
Eigen::Matrix3Xf filter_frame(const CameraFrame& frame, const PreprocessOptions& options,
                              PreprocessReport* report = nullptr);

// Sampling and the manipulation channel are tg_core's, shared with the dataset generator and
// the network (tissueguard/core/sampling.h); named here too for the loop's callers.
using tissueguard::draw_start;
using tissueguard::farthest_points;
using tissueguard::make_network_input;
using tissueguard::manipulation_channel;

}  // namespace tissueguard::cloud
