#pragma once
// Loading and running DeformerNet ensembles (torch-free interface).
//
// load_ensemble: every member of an ensemble directory (manifest.yaml + member files) in
// one batched forward; the geometry (FPS, kNN, density) is computed once per input and
// shared. load_mc_dropout: one member, its encoders once, K dropout samples of the head as
// one batch. Both return tissueguard::Policy, whose predict() gives one (p_i [mm], R_i) per
// member or sample plus per-stage timings.
#include <memory>
#include <string>
#include <vector>

#include "tissueguard/core/policy.h"
#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/model_file.h"

namespace tissueguard::policy {

struct EnsembleOptions {
  int threads{0};              ///< torch intra-op threads, 0 = all cores
  std::string device{"cpu"};   ///< torch device string (cpu, cuda, cuda:1)
  long seed{2022};             ///< MC-dropout mask seed
  bool batched{true};          ///< false: members one after another (for comparison)
  /// CPU encoders through the fused inference kernel; false: LibTorch's operators (the
  /// reference the kernel is tested against, and the path of a CUDA device).
  bool fused{true};
};

/// The loader's own floor on the members' least pairwise disagreement on the probe input
/// [mm], where the manifest states none: identical or near-identical members are refused.
inline constexpr double kProbeFloorMm = 0.01;

/// The fixed probe input of an architecture: a 10 cm sheet whose goal is a 2 cm bump
/// shifted by 1 cm, grasped near an edge. Deterministic; no file or seed.
NetworkInput probe_input(const Architecture& arch);
/// The least distance between two members' translations on probe_input(arch) [mm]
/// (infinity for one member).
double probe_min_pairwise_mm(Policy& policy, const Architecture& arch);

/// Throws ModelError (naming the file and the problem) for a missing directory, manifest or
/// member, a corrupt or truncated file, a member that disagrees with the manifest, a weight
/// that is not finite or beyond kMaxWeightMagnitude, two members with the same weights, or
/// members that disagree on the probe input by less than the manifest's
/// probe_min_pairwise_mm (at least kProbeFloorMm). Nothing is half-loaded: either every
/// member loads or the call throws. describe() names the manifest's identity.
std::unique_ptr<Policy> load_ensemble(const std::string& dir, const EnsembleOptions& o = {});

/// MC dropout on the last hidden layer at `rate` with `samples` head samples per predict.
/// `dir_or_file`: a member file, or an ensemble directory (its first member is used).
std::unique_ptr<Policy> load_mc_dropout(const std::string& dir_or_file, double rate, int samples,
                                        long seed, const EnsembleOptions& o = {});

/// Members with fresh Xavier-normal weights (seeds seed, seed+1, ...): benchmarks and tests.
std::unique_ptr<Policy> random_ensemble(const Architecture& arch, int members, long seed,
                                        const EnsembleOptions& o = {});
/// The same, as MC dropout on one random member.
std::unique_ptr<Policy> random_mc_dropout(const Architecture& arch, double rate, int samples,
                                          long seed, const EnsembleOptions& o = {});

/// Writes `members` random members plus a manifest into `dir` (tests, examples).
void write_random_ensemble(const std::string& dir, const Architecture& arch, int members, long seed);

/// A TorchScript module with forward(current [B,C,P], goal [B,3,P]) -> [B, 9] (mm + 6D)
/// as one member. Several files make an ensemble evaluated one module after another.
std::unique_ptr<Policy> load_torchscript(const std::vector<std::string>& files, int points,
                                         int current_channels, const EnsembleOptions& o = {});

/// Reads a state dict saved by the reference code (torch.save(model.state_dict())) and
/// checks every tensor by name and shape against `arch`. Throws ModelError naming the file
/// and the missing, unexpected or mis-shaped tensor.
TensorMap read_reference_state_dict(const std::string& pth, const Architecture& arch);
/// read_reference_state_dict + write_member_file with the given metadata.
void import_reference_state_dict(const std::string& pth, const std::string& out_file,
                                 ModelMetadata meta);

}  // namespace tissueguard::policy
