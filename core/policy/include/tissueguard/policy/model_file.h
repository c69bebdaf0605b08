#pragma once
// Model files and ensemble directories.
//
// A member file (*.tgm) is self-describing and checked end to end (docs/policy.md):
//   "TGDNMODL" magic, u32 format version (1), u64 total file bytes,
//   u32 metadata bytes + metadata as YAML text (architecture and all its numbers, units,
//   seed, data identity, validation errors, created, ...),
//   u32 tensor count, per tensor: u32 name bytes + name, u32 rank, i64 dims[rank],
//   f32 data (little-endian, row-major), then u32 CRC-32 of every byte before it.
// An ensemble directory holds manifest.yaml (architecture, units, data identity, created,
// and per member: file, seed, CRC, validation errors) plus one member file per member.
// Every load problem is a ModelError naming the file and what is wrong.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "tissueguard/policy/architecture.h"

namespace tissueguard::policy {

/// What a model carries about itself besides its weights.
struct ModelMetadata {
  Architecture architecture;
  std::string translation_unit{"mm"};     ///< output [0:3]
  std::string rotation_encoding{"6d-gram-schmidt-columns"};  ///< output [3:9]
  std::string input_unit{"m"};            ///< cloud coordinates
  long seed{0};                           ///< initialisation / data-order seed
  int member_index{0};
  double dropout_rate{0.0};               ///< dropout on the last hidden layer when trained
  std::string data_identity;              ///< the training set: path, count, its dataset.yaml hash
  int epochs{0};
  double val_position_mm{-1};             ///< mean translation error on the validation split [mm]
  double val_rotation_deg{-1};            ///< mean geodesic rotation error [deg]
  std::string created;                    ///< ISO 8601 UTC
  std::string source{"tissueguard train"};  ///< or "state-dict import: FILE"
};

/// A named float tensor (row-major) as stored in a member file.
struct StoredTensor {
  std::vector<long> shape;
  std::vector<float> data;
  bool operator==(const StoredTensor& o) const { return shape == o.shape && data == o.data; }
};
using TensorMap = std::map<std::string, StoredTensor>;

std::string metadata_to_yaml(const ModelMetadata& m);
/// `where` names the file in errors.
ModelMetadata metadata_from_yaml(const std::string& text, const std::string& where);

void write_member_file(const std::string& path, const ModelMetadata& meta, const TensorMap& tensors);
/// The largest model file read [bytes], where a manifest states no size.
inline constexpr std::uint64_t kMaxModelFileBytes = std::uint64_t{1} << 30;
/// The largest weight magnitude a member may hold: trained and initialised weights are of
/// order 1; 1e30 is a corrupt or crafted file whose CRC was recomputed.
inline constexpr float kMaxWeightMagnitude = 1e4F;

/// Reads (once, bounded: a regular file of at most kMaxModelFileBytes, or exactly
/// `expected_bytes` where non-zero) and checks magic, version, length, CRC, metadata, that
/// the tensors are exactly the architecture's parameters with their shapes, and that every
/// weight is finite and within kMaxWeightMagnitude. Returns the content CRC (what a
/// manifest records). @throw ModelError naming the file, the tensor and the rule.
std::uint32_t read_member_file(const std::string& path, ModelMetadata& meta, TensorMap& tensors,
                               std::uint64_t expected_bytes = 0);

struct ManifestMember {
  std::string file;                 ///< relative to the directory
  long seed{0};
  std::uint32_t crc32{0};           ///< of the member file
  double val_position_mm{-1};
  double val_rotation_deg{-1};
  std::uint64_t bytes{0};           ///< the file's size; 0: not stated (older manifests)
};

/// Held-out accuracy of the whole ensemble beside the trivial predictor (zero translation,
/// identity rotation) on the same samples: what tells a user whether the members learnt
/// anything. Written by `tissueguard train` and `tissueguard validate`.
/// Held-out errors of the samples whose true translation lies in [lo, hi) mm: near-goal
/// accuracy is what closes the loop.
struct ValidationBin {
  double lo_mm{0}, hi_mm{0};
  long samples{0};
  double ensemble_position_mm{-1}, ensemble_rotation_deg{-1};
  double trivial_position_mm{-1}, trivial_rotation_deg{-1};
};

struct ManifestValidation {
  bool present{false};
  long samples{0};                    ///< held-out samples
  double ensemble_position_mm{-1};    ///< mean |mean of member translations - label| [mm]
  double ensemble_rotation_deg{-1};   ///< mean geodesic angle of the SVD-mean rotation [deg]
  double trivial_position_mm{-1};     ///< mean |label translation| [mm]
  double trivial_rotation_deg{-1};    ///< mean angle of the label rotation [deg]
  std::vector<ValidationBin> bins;    ///< by the magnitude of the true translation
};

struct Manifest {
  Architecture architecture;
  std::string translation_unit{"mm"};
  std::string input_unit{"m"};
  std::string data_identity;
  std::string created;
  double dropout_rate{0.0};
  std::vector<ManifestMember> members;
  /// The least disagreement [mm] any two members must show on the fixed probe input
  /// (policy::probe_input) for the ensemble to load; 0: not stated, the loader's own floor
  /// applies. An ensemble whose members agree there has no spread to warn with.
  double probe_min_pairwise_mm{0};
  ManifestValidation validation;  ///< optional in the file
  /// Set when read, never written: the absolute directory and the CRC-32 of the manifest's
  /// text (which holds every member's CRC), what names the ensemble on the console and in
  /// the record.
  std::string identity;
};

void write_manifest(const std::string& dir, const Manifest& m);
/// Reads manifest.yaml once through the strict loader. @throw ModelError naming the field.
Manifest read_manifest(const std::string& dir);

/// CRC-32 (IEEE) of a byte range.
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);
/// The CRC-32 of a member file's content (what its trailer stores, checked against the
/// bytes): the identity a manifest records for each member. (The CRC of a whole file that
/// ends in its own CRC is a constant, so it cannot serve.) Throws ModelError.
std::uint32_t member_file_crc32(const std::string& path);

}  // namespace tissueguard::policy
