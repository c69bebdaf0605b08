#include "tissueguard/io/dataset.h"

#include <Eigen/Geometry>

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "tissueguard/io/yaml_file.h"
#include "tissueguard/core/error.h"

namespace tissueguard::io {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[4] = {'T', 'G', 'D', 'S'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 16;

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), the one zlib and PNG use, so that a
// record can be checked with any standard tool.
const std::array<std::uint32_t, 256>& crc_table() {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

std::uint32_t crc32(const unsigned char* data, std::size_t n) {
  const auto& t = crc_table();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = t[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

// The format is little-endian; x86-64 and aarch64 Linux are too, so values are copied as is.
static_assert(sizeof(float) == 4, "f32 records need 4-byte floats");

template <typename T>
void put(std::vector<unsigned char>& buf, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  buf.insert(buf.end(), b, b + sizeof(T));
}

template <typename T>
T get(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

int arms_of(int channels) { return channels - 3; }

/// Bytes after the u32 length field: seed, scenario id, payload, CRC.
std::size_t record_body_bytes(int points, int channels) {
  const std::size_t p = static_cast<std::size_t>(points);
  const std::size_t c = static_cast<std::size_t>(channels);
  const std::size_t k = static_cast<std::size_t>(arms_of(channels));
  return 8 + 4 + 4 * (c * p + 3 * p + 3 * k + 3 * k + 9 * k) + 4;
}

struct Header {
  int points{0};
  int channels{0};
};

Header read_header(std::istream& in, const std::string& path) {
  unsigned char h[kHeaderBytes];
  in.read(reinterpret_cast<char*>(h), kHeaderBytes);
  if (in.gcount() != static_cast<std::streamsize>(kHeaderBytes))
    throw FormatError(path + ": not a tissueguard dataset shard (file shorter than the header)");
  if (std::memcmp(h, kMagic, 4) != 0)
    throw FormatError(path + ": not a tissueguard dataset shard (bad magic, expected TGDS)");
  const auto version = get<std::uint32_t>(h + 4);
  if (version != kVersion)
    throw FormatError(path + ": unsupported dataset version " + std::to_string(version) +
                      " (this build reads version " + std::to_string(kVersion) + ")");
  Header out;
  out.points = static_cast<int>(get<std::uint32_t>(h + 8));
  out.channels = static_cast<int>(get<std::uint32_t>(h + 12));
  if (out.points <= 0 || out.points > (1 << 20))
    throw FormatError(path + ": header: point count " + std::to_string(out.points) +
                      " is out of range");
  if (out.channels != 4 && out.channels != 5)
    throw FormatError(path + ": header: channels " + std::to_string(out.channels) +
                      " (expected 4 single-arm or 5 bimanual)");
  return out;
}

std::string record_where(const std::string& path, std::size_t index) {
  return path + ": record " + std::to_string(index);
}

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// Decodes one record body (seed .. CRC) into a sample; verifies the CRC.
void decode(const std::vector<unsigned char>& body, int points, int channels,
            const std::string& path, std::size_t index, Sample& s) {
  const std::size_t n = body.size();
  const auto stored = get<std::uint32_t>(body.data() + n - 4);
  const auto computed = crc32(body.data(), n - 4);
  if (stored != computed) {
    std::ostringstream m;
    m << record_where(path, index) << ": CRC mismatch (stored 0x" << std::hex << stored
      << ", computed 0x" << computed << "): the file is corrupt";
    throw FormatError(m.str());
  }
  const unsigned char* p = body.data();
  s.seed = get<std::uint64_t>(p);
  p += 8;
  s.scenario_id = get<std::uint32_t>(p);
  p += 4;
  auto read_floats = [&p](float* dst, std::size_t count) {
    std::memcpy(dst, p, count * 4);
    p += count * 4;
  };
  // Channel-major on disk is row-major for a C x P matrix: row c holds channel c.
  s.current.resize(channels, points);
  for (int c = 0; c < channels; ++c)
    for (int i = 0; i < points; ++i) {
      float v;
      read_floats(&v, 1);
      s.current(c, i) = v;
    }
  s.goal.resize(3, points);
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < points; ++i) {
      float v;
      read_floats(&v, 1);
      s.goal(c, i) = v;
    }
  const int k = arms_of(channels);
  s.grasp_m.assign(k, Eigen::Vector3f::Zero());
  s.translation_m.assign(k, Eigen::Vector3f::Zero());
  s.rotation.assign(k, Eigen::Matrix3f::Identity());
  for (int a = 0; a < k; ++a) read_floats(s.grasp_m[a].data(), 3);
  for (int a = 0; a < k; ++a) read_floats(s.translation_m[a].data(), 3);
  for (int a = 0; a < k; ++a)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        float v;
        read_floats(&v, 1);
        s.rotation[a](r, c) = v;
      }
  const std::string problem = sample_problem(s);
  if (!problem.empty()) throw FormatError(record_where(path, index) + ": " + problem);
}

/// Result of scanning a shard: how many whole, CRC-valid records, and where they end.
struct Scan {
  std::size_t records{0};
  std::uintmax_t valid_end{kHeaderBytes};
  bool torn_tail{false};
};

/// Walks the records of an open shard (positioned after the header). A record that runs
/// past the end of the file is a torn tail. With `check_crc`, a CRC mismatch in the last
/// record is also treated as a torn tail (a writer killed between extending the file and
/// writing its bytes leaves zeros), and anywhere else it is corruption (FormatError).
Scan scan(std::istream& in, std::uintmax_t file_size, int points, int channels,
          const std::string& path, bool check_crc) {
  Scan out;
  const std::size_t body = record_body_bytes(points, channels);
  std::vector<unsigned char> buf(body);
  std::uintmax_t pos = kHeaderBytes;
  while (pos < file_size) {
    if (file_size - pos < 4) {
      out.torn_tail = true;
      break;
    }
    unsigned char lb[4];
    in.seekg(static_cast<std::streamoff>(pos));
    in.read(reinterpret_cast<char*>(lb), 4);
    const auto len = get<std::uint32_t>(lb);
    if (file_size - pos - 4 < len) {
      out.torn_tail = true;
      break;
    }
    if (len != body && file_size - pos - 4 < body) {
      // A wrong length in a tail too short for a whole record: torn as well.
      out.torn_tail = true;
      break;
    }
    if (len != body)
      throw FormatError(record_where(path, out.records) + ": record length " +
                        std::to_string(len) + " bytes, expected " + std::to_string(body) +
                        " for " + std::to_string(points) + " points x " +
                        std::to_string(channels) + " channels");
    if (check_crc) {
      in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(body));
      const auto stored = get<std::uint32_t>(buf.data() + body - 4);
      if (stored != crc32(buf.data(), body - 4)) {
        if (pos + 4 + len == file_size) {
          out.torn_tail = true;
          break;
        }
        throw FormatError(record_where(path, out.records) +
                          ": CRC mismatch: the file is corrupt");
      }
    }
    pos += 4 + len;
    out.valid_end = pos;
    ++out.records;
  }
  in.clear();
  return out;
}

}  // namespace

std::string sample_problem(const Sample& s) {
  auto points = [](const Eigen::MatrixXf& m, const char* what) -> std::string {
    for (Eigen::Index i = 0; i < m.cols(); ++i)
      for (Eigen::Index c = 0; c < std::min<Eigen::Index>(3, m.rows()); ++c) {
        const float v = m(c, i);
        if (!std::isfinite(v))
          return std::string(what) + " point " + std::to_string(i) + " is not finite";
        if (std::abs(v) > kMaxCoordinate_m)
          return std::string(what) + " point " + std::to_string(i) + " is " + number(v) +
                 " m from the base (limit " + number(kMaxCoordinate_m) + " m)";
      }
    for (Eigen::Index c = 3; c < m.rows(); ++c)
      for (Eigen::Index i = 0; i < m.cols(); ++i)
        if (m(c, i) != 0.0f && m(c, i) != 1.0f)
          return std::string(what) + " manipulation channel " + std::to_string(c - 3) +
                 " of point " + std::to_string(i) + " is " + number(m(c, i)) + " (0 or 1)";
    return "";
  };
  if (auto p = points(s.current, "current cloud"); !p.empty()) return p;
  if (auto p = points(s.goal, "goal cloud"); !p.empty()) return p;
  for (std::size_t a = 0; a < s.grasp_m.size(); ++a)
    if (!s.grasp_m[a].allFinite() || s.grasp_m[a].cwiseAbs().maxCoeff() > kMaxCoordinate_m)
      return "grasp point " + std::to_string(a) + " is not finite or absurd";
  for (std::size_t a = 0; a < s.translation_m.size(); ++a) {
    const Eigen::Vector3f& t = s.translation_m[a];
    if (!t.allFinite()) return "translation " + std::to_string(a) + " is not finite";
    const double length = t.cast<double>().norm();  // in double: 3e38 f32 squared overflows
    if (length > kMaxTranslation_m)
      return "translation " + std::to_string(a) + " is " + number(length) + " m (limit " +
             number(kMaxTranslation_m) + " m)";
  }
  for (std::size_t a = 0; a < s.rotation.size(); ++a) {
    const Eigen::Matrix3f& r = s.rotation[a];
    if (!r.allFinite()) return "rotation " + std::to_string(a) + " is not finite";
    const float off = (r * r.transpose() - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff();
    if (off > 1e-3f || r.determinant() < 0.0f)
      return "rotation " + std::to_string(a) +
             " is not a rotation matrix (|R R^T - I| = " + number(off) + ")";
  }
  return "";
}

// ---------------------------------------------------------------------------------------
// Writer

DatasetWriter::DatasetWriter(const std::string& path, int points, int channels)
    : path_(path), points_(points), channels_(channels) {
  if (points <= 0) throw FormatError(path + ": point count must be positive");
  if (channels != 4 && channels != 5)
    throw FormatError(path + ": channels must be 4 (single-arm) or 5 (bimanual)");
  std::error_code ec;
  // A file shorter than the header was cut off while being created: start it again.
  const bool exists = fs::exists(path, ec) && fs::file_size(path, ec) >= kHeaderBytes;
  if (exists) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw FormatError(path + ": cannot open shard to resume");
    const auto size = fs::file_size(path);
    Header h = read_header(in, path);
    if (h.points != points || h.channels != channels)
      throw FormatError(path + ": cannot resume: shard holds " + std::to_string(h.points) +
                        " points x " + std::to_string(h.channels) + " channels, asked for " +
                        std::to_string(points) + " x " + std::to_string(channels));
    Scan sc = scan(in, size, points, channels, path, /*check_crc=*/true);
    in.close();
    if (sc.valid_end != size) fs::resize_file(path, sc.valid_end);
    count_ = sc.records;
    out_.open(path, std::ios::binary | std::ios::app);
  } else {
    if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
    out_.open(path, std::ios::binary | std::ios::trunc);
    if (out_) {
      std::vector<unsigned char> h;
      h.insert(h.end(), kMagic, kMagic + 4);
      put<std::uint32_t>(h, kVersion);
      put<std::uint32_t>(h, static_cast<std::uint32_t>(points));
      put<std::uint32_t>(h, static_cast<std::uint32_t>(channels));
      out_.write(reinterpret_cast<const char*>(h.data()), static_cast<std::streamsize>(h.size()));
      out_.flush();
    }
  }
  if (!out_) throw FormatError(path + ": cannot open shard for writing");
}

void DatasetWriter::write(const Sample& s) {
  const int k = arms_of(channels_);
  auto bad = [this](const std::string& what) {
    throw FormatError(path_ + ": record " + std::to_string(count_) + ": " + what);
  };
  if (s.current.rows() != channels_ || s.current.cols() != points_)
    bad("current cloud is " + std::to_string(s.current.rows()) + "x" +
        std::to_string(s.current.cols()) + ", expected " + std::to_string(channels_) + "x" +
        std::to_string(points_));
  if (s.goal.rows() != 3 || s.goal.cols() != points_)
    bad("goal cloud is " + std::to_string(s.goal.rows()) + "x" + std::to_string(s.goal.cols()) +
        ", expected 3x" + std::to_string(points_));
  if (static_cast<int>(s.grasp_m.size()) != k || static_cast<int>(s.translation_m.size()) != k ||
      static_cast<int>(s.rotation.size()) != k)
    bad("expected " + std::to_string(k) + " grasp point(s), translation(s) and rotation(s)");
  const std::string problem = sample_problem(s);
  if (!problem.empty()) bad(problem);

  const std::size_t body = record_body_bytes(points_, channels_);
  std::vector<unsigned char> buf;
  buf.reserve(4 + body);
  put<std::uint32_t>(buf, static_cast<std::uint32_t>(body));
  put<std::uint64_t>(buf, s.seed);
  put<std::uint32_t>(buf, s.scenario_id);
  for (int c = 0; c < channels_; ++c)
    for (int i = 0; i < points_; ++i) put<float>(buf, s.current(c, i));
  for (int c = 0; c < 3; ++c)
    for (int i = 0; i < points_; ++i) put<float>(buf, s.goal(c, i));
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < 3; ++j) put<float>(buf, s.grasp_m[a](j));
  for (int a = 0; a < k; ++a)
    for (int j = 0; j < 3; ++j) put<float>(buf, s.translation_m[a](j));
  for (int a = 0; a < k; ++a)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) put<float>(buf, s.rotation[a](r, c));
  put<std::uint32_t>(buf, crc32(buf.data() + 4, buf.size() - 4));
  out_.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
  if (!out_) throw FormatError(path_ + ": write failed at record " + std::to_string(count_));
  ++count_;
}

