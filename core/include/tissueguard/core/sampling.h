#pragma once
// The network's input path, defined once: farthest-point sampling and the manipulation
// channel. The servo loop (core/loop), the dataset generator (hw/sim) and the network's own
// set-abstraction layers (core/policy) all call these, so that training data are made the
// way the loop makes its inputs (docs/dataset.md).
#include <Eigen/Core>
#include <vector>

#include "tissueguard/core/network_input.h"

namespace tissueguard {

/// Farthest-point sampling: `count` indices into the `n` points of `xyz`, point-major
/// (x, y, z of point 0, then of point 1, ...: an Eigen::Matrix3Xf's data()). Greedy from
/// point `start`: each next index is the point farthest from those already taken; ties go
/// to the lowest index. With n <= count every point is taken in order, then again from the
/// first (the loop's filter refuses clouds that small; a small dataset may have one).
/// Deterministic. Throws CloudError when n or count is not positive or `start` is not a
/// point index.
std::vector<int> farthest_point_sample(const float* xyz, int n, int count, int start = 0);

/// The columns of `points` that farthest_point_sample picks, in its order.
Eigen::Matrix3Xf farthest_points(const Eigen::Matrix3Xf& points, int count, int start = 0);

/// The start point of draw `draw` of `draws` samples of an n-point cloud: spread evenly
/// over the cloud's point order (draw 0 starts at 0, as the training data do).
int draw_start(int n, int draw, int draws);

/// Row of 0/1: 1 on the `k` nearest points to `grasp_m` (ties to the lower index).
Eigen::RowVectorXf manipulation_channel(const Eigen::Matrix3Xf& points,
                                        const Eigen::Vector3d& grasp_m, int k);

/// The network input: current = [xyz; one manipulation row per grasp point], goal = xyz.
/// Throws CloudError without a grasp point.
NetworkInput make_network_input(const Eigen::Matrix3Xf& current_m, const Eigen::Matrix3Xf& goal_m,
                                const std::vector<Eigen::Vector3d>& grasps_m, int k);

}  // namespace tissueguard
