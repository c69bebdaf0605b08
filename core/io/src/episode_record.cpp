#include "tissueguard/io/episode_record.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include "tissueguard/core/error.h"

namespace tissueguard::io {

EpisodeRecordWriter::EpisodeRecordWriter(const std::string& path, bool fsync_each_line)
    : path_(path), fsync_(fsync_each_line) {
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) throw FormatError(path + ": cannot create episode record: " + std::strerror(errno));
}

EpisodeRecordWriter::~EpisodeRecordWriter() {
  if (file_) std::fclose(file_);
}

void EpisodeRecordWriter::write(const nlohmann::json& line) {
  // NaN is not JSON: the dump replaces it with null (error_handler replace keeps going on
  // bad UTF-8 in free text such as device error strings).
  const std::string text = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
  const bool ok = std::fwrite(text.data(), 1, text.size(), file_) == text.size() &&
                  std::fflush(file_) == 0 && (!fsync_ || ::fsync(fileno(file_)) == 0);
  if (!ok)
    throw FormatError(path_ + ":" + std::to_string(lines_ + 1) +
                      ": cannot write episode record: " + std::strerror(errno));
  ++lines_;
}

std::vector<nlohmann::json> read_episode_record(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path + ": cannot open episode record");
  std::vector<nlohmann::json> out;
  std::string line;
  long number = 0;
  while (std::getline(in, line)) {
    ++number;
    const bool last = in.peek() == std::ifstream::traits_type::eof();
    const bool complete = !in.eof();  // getline hit a newline
    if (line.empty()) continue;
    try {
      out.push_back(nlohmann::json::parse(line));
    } catch (const nlohmann::json::exception& e) {
      if (last && !complete) break;  // torn tail of a killed writer
      throw FormatError(path + ":" + std::to_string(number) + ": bad JSON line: " + e.what());
    }
  }
  return out;
}

}  // namespace tissueguard::io