void DatasetWriter::flush() {
  out_.flush();
  if (!out_) throw FormatError(path_ + ": flush failed");
}

// ---------------------------------------------------------------------------------------
// Reader

DatasetReader::DatasetReader(const std::string& path, std::ostream* warnings) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.size() > 5 && name.substr(name.size() - 5) == ".tgds")
        files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) throw FormatError(path + ": no dataset shards (*.tgds) in directory");
  } else if (fs::exists(path, ec)) {
    files_.push_back(path);
  } else {
    throw FormatError(path + ": no such dataset file or directory");
  }
  // All shards must agree on the sample shape; read every header up front.
  for (std::size_t i = 0; i < files_.size(); ++i) {
    std::ifstream in(files_[i], std::ios::binary);
    if (!in) throw FormatError(files_[i] + ": cannot open");
    Header h = read_header(in, files_[i]);
    if (i == 0) {
      points_ = h.points;
      channels_ = h.channels;
    } else if (h.points != points_ || h.channels != channels_) {
      throw FormatError(files_[i] + ": shard holds " + std::to_string(h.points) + " points x " +
                        std::to_string(h.channels) + " channels, but " + files_[0] + " holds " +
                        std::to_string(points_) + " x " + std::to_string(channels_));
    }
    // A torn tail (an interrupted writer) is skipped by next(); say so, with the counts,
    // so that a run never trains on less data than it thinks without a word.
    const auto size = fs::file_size(files_[i]);
    const Scan sc = scan(in, size, points_, channels_, files_[i], /*check_crc=*/false);
    records_ += sc.records;
    if (sc.torn_tail) {
      torn_bytes_ += size - sc.valid_end;
      if (warnings)
        *warnings << "warning: " << files_[i] << ": torn tail: " << (size - sc.valid_end)
                  << " bytes after record " << sc.records
                  << " are an incomplete record and are ignored (" << sc.records
                  << " whole records used; an interrupted datagen? run it again to finish)\n";
    }
  }
  if (fs::is_directory(path, ec)) read_identity(path, warnings);
  rewind();
}

