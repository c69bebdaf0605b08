#pragma once
// The LibTorch side of DeformerNet: the network written as functions over the stacked
// parameters of M members, so that one call evaluates a whole ensemble as batched matrix
// products. A single member is M = 1. For code that trains or differentiates the network
// (the inference policy and app/train's trainer); it includes <torch/torch.h>, so it is
// reached only through the tg_policy_torch target. Every other header here is torch-free.
#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/geometry.h"
#include "tissueguard/policy/model_file.h"

namespace tissueguard::policy::detail {

/// Parameters of M members: name (reference state-dict naming) -> [M, reference shape...].
struct StackedParams {
  Architecture arch;
  int members{0};
  std::map<std::string, torch::Tensor> p;
  const torch::Tensor& at(const std::string& name) const;
  std::vector<torch::Tensor> list() const;
  /// Member i alone (views, no copy), M = 1.
  StackedParams member(int i) const;
};

/// Xavier-normal weights, zero biases, GroupNorm weight 1 bias 0; member i from seeds[i].
StackedParams init_params(const Architecture& arch, const std::vector<long>& seeds,
                          const torch::Device& device);
/// Stacks stored members (each already checked against `arch`).
StackedParams stack_params(const Architecture& arch, const std::vector<const TensorMap*>& members,
                           const torch::Device& device);
/// Member i as stored tensors (copied to CPU).
TensorMap unstack_params(const StackedParams& p, int i);

/// The members' forward at inference through the fused CPU kernels, the loop's own path
/// (fused.h), for a caller that holds each sample's geometry and tower inputs: the trainer's
/// validation, where LibTorch's operators run about 15 times slower. Equal to the LibTorch
/// path to float32 rounding (fused_backward_test).
class FusedInference {
 public:
  /// Whether it covers `p`: CPU float32 members of an architecture the kernel takes.
  static bool supports(const StackedParams& p);
  /// Copies the members' parameters (a snapshot: later updates of `p` are not seen).
  /// @throw ModelError when `p` is not supported.
  explicit FusedInference(const StackedParams& p);
  ~FusedInference();
  FusedInference(const FusedInference&) = delete;
  FusedInference& operator=(const FusedInference&) = delete;
  int outputs() const;
  /// Every member's outputs for one sample (tower inputs point-major, as tower_inputs gives
  /// them): out [members][outputs()]. Not thread-safe; runs on torch's threads.
  void predict(const TowerGeometry& current, const TowerGeometry& goal, const float* current_inputs,
               const float* goal_inputs, float* out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One layer's grouping for a batch of B clouds as tensors.
struct LevelTensors {
  int centres{0}, neighbours{0}, inputs{0};
  torch::Tensor index;          ///< [G, B*S*K] int64 into each group's flattened [B*N] input
  torch::Tensor offsets;        ///< [G, B*S*K, 3]
  torch::Tensor density_scale;  ///< [G, B*S*K, 1]
};
/// G = 1: every member sees the same B clouds (inference); G = M: member m sees its own B
/// clouds (training with per-member data order).
struct BatchGeometry {
  int batch{0};
  int groups{1};
  std::vector<LevelTensors> current, goal;
};
/// `current`/`goal` hold groups * B clouds, group-major.
BatchGeometry batch_geometry(const std::vector<const TowerGeometry*>& current,
                             const std::vector<const TowerGeometry*>& goal, int groups,
                             const torch::Device& device);

/// Encoders of both towers: current features [G, B*P, C], goal [G, B*P, 3] (channels last)
/// -> [M, B, 2F]. With `level_ms`, adds each set-abstraction level's time (both towers)
/// to its entry (resized to the levels); CPU only, as nothing waits for a device.
torch::Tensor encode(const StackedParams& p, const BatchGeometry& g, const torch::Tensor& current,
                     const torch::Tensor& goal, std::vector<double>* level_ms = nullptr);
/// fc1, fc3, fc4 with GroupNorm + ReLU: [M, B, 2F] -> [M, B, H].
torch::Tensor head_hidden(const StackedParams& p, const torch::Tensor& x);
/// fc5: [M, B, H] -> [M, B, outputs].
torch::Tensor head_output(const StackedParams& p, const torch::Tensor& h);
/// Whether aggregate and (when gradients are recorded) group_norm_relu run as fused.cpp's CPU
/// kernels (the default) or as LibTorch's operators, so that a benchmark can measure what
/// the kernels buy side by side. Process-wide: set it only while no network runs.
void set_fused_training_kernels(bool fused);
bool fused_training_kernels();
/// The PointConv aggregation [N, K, C] x [N, K, W] -> [N, C, W] (f^T wt per matrix), with
/// gradients; CPU float32 through fused.cpp's vector loops, else torch::bmm.
torch::Tensor aggregate(const torch::Tensor& f, const torch::Tensor& wt);
/// GroupNorm(1, C) per (member, cloud), each member's affine (gamma, beta [M, C]), then ReLU
/// when `relu`: x [M, B, L, C] -> [M, B, L, C], with gradients. Training on CPU float32 (x
/// records gradients) runs fused.cpp's two-pass kernels; everything else runs LibTorch's
/// operators, the reference the kernels are tested against.
torch::Tensor group_norm_relu(const torch::Tensor& x, const torch::Tensor& gamma,
                              const torch::Tensor& beta, bool relu = true);
/// torch::optim::Adam's step (no weight decay, no AMSGrad) as one loop over each parameter
/// instead of about ten LibTorch operators per tensor (206 tensors a member: their dispatch
/// was a fifth of a `lite` training step). It reads and writes the optimiser's own state, so
/// checkpoints and `opt.step()` can be mixed. It leaves the gradients undefined (as
/// zero_grad(set_to_none) would), so the next backward keeps its gradients without adding them
/// into zeroed ones. Falls back to `opt.step()` for other options, devices or types.
void adam_step(torch::optim::Adam& opt);
/// 6D -> rotation matrix with the columns x, y, z: [..., 6] -> [..., 3, 3].
torch::Tensor gram_schmidt(const torch::Tensor& six);
/// Geodesic angle between rotation batches [..., 3, 3] -> [...] [rad], clamped for gradients.
torch::Tensor geodesic(const torch::Tensor& a, const torch::Tensor& b);

/// The training loss per member [M]: MSE of the translation [mm] (weighted towards the goal
/// by S^2 / (S^2 + |label|^2), normalised over the batch, where near_goal_scale_mm S > 0),
/// plus rotation_weight x the mean geodesic angle [rad] of gram_schmidt(out[..., 3:9])
/// against the label rotation. out [M, B, 9], translation_mm [M, B, 3], rotation
/// [M, B, 3, 3]. On CPU float32 (out recording gradients, the fused training kernels on) it
/// is one autograd node computed in float64 per sample (the about 40 LibTorch operators of
/// the composition, forward and backward, were a twentieth of a `lite` step, all on one
/// thread); otherwise that composition.
torch::Tensor pose_loss(const torch::Tensor& out, const torch::Tensor& translation_mm,
                        const torch::Tensor& rotation, double near_goal_scale_mm,
                        double rotation_weight);

/// The translation part of pose_loss as LibTorch operators: the mean squared error per axis
/// per member [M], each sample weighted S^2 / (S^2 + |label|^2) and normalised over the batch
/// where near_goal_scale_mm S > 0. pred and label [M, B, 3] in mm.
torch::Tensor translation_loss(const torch::Tensor& pred, const torch::Tensor& label,
                               double near_goal_scale_mm);

/// Channel-major C x P float rows -> [P, C] tensor (channels last).
torch::Tensor channels_last(const float* data, int channels, int points);

}  // namespace tissueguard::policy::detail
