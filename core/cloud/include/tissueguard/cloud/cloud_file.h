#pragma once
// Point-cloud files: PCD (ascii, binary, binary_compressed; organised or not) and PLY (ascii
// and binary of both byte orders). Read by our own code, which checks the header against the
// file's real length before it allocates anything; errors name the file and what is wrong
// (FormatError).
#include <Eigen/Core>
#include <string>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard::cloud {

/// Largest |coordinate| [m] a cloud file may hold: far beyond any tissue scene, the same bound
/// as the dataset's (io::kMaxCoordinate_m; not shared, so that cloud does not depend on io).
inline constexpr float kMaxCloudCoordinate_m = 10.0f;

/// Reads xyz [m] of every point, NaN holes kept (organised width/height reported). Refuses
/// (FormatError naming the file) a header whose sizes disagree with the data (short, long or
/// trailing bytes), duplicated fields, values outside their declared type, list properties in
/// the vertex element, and points beyond kMaxCloudCoordinate_m (named by index, from 1).
CameraFrame load_cloud_file(const std::string& path);
/// Writes xyz as binary PCD (".pcd") or PLY (".ply").
void save_cloud_file(const std::string& path, const Eigen::Matrix3Xf& points_m);

}  // namespace tissueguard::cloud
