#pragma once
// Point-cloud files through PCL: PCD (ascii, binary, binary_compressed; organised or not)
// and PLY. Errors name the file and what is wrong (FormatError).
#include <Eigen/Core>
#include <string>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard::cloud {

/// Reads xyz [m] of every point, NaN holes kept (organised width/height reported).
CameraFrame load_cloud_file(const std::string& path);
/// Writes xyz as binary PCD (".pcd") or PLY (".ply").
void save_cloud_file(const std::string& path, const Eigen::Matrix3Xf& points_m);

}  // namespace tissueguard::cloud
