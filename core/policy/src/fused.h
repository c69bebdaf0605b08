#pragma once
// The fused CPU inference kernel of the encoders (no torch here). One task is one member's
// tower on one cloud; per set-abstraction level it runs the first convolution's point part
// once over the input points, takes GroupNorm's statistics of the grouped rows from
// per-point sums without forming them, and then, centre by centre, normalises, gathers and
// aggregates the grouped features against WeightNet's weights in registers (the [S*K, C]
// tensor of the LibTorch path is never written). The linear layer after the aggregation
// runs in register tiles over a few centres at a time.
// Inference only (no gradients); the LibTorch path in network.cpp is the reference it is
// tested against (deformernet_test: equal to 1e-5).
#include <cstdint>
#include <functional>
#include <vector>

#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/geometry.h"
#include "tissueguard/policy/model_file.h"

namespace tissueguard::policy::detail {

/// GroupNorm's eps, as torch's default.
constexpr double kNormEpsilon = 1e-5;

/// GroupNorm(1, C) statistics -> per-channel scale and shift that fold the normalisation and
/// the affine: y = x * scale + shift.
void fold_norm(double mean, double var, const float* gamma, const float* beta, int channels,
               float* scale, float* shift);

/// Runs body(begin, end) over [0, n) on the caller's thread pool.
using ParallelFor = std::function<void(long n, const std::function<void(long, long)>& body)>;

/// y[o] = b[o] + w[o, :] . x for w [out][in] row-major (a linear layer on one row; vector
/// loops, no GEMM packing).
void gemv(const float* w, const float* b, const float* x, int in, int out, float* y);

/// The PointConv aggregation of the training path over n matrices, rows [begin, end):
/// out[n] = f[n]^T wt[n] with f [N, K, C], wt [N, K, W], out [N, C, W] (all contiguous).
void aggregate_forward(const float* f, const float* wt, float* out, long begin, long end, int K,
                       int C, int W);
/// Its gradients for rows [begin, end): gf = wt g^T ([N, K, C]), gw = f g ([N, K, W]), given
/// g = d loss / d out [N, C, W]; gf and gw are overwritten.
void aggregate_backward(const float* f, const float* wt, const float* g, float* gf, float* gw,
                        long begin, long end, int K, int C, int W);

/// GroupNorm(1, C) with each member's affine and an optional ReLU, over groups [begin, end)
/// of `rows` x C floats (group g belongs to member g / groups_per_member): the training
/// path's normalisation in two passes instead of LibTorch's chain of element-wise operators.
/// Writes y and each group's mean and 1 / sqrt(var + eps).
void norm_relu_forward(const float* x, const float* gamma, const float* beta, float* y, float* mean,
                       float* rstd, long begin, long end, long rows, int C, long groups_per_member,
                       bool relu);
/// Its gradients for groups [begin, end), given go = d loss / d y: gx (overwritten), and each
/// group's share of the affine's gradients, dgamma and dbeta [group][C] (overwritten; the
/// caller sums a member's groups).
void norm_relu_backward(const float* x, const float* go, const float* gamma, const float* beta,
                        const float* mean, const float* rstd, float* gx, float* dgamma,
                        float* dbeta, long begin, long end, long rows, int C,
                        long groups_per_member, bool relu);

class FusedEncoders {
 public:
  /// Whether the kernel covers `arch`: one convolution per set-abstraction level.
  static bool supports(const Architecture& arch);

  /// Lays out the members' encoder parameters for the kernel (copies them).
  /// @throw ModelError when `arch` is not supported or a tensor is missing.
  FusedEncoders(const Architecture& arch, const std::vector<TensorMap>& members);

  int members() const { return static_cast<int>(members_.size()); }
  /// Features per tower (the last level's channels).
  int features() const { return features_; }

  /// Members [first, first + count) on one input: `current` P x Cc and `goal` P x 3, both
  /// point-major; writes count rows of [current features, goal features] (2F floats each)
  /// to `out`. With `level_ms`, adds each level's wall time (both towers) to its entry.
  /// Not thread-safe (the level outputs are reused between calls).
  void encode(const TowerGeometry& current_geometry, const TowerGeometry& goal_geometry,
              const float* current, const float* goal, int first, int count, float* out,
              const ParallelFor& parallel, std::vector<double>* level_ms = nullptr);

  /// One 1x1 convolution + GroupNorm(1, out) + ReLU of the small WeightNet/DensityNet stacks.
  struct Conv {
    int in{0}, out{0};
    std::vector<float> weight;  ///< [in][out] (input-major)
    std::vector<float> bias, gamma, beta;
  };
  struct Level {
    int inputs_channels{0};        ///< feature channels entering (without the 3 offsets)
    int channels{0};               ///< C: the convolution's and the level's output channels
    int weight_channels{0};        ///< W
    std::vector<float> w_points;   ///< [cin][C]: the feature part of the first convolution
    std::vector<float> w_offsets;  ///< [3][C]: its offset part
    std::vector<float> bias, gamma, beta;
    std::vector<Conv> density, weight;
    std::vector<float> w_linear;  ///< group-all levels: [C][W*C], the inputs w-major
    std::vector<float> w_packed;  ///< the others: [W*C][C], k-major (k = w*C + c)
    std::vector<float> b_linear, g_linear, be_linear;
  };

 private:
  struct Member {
    std::vector<Level> towers[2];  ///< current, goal
  };
  Architecture arch_;
  int features_{0};
  std::vector<Member> members_;
  std::vector<std::vector<float>> outputs_;  ///< per task: the previous level's output
};

/// The head of every member (fc1, fc3, fc4: Linear + GroupNorm(1) + ReLU; fc5: Linear) as
/// vector loops (fused_head.cpp): on a few rows of a few hundred floats LibTorch's operators
/// cost more in dispatch than the arithmetic does. Inference only.
class FusedHead {
 public:
  /// Copies each member's head parameters. @throw ModelError when a tensor is missing.
  FusedHead(const Architecture& arch, const std::vector<TensorMap>& members);

  int inputs() const { return inputs_; }    ///< 2F: both towers' features
  int hidden() const { return hidden_; }    ///< fc4's width, what fc5 reads
  int outputs() const { return outputs_; }  ///< 9 per arm

  /// fc1..fc4 of `member` on x (inputs() floats) -> h (hidden() floats).
  void hidden_layers(int member, const float* x, float* h) const;
  /// fc5 of `member` on h (hidden() floats) -> out (outputs() floats).
  void output_layer(int member, const float* h, float* out) const;

 private:
  struct Layer {
    int in{0}, out{0};
    std::vector<float> weight;  ///< [out][in] as stored: one dot product per output
    std::vector<float> bias, gamma, beta;
  };
  struct Member {
    Layer fc[4];  ///< fc1, fc3, fc4, fc5
  };
  int inputs_{0}, hidden_{0}, outputs_{0};
  std::vector<Member> members_;
};

}  // namespace tissueguard::policy::detail