void DatasetReader::read_identity(const std::string& dir, std::ostream* warnings) {
  const fs::path file = fs::path(dir) / "dataset.yaml";
  std::error_code ec;
  if (!fs::exists(file, ec)) return;
  identity_ = file.string();
  YAML::Node y;
  try {
    y = load_yaml_file(identity_);
  } catch (const ConfigError& e) {
    throw FormatError(std::string(e.what()) + " (the dataset's identity)");
  }
  auto bad = [&](const std::string& what) -> FormatError {
    return FormatError(identity_ + ": " + what + " (not a tissueguard dataset identity?)");
  };
  if (!y.IsMap()) throw bad("expected a map");
  auto integer = [&](const char* key) -> long {
    const YAML::Node n = y[key];
    long v = -1;
    if (!n || !n.IsScalar()) throw bad(std::string("'") + key + "' is missing");
    try {
      v = n.as<long>();
    } catch (const YAML::Exception&) {
      throw bad(std::string("'") + key + "' is not an integer: '" + n.Scalar() + "'");
    }
    if (v < 0) throw bad(std::string("'") + key + "' is negative");
    return v;
  };
  if (!y["format"] || !y["format"].IsScalar() || y["format"].Scalar() != "tgds-1")
    throw bad("'format' is not tgds-1");
  if (integer("points") != points_ || integer("channels") != channels_)
    throw FormatError(identity_ + ": says " + std::to_string(integer("points")) + " points x " +
                      std::to_string(integer("channels")) + " channels, the shards hold " +
                      std::to_string(points_) + " x " + std::to_string(channels_));
  scenario_ids_.insert(static_cast<std::uint32_t>(integer("scenario_id")));
  if (const YAML::Node ids = y["scenario_ids"]) {
    if (!ids.IsSequence()) throw bad("'scenario_ids' is not a list");
    for (const auto& n : ids) {
      try {
        scenario_ids_.insert(n.as<std::uint32_t>());
      } catch (const YAML::Exception&) {
        throw bad("'scenario_ids' holds '" +
                  (n.IsScalar() ? n.Scalar() : std::string("a non-number")) + "'");
      }
    }
  }
  const long count = integer("count");
  if (warnings && static_cast<long>(records_) < count)
    *warnings << "warning: " << dir << ": " << records_
              << " whole samples in the shards, dataset.yaml asks for " << count
              << " (unfinished shards?)\n";
}

