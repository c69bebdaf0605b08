#pragma once
// The episode record: one JSON object per line (JSONL). Line 1 is the header (kind
// "header": config, model, scenario); then one "step" line per servo step and one
// "transition" line per supervisor transition, and a final "summary" line. Every line is
// flushed (and fsync'ed) as it is written, so a killed process leaves a valid file up to
// the last finished line. Schema: docs/episode-record.md.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace tissueguard::io {

class EpisodeRecordWriter {
 public:
  /// Creates (truncates) the file. Throws FormatError naming the path if it cannot.
  EpisodeRecordWriter(const std::string& path, bool fsync_each_line = true);
  ~EpisodeRecordWriter();
  EpisodeRecordWriter(const EpisodeRecordWriter&) = delete;
  EpisodeRecordWriter& operator=(const EpisodeRecordWriter&) = delete;

  /// Writes one line. Throws FormatError (e.g. disk full) naming the path and line number;
  /// the caller treats that as a fault (HOLD): nothing moves without a record.
  void write(const nlohmann::json& line);
  const std::string& path() const { return path_; }
  long lines() const { return lines_; }

 private:
  std::string path_;
  std::FILE* file_{nullptr};
  bool fsync_;
  long lines_{0};
};

/// Reads a record back; a torn last line (a killed writer) is ignored, any other bad line
/// is a FormatError naming the file and line.
std::vector<nlohmann::json> read_episode_record(const std::string& path);

}  // namespace tissueguard::io
