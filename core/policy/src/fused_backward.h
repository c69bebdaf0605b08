#pragma once
// One set-abstraction level of the training path, up to the aggregation, forward and backward
// as loops over one (member, cloud) at a time (no torch here; network.cpp wraps it in an
// autograd Function). Per task: the first convolution's feature part as one GEMM over the
// input points, the grouped rows (gathered per-point rows plus the offsets' part), GroupNorm
// and ReLU, DensityNet and WeightNet (1x1 convolution, GroupNorm, ReLU per layer), and the
// PointConv aggregation against the density-scaled weights. The forward keeps only the
// per-point rows and two statistics; the backward recomputes the two small stacks instead of
// storing them. Where the channels fill whole vectors, the grouped rows ([S*K, C] per task,
// the largest tensors of the LibTorch path) are formed centre by centre in registers, forward
// and backward, and never stored; otherwise row by row.
#include <cstdint>
#include <vector>

namespace tissueguard::policy::detail {

/// One 1x1 convolution + GroupNorm(1, out) + ReLU of WeightNet or DensityNet (as stored).
struct FusedStackLayer {
  int in{0}, out{0};
  const float* weight{nullptr};  ///< [out][in]
  const float* bias{nullptr};    ///< [out]
  const float* gamma{nullptr};   ///< [out]
  const float* beta{nullptr};    ///< [out]
};

/// One (member, cloud) of a level: inputs, geometry and the member's parameters.
struct FusedLevelTask {
  int N{0}, S{0}, K{0}, cin{0}, C{0}, W{0};
  const float* x{nullptr};             ///< [N][cin] the level's input features
  const std::int64_t* index{nullptr};  ///< [S*K] grouped rows, index - index_base in [0, N)
  std::int64_t index_base{0};
  const float* offsets{nullptr};        ///< [S*K][3]
  const float* density_scale{nullptr};  ///< [S*K]
  const float* w0{nullptr};             ///< [C][3 + cin]: the first convolution as stored
  const float* b0{nullptr};             ///< [C]
  const float* gamma0{nullptr};         ///< [C]
  const float* beta0{nullptr};          ///< [C]
  std::vector<FusedStackLayer> densitynet, weightnet;  ///< DensityNet ends in 1, WeightNet in W
};

/// The doubles a task with N input points keeps from the forward for the backward: the
/// grouped rows' GroupNorm mean and variance, and the grouping's sums both directions use.
long fused_level_saved_size(int N);

/// Forward: agg [S][C*W] (c-major, as the reference's view), and what the backward needs:
/// the per-point rows pp [N][C] (bias included) and `saved` (fused_level_saved_size(N)).
void fused_level_forward(const FusedLevelTask& t, float* agg, float* pp, double* saved);

/// The gradients of one task's parameters, each laid out as its parameter (overwritten).
struct FusedLevelGrads {
  float* w0{nullptr};  ///< [C][3 + cin]
  float *b0{nullptr}, *gamma0{nullptr}, *beta0{nullptr};
  std::vector<float*> densitynet, weightnet;  ///< per layer 4 pointers: weight, bias, gamma, beta
  float* x{nullptr};                          ///< [N][cin], or null when not needed
};

/// Backward given gagg = d loss / d agg [S][C*W] and the forward's pp and saved.
void fused_level_backward(const FusedLevelTask& t, const float* gagg, const float* pp,
                          const double* saved, const FusedLevelGrads& g);

/// The linear layer after a level's aggregation, on `rows` rows: y = x w^T + b with x
/// [rows][in], w [out][in] as stored, y [rows][out] (overwritten). wt, where given, is w^T
/// [in][out] (transpose_weight): the product then runs along the outputs, which is faster
/// where many rows share the transposition; without it, as dot products along the inputs.
void linear_forward(const float* x, long rows, int in, int out, const float* w, const float* wt,
                    const float* b, float* y);
/// wt[i][o] = w[o][i]: a weight [out][in] as stored, transposed for linear_forward.
void transpose_weight(const float* w, int out, int in, float* wt);
/// The rows from which linear_forward is given the transposed weight (its cost then under a
/// sixtieth of the product's).
constexpr long kTransposedWeightRows = 64;
/// Its input's gradient gx = g w [rows][in] (overwritten), given g = d loss / d y [rows][out].
void linear_input_grad(const float* g, long rows, int in, int out, const float* w, float* gx);
/// Its weight's gradient for the input columns [j0, j1): dw[o][j] = sum_r g[r][o] x[r][j] (dw as
/// stored [out][in], only those columns written) and, where db is given, db[o] = sum_r g[r][o].
void linear_weight_grad(const float* g, const float* x, long rows, int in, int out, int j0, int j1,
                        float* dw, float* db);

/// Adam's update of n weights (torch::optim::Adam's arithmetic; network.cpp's adam_step):
/// m = b1 m + (1 - b1) g, v = b2 v + (1 - b2) g^2, w -= step (m / (sqrt(v) / sqrt_bc2 + eps)).
/// a1 = 1 - b1 and a2 = 1 - b2 are given as LibTorch rounds them (from the double betas).
void adam_update(float* w, const float* g, float* m, float* v, long n, float b1, float b2, float a1,
                 float a2, float sqrt_bc2, float eps, float step);

}  // namespace tissueguard::policy::detail