bool DatasetReader::open_next() {
  while (file_index_ < files_.size()) {
    if (in_.is_open()) in_.close();
    in_.clear();
    in_.open(files_[file_index_], std::ios::binary);
    if (!in_) throw FormatError(files_[file_index_] + ": cannot open");
    read_header(in_, files_[file_index_]);
    record_index_ = 0;
    return true;
  }
  return false;
}

void DatasetReader::rewind() {
  file_index_ = 0;
  record_index_ = 0;
  if (!open_next()) throw FormatError("dataset: no shards");
}

bool DatasetReader::next(Sample& out) {
  const std::size_t body = record_body_bytes(points_, channels_);
  std::vector<unsigned char> buf(body);
  while (file_index_ < files_.size()) {
    const std::string& path = files_[file_index_];
    unsigned char lb[4];
    in_.read(reinterpret_cast<char*>(lb), 4);
    const bool whole_len = in_.gcount() == 4;
    if (whole_len) {
      const auto len = get<std::uint32_t>(lb);
      in_.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(body));
      const bool whole = in_.gcount() == static_cast<std::streamsize>(body);
      // A length that disagrees with the header is corruption unless the record is also cut
      // short (a torn tail, e.g. a file extended with zeros by a killed writer).
      if (len != body && whole)
        throw FormatError(record_where(path, record_index_) + ": record length " +
                          std::to_string(len) + " bytes, expected " + std::to_string(body));
      if (whole) {
        decode(buf, points_, channels_, path, record_index_, out);
        if (!scenario_ids_.empty() && !scenario_ids_.count(out.scenario_id))
          throw FormatError(record_where(path, record_index_) + ": scenario id " +
                            std::to_string(out.scenario_id) + " is not one of " + identity_ +
                            "'s scenarios");
        ++record_index_;
        return true;
      }
    }
    // End of this shard (cleanly, or a torn tail left by an interrupted writer: ignored).
    ++file_index_;
    if (!open_next()) break;
  }
  return false;
}

