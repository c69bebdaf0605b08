#pragma once
// The self-supervised dataset that `tissueguard datagen` writes and `tissueguard train`
// streams. Format (little-endian), documented in docs/dataset.md:
//   a dataset directory holds shard files `shard-IIII-of-NNNN.tgds` and `dataset.yaml`
//   (identity: scenario, seed, count, points, created, generator version).
//   Each shard: 16-byte header "TGDS" magic, u32 version (1), u32 points P, u32 channels C
//   (4 single-arm, 5 bimanual), then records back to back, each:
//     u32 record_bytes (of what follows, up to and including the CRC)
//     u64 seed, u32 scenario_id,
//     f32 current[C*P] (channel-major: x[0..P), y[..], z[..], m[..]),
//     f32 goal[3*P], f32 grasp_m[3 * (C-3)],
//     f32 translation_m[3 * (C-3)], f32 rotation[9 * (C-3)] (row-major),
//     u32 crc32 of the bytes from seed to the end of rotation.
//   A truncated tail record (an interrupted writer) is detected and ignored by readers
//   and truncated away by a resuming writer (which also drops a last record whose CRC fails:
//   a writer killed mid-record can leave zeros). A CRC mismatch anywhere else is corruption:
//   FormatError naming the file and the record index (0-based).
//   Shard indices are 0-based: `--shard 2/4` writes shard-0002-of-0004.tgds.
//   Readers and the writer refuse a sample that is not finite or absurd (sample_problem), and
//   a reader of a directory checks its dataset.yaml (format, shape, the scenario ids records
//   may carry) and warns on stderr, with counts, about torn tails and missing samples.
#include <Eigen/Core>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <random>
#include <set>
#include <string>
#include <vector>

namespace tissueguard::io {

struct Sample {
  std::uint64_t seed{0};
  std::uint32_t scenario_id{0};
  Eigen::MatrixXf current;  ///< C x P: xyz [m] + manipulation channel(s) {0,1}
  Eigen::MatrixXf goal;     ///< 3 x P [m]
  std::vector<Eigen::Vector3f> grasp_m;        ///< per arm [m]
  std::vector<Eigen::Vector3f> translation_m;  ///< per arm: p_final - p_current [m]
  std::vector<Eigen::Matrix3f> rotation;       ///< per arm: R_final * R_current^T
};

/// A synthetic sample for benchmarks and tests: the goal is `current`'s xyz moved by a
/// uniform translation of up to 1 cm per axis and turned by up to 0.2 rad about z, both
/// drawn from `rng` (the label is that motion); the grasp is at (3, 0, 2) cm.
Sample synthetic_rigid_sample(const Eigen::MatrixXf& current, std::uint64_t seed, std::mt19937& rng);

/// Bounds beyond which a value is absurd, not data: cloud and grasp coordinates in the base
/// frame [m] and the translation of one motion [m].
inline constexpr float kMaxCoordinate_m = 10.0f;
inline constexpr float kMaxTranslation_m = 1.0f;

/// What is wrong with a sample's values (non-finite or absurd coordinates, a manipulation
/// channel other than 0/1, a translation over kMaxTranslation_m, a matrix that is not a
/// rotation), or empty when nothing is.
std::string sample_problem(const Sample& s);

class DatasetWriter {
 public:
  /// Opens (or resumes: keeps the valid records, drops a torn tail) one shard file.
  DatasetWriter(const std::string& path, int points, int channels);
  void write(const Sample& s);  ///< validates finiteness and sizes; throws FormatError
  std::size_t count() const { return count_; }
  void flush();

 private:
  std::string path_;
  int points_;
  int channels_;
  std::size_t count_{0};
  std::ofstream out_;
};

/// The CRC-32 of a record body (IEEE 802.3, as zlib's crc32), for tools and tests that
/// build records by hand.
std::uint32_t record_crc32(const unsigned char* data, std::size_t n);

/// Size of a shard file holding `records` whole records [bytes] (to cut one back to a count).
std::uintmax_t shard_bytes(int points, int channels, std::size_t records);

/// "shard-IIII-of-NNNN.tgds" for shard `index` (0-based) of `count`.
std::string shard_file_name(int index, int count);

class DatasetReader {
 public:
  /// Opens a shard file or a dataset directory (all shards in name order). A directory's
  /// dataset.yaml, when present, must be a tgds-1 identity that agrees with the shards
  /// (FormatError naming it otherwise). Torn tails and fewer samples than dataset.yaml's
  /// count are reported to `warnings` (nullptr: silent), one line each with the counts.
  explicit DatasetReader(const std::string& path, std::ostream* warnings = &std::cerr);
  int points() const { return points_; }
  int channels() const { return channels_; }
  /// Next sample; false at the end. Throws FormatError (file, record index) on corruption.
  bool next(Sample& out);
  void rewind();
  /// Counts records without decoding them.
  std::size_t count();
  /// Whole records in the shards and bytes of torn tails (ignored), found when opened.
  std::size_t records() const { return records_; }
  std::uintmax_t torn_bytes() const { return torn_bytes_; }

 private:
  std::vector<std::string> files_;
  std::size_t file_index_{0};
  std::size_t record_index_{0};
  int points_{0};
  int channels_{0};
  std::ifstream in_;
  std::string identity_;                 ///< dataset.yaml, when the directory has one
  std::set<std::uint32_t> scenario_ids_;  ///< ids records may carry (empty: unchecked)
  std::size_t records_{0};
  std::uintmax_t torn_bytes_{0};
  bool open_next();
  void read_identity(const std::string& path, std::ostream* warnings);
};

}  // namespace tissueguard::io