std::size_t DatasetReader::count() {
  std::size_t total = 0;
  for (const auto& f : files_) {
    std::ifstream in(f, std::ios::binary);
    if (!in) throw FormatError(f + ": cannot open");
    read_header(in, f);
    total += scan(in, fs::file_size(f), points_, channels_, f, /*check_crc=*/false).records;
  }
  return total;
}

std::uint32_t record_crc32(const unsigned char* data, std::size_t n) { return crc32(data, n); }

std::uintmax_t shard_bytes(int points, int channels, std::size_t records) {
  return kHeaderBytes + records * (4 + record_body_bytes(points, channels));
}

std::string shard_file_name(int index, int count) {
  char name[64];
  std::snprintf(name, sizeof(name), "shard-%04d-of-%04d.tgds", index, count);
  return name;
}

Sample synthetic_rigid_sample(const Eigen::MatrixXf& current, std::uint64_t seed, std::mt19937& rng) {
  std::uniform_real_distribution<float> ut(-0.01f, 0.01f), ua(-0.2f, 0.2f);
  Sample s;
  s.seed = seed;
  s.current = current;
  const float tx = ut(rng), ty = ut(rng), tz = ut(rng);
  const Eigen::Vector3f t(tx, ty, tz);
  const Eigen::Matrix3f r = Eigen::AngleAxisf(ua(rng), Eigen::Vector3f::UnitZ()).toRotationMatrix();
  s.goal = (r * current.topRows(3)).colwise() + t;
  s.grasp_m = {Eigen::Vector3f(0.03f, 0.0f, 0.02f)};
  s.translation_m = {t};
  s.rotation = {r};
  return s;
}

}  // namespace tissueguard::io
