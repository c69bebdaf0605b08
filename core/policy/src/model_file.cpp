#include "tissueguard/policy/model_file.h"

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <type_traits>
#include <cstdio>
#include <cstring>
#include <limits>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/io/yaml_file.h"

namespace tissueguard::policy {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'T', 'G', 'D', 'N', 'M', 'O', 'D', 'L'};
constexpr std::uint32_t kVersion = 1;

const std::array<std::uint32_t, 256>& crc_table() {
  static const std::array<std::uint32_t, 256> t = [] {
    std::array<std::uint32_t, 256> r{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      r[i] = c;
    }
    return r;
  }();
  return t;
}

void emit_architecture(YAML::Emitter& e, const Architecture& a) {
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << a.name;
  e << YAML::Key << "points" << YAML::Value << a.points;
  e << YAML::Key << "current_channels" << YAML::Value << a.current_channels;
  e << YAML::Key << "arms" << YAML::Value << a.arms;
  e << YAML::Key << "levels" << YAML::Value << YAML::BeginSeq;
  for (const auto& l : a.levels) {
    e << YAML::Flow << YAML::BeginMap;
    e << YAML::Key << "centres" << YAML::Value << l.centres;
    e << YAML::Key << "neighbours" << YAML::Value << l.neighbours;
    e << YAML::Key << "mlp" << YAML::Value << YAML::Flow << l.mlp;
    e << YAML::Key << "bandwidth_m" << YAML::Value << l.bandwidth_m;
    e << YAML::Key << "group_all" << YAML::Value << l.group_all;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  e << YAML::Key << "weightnet_hidden" << YAML::Value << YAML::Flow << a.weightnet_hidden;
  e << YAML::Key << "weight_channels" << YAML::Value << a.weight_channels;
  e << YAML::Key << "densitynet_hidden" << YAML::Value << YAML::Flow << a.densitynet_hidden;
  e << YAML::Key << "head_hidden" << YAML::Value << YAML::Flow << a.head_hidden;
  // Written only when on, so that files of the reference family stay as they were.
  if (a.cross_offsets) e << YAML::Key << "cross_offsets" << YAML::Value << true;
  if (a.grasp_centred) e << YAML::Key << "grasp_centred" << YAML::Value << true;
  e << YAML::EndMap;
}

template <typename T>
T need(const YAML::Node& n, const std::string& key, const std::string& where) {
  // Subscripting a scalar or a list throws past every check: a map is said first.
  if (!n.IsMap()) throw ModelError(where + ": expected a map with field '" + key + "'");
  const YAML::Node v = n[key];
  if (!v) throw ModelError(where + ": missing field '" + key + "'");
  T out{};
  try {
    out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ModelError(where + ": field '" + key + "' has the wrong type");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(out)) throw ModelError(where + ": field '" + key + "' must be finite");
  }
  return out;
}

// The last bin of a histogram is open: its upper bound may be .inf, never NaN.
double need_upper_bound(const YAML::Node& n, const std::string& key, const std::string& where) {
  if (!n.IsMap()) throw ModelError(where + ": expected a map with field '" + key + "'");
  const YAML::Node v = n[key];
  if (v && v.IsScalar() && (v.Scalar() == ".inf" || v.Scalar() == ".Inf"))
    return std::numeric_limits<double>::infinity();
  return need<double>(n, key, where);
}

Architecture parse_architecture(const YAML::Node& n, const std::string& where) {
  if (!n || !n.IsMap()) throw ModelError(where + ": missing 'architecture' map");
  const std::string w = where + ": architecture";
  Architecture a;
  a.name = need<std::string>(n, "name", w);
  a.points = need<int>(n, "points", w);
  a.current_channels = need<int>(n, "current_channels", w);
  a.arms = need<int>(n, "arms", w);
  const YAML::Node levels = n["levels"];
  if (!levels || !levels.IsSequence()) throw ModelError(w + ": missing 'levels' list");
  for (std::size_t i = 0; i < levels.size(); ++i) {
    const std::string wl = w + ".levels[" + std::to_string(i) + "]";
    SetAbstractionSpec l;
    l.centres = need<int>(levels[i], "centres", wl);
    l.neighbours = need<int>(levels[i], "neighbours", wl);
    l.mlp = need<std::vector<int>>(levels[i], "mlp", wl);
    l.bandwidth_m = need<double>(levels[i], "bandwidth_m", wl);
    l.group_all = need<bool>(levels[i], "group_all", wl);
    a.levels.push_back(l);
  }
  a.weightnet_hidden = need<std::vector<int>>(n, "weightnet_hidden", w);
  a.weight_channels = need<int>(n, "weight_channels", w);
  a.densitynet_hidden = need<std::vector<int>>(n, "densitynet_hidden", w);
  a.head_hidden = need<std::vector<int>>(n, "head_hidden", w);
  // Model files written before the field existed have none: their towers see no offsets.
  if (n["cross_offsets"]) a.cross_offsets = need<bool>(n, "cross_offsets", w);
  if (n["grasp_centred"]) a.grasp_centred = need<bool>(n, "grasp_centred", w);
  try {
    a.validate();
  } catch (const ModelError& e) {
    throw ModelError(where + ": " + e.what());
  }
  return a;
}

YAML::Node parse_yaml(const std::string& text, const std::string& where) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ModelError(where + ": unreadable YAML: " + e.what());
  }
}

// Bounds-checked little-endian reader over a byte buffer.
class Reader {
 public:
  Reader(const std::vector<char>& b, std::size_t end, std::string where)
      : b_(b), end_(end), where_(std::move(where)) {}
  void bytes(void* out, std::size_t n, const char* what) {
    if (n > end_ - pos_) throw ModelError(where_ + ": truncated while reading " + what);
    std::memcpy(out, b_.data() + pos_, n);
    pos_ += n;
  }
  template <typename T>
  T get(const char* what) {
    T v;
    bytes(&v, sizeof v, what);
    return v;
  }
  std::string str(std::size_t n, const char* what) {
    std::string s(n, '\0');
    bytes(s.data(), n, what);
    return s;
  }
  std::size_t left() const { return end_ - pos_; }

 private:
  const std::vector<char>& b_;
  std::size_t end_;
  std::size_t pos_{0};
  std::string where_;
};

// One bounded read: the size comes from the file system before anything is allocated, a
// link to a device (/dev/zero) is not a model file, and `expected` (the manifest's stated
// size, 0 where it states none) must match exactly.
std::vector<char> read_all(const std::string& path, std::uint64_t expected = 0) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw ModelError(path + ": file not found");
  if (fs::is_directory(st)) throw ModelError(path + ": is a directory, expected a model file");
  if (!fs::is_regular_file(st)) throw ModelError(path + ": not a regular file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw ModelError(path + ": cannot read its size: " + ec.message());
  if (expected != 0 && size != expected)
    throw ModelError(path + ": " + (size < expected ? "truncated" : "padded") + ": " +
                     std::to_string(size) + " bytes, the manifest states " +
                     std::to_string(expected));
  if (size > kMaxModelFileBytes)
    throw ModelError(path + ": " + std::to_string(size) + " bytes, more than a model file holds (" +
                     std::to_string(kMaxModelFileBytes >> 20) + " MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open");
  std::vector<char> b(static_cast<std::size_t>(size));
  in.read(b.data(), static_cast<std::streamsize>(b.size()));
  if (static_cast<std::uintmax_t>(in.gcount()) != size)
    throw ModelError(path + ": changed while it was read");
  return b;
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc) {
  const auto& t = crc_table();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = t[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

std::uint32_t member_file_crc32(const std::string& path) {
  const auto b = read_all(path);
  if (b.size() < 4) throw ModelError(path + ": truncated");
  const std::uint32_t c = crc32(b.data(), b.size() - 4);
  std::uint32_t stored;
  std::memcpy(&stored, b.data() + b.size() - 4, 4);
  if (c != stored) throw ModelError(path + ": corrupt (CRC mismatch)");
  return c;
}

std::string metadata_to_yaml(const ModelMetadata& m) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "tissueguard-deformernet-member";
  e << YAML::Key << "architecture" << YAML::Value;
  emit_architecture(e, m.architecture);
  e << YAML::Key << "translation_unit" << YAML::Value << m.translation_unit;
  e << YAML::Key << "rotation_encoding" << YAML::Value << m.rotation_encoding;
  e << YAML::Key << "input_unit" << YAML::Value << m.input_unit;
  e << YAML::Key << "seed" << YAML::Value << m.seed;
  e << YAML::Key << "member_index" << YAML::Value << m.member_index;
  e << YAML::Key << "dropout_rate" << YAML::Value << m.dropout_rate;
  e << YAML::Key << "data_identity" << YAML::Value << m.data_identity;
  e << YAML::Key << "epochs" << YAML::Value << m.epochs;
  e << YAML::Key << "val_position_mm" << YAML::Value << m.val_position_mm;
  e << YAML::Key << "val_rotation_deg" << YAML::Value << m.val_rotation_deg;
  e << YAML::Key << "created" << YAML::Value << m.created;
  e << YAML::Key << "source" << YAML::Value << m.source;
  e << YAML::EndMap;
  return e.c_str();
}

ModelMetadata metadata_from_yaml(const std::string& text, const std::string& where) {
  const YAML::Node n = parse_yaml(text, where);
  if (!n.IsMap()) throw ModelError(where + ": metadata is not a map");
  if (need<std::string>(n, "format", where) != "tissueguard-deformernet-member")
    throw ModelError(where + ": metadata format is not tissueguard-deformernet-member");
  ModelMetadata m;
  m.architecture = parse_architecture(n["architecture"], where);
  m.translation_unit = need<std::string>(n, "translation_unit", where);
  m.rotation_encoding = need<std::string>(n, "rotation_encoding", where);
  m.input_unit = need<std::string>(n, "input_unit", where);
  if (m.translation_unit != "mm") throw ModelError(where + ": translation_unit must be mm");
  if (m.input_unit != "m") throw ModelError(where + ": input_unit must be m");
  if (m.rotation_encoding != "6d-gram-schmidt-columns")
    throw ModelError(where + ": unknown rotation_encoding '" + m.rotation_encoding + "'");
  m.seed = need<long>(n, "seed", where);
  m.member_index = need<int>(n, "member_index", where);
  m.dropout_rate = need<double>(n, "dropout_rate", where);
  m.data_identity = need<std::string>(n, "data_identity", where);
  m.epochs = need<int>(n, "epochs", where);
  m.val_position_mm = need<double>(n, "val_position_mm", where);
  m.val_rotation_deg = need<double>(n, "val_rotation_deg", where);
  m.created = need<std::string>(n, "created", where);
  m.source = need<std::string>(n, "source", where);
  return m;
}

void write_member_file(const std::string& path, const ModelMetadata& meta,
                       const TensorMap& tensors) {
  std::vector<char> b;
  auto put = [&b](const void* p, std::size_t n) {
    const char* c = static_cast<const char*>(p);
    b.insert(b.end(), c, c + n);
  };
  auto put32 = [&](std::uint32_t v) { put(&v, 4); };
  put(kMagic, 8);
  put32(kVersion);
  const std::uint64_t length_placeholder = 0;
  put(&length_placeholder, 8);
  const std::string yaml = metadata_to_yaml(meta);
  put32(static_cast<std::uint32_t>(yaml.size()));
  put(yaml.data(), yaml.size());
  put32(static_cast<std::uint32_t>(tensors.size()));
  for (const auto& [name, t] : tensors) {
    long n = 1;
    for (long d : t.shape) n *= d;
    if (n != static_cast<long>(t.data.size()))
      throw ModelError(path + ": tensor '" + name + "' data does not match its shape");
    put32(static_cast<std::uint32_t>(name.size()));
    put(name.data(), name.size());
    put32(static_cast<std::uint32_t>(t.shape.size()));
    for (long d : t.shape) {
      const std::int64_t d64 = d;
      put(&d64, 8);
    }
    put(t.data.data(), t.data.size() * sizeof(float));
  }
  const std::uint64_t total = b.size() + 4;
  std::memcpy(b.data() + 12, &total, 8);
  const std::uint32_t c = crc32(b.data(), b.size());
  put32(c);
  // A temporary renamed into place once written, flushed and synced: an interrupted or
  // failed write never leaves a half file under the real name.
  io::write_file(path, std::string(b.data(), b.size()));
}

std::uint32_t read_member_file(const std::string& path, ModelMetadata& meta, TensorMap& tensors,
                               std::uint64_t expected_bytes) {
  const auto b = read_all(path, expected_bytes);
  if (b.size() < 8 + 4 + 8 + 4 || std::memcmp(b.data(), kMagic, 8) != 0)
    throw ModelError(path + ": not a tissueguard model file (bad magic)");
  std::uint32_t version;
  std::memcpy(&version, b.data() + 8, 4);
  if (version != kVersion)
    throw ModelError(path + ": unsupported format version " + std::to_string(version));
  std::uint64_t total;
  std::memcpy(&total, b.data() + 12, 8);
  if (total != b.size())
    throw ModelError(path + ": truncated or padded: " + std::to_string(b.size()) +
                     " bytes, header says " + std::to_string(total));
  std::uint32_t stored_crc;
  std::memcpy(&stored_crc, b.data() + b.size() - 4, 4);
  if (crc32(b.data(), b.size() - 4) != stored_crc)
    throw ModelError(path + ": corrupt (CRC mismatch)");
  Reader r(b, b.size() - 4, path);
  r.str(8, "magic");
  r.get<std::uint32_t>("version");
  r.get<std::uint64_t>("length");
  const auto meta_len = r.get<std::uint32_t>("metadata length");
  meta = metadata_from_yaml(r.str(meta_len, "metadata"), path);
  const auto count = r.get<std::uint32_t>("tensor count");
  tensors.clear();
  for (std::uint32_t i = 0; i < count; ++i) {
    const auto name_len = r.get<std::uint32_t>("tensor name length");
    const std::string name = r.str(name_len, "tensor name");
    const auto rank = r.get<std::uint32_t>("tensor rank");
    if (rank > 8)
      throw ModelError(path + ": tensor '" + name + "' has rank " + std::to_string(rank));
    StoredTensor t;
    long n = 1;
    for (std::uint32_t d = 0; d < rank; ++d) {
      const auto dim = r.get<std::int64_t>("tensor shape");
      if (dim < 0 || dim > (1L << 30))
        throw ModelError(path + ": tensor '" + name + "' has a bad shape");
      t.shape.push_back(dim);
      n *= dim;
    }
    if (static_cast<std::size_t>(n) * sizeof(float) > r.left())
      throw ModelError(path + ": truncated in tensor '" + name + "'");
    t.data.resize(static_cast<std::size_t>(n));
    r.bytes(t.data.data(), t.data.size() * sizeof(float), "tensor data");
    // A CRC says the bytes are the ones written, not that they are weights: a NaN would
    // propagate through every prediction of this member, and 1e30 would dominate them.
    for (std::size_t k = 0; k < t.data.size(); ++k) {
      const float w = t.data[k];
      if (!std::isfinite(w))
        throw ModelError(path + ": tensor '" + name + "' element " + std::to_string(k) +
                         " is not finite");
      if (std::fabs(w) > kMaxWeightMagnitude)
        throw ModelError(path + ": tensor '" + name + "' element " + std::to_string(k) + " is " +
                         std::to_string(w) + ", beyond the weights' sane magnitude " +
                         std::to_string(kMaxWeightMagnitude));
    }
    if (tensors.count(name)) throw ModelError(path + ": tensor '" + name + "' given twice");
    tensors[name] = std::move(t);
  }
  if (r.left() != 0) throw ModelError(path + ": trailing bytes after the tensors");
  // The tensors must be exactly the architecture's parameters.
  std::set<std::string> expected;
  for (const auto& spec : parameter_specs(meta.architecture)) {
    expected.insert(spec.name);
    auto it = tensors.find(spec.name);
    if (it == tensors.end()) throw ModelError(path + ": missing tensor '" + spec.name + "'");
    if (it->second.shape != spec.shape)
      throw ModelError(path + ": tensor '" + spec.name + "' has the wrong shape for architecture " +
                       meta.architecture.name);
  }
  for (const auto& [name, t] : tensors)
    if (!expected.count(name)) throw ModelError(path + ": unexpected tensor '" + name + "'");
  return stored_crc;
}

void write_manifest(const std::string& dir, const Manifest& m) {
  YAML::Emitter e;
  e.SetDoublePrecision(17);
  e << YAML::Comment("tissueguard DeformerNet ensemble (docs/policy.md)");
  e << YAML::BeginMap;
  e << YAML::Key << "format" << YAML::Value << "tissueguard-deformernet-ensemble";
  e << YAML::Key << "architecture" << YAML::Value;
  emit_architecture(e, m.architecture);
  e << YAML::Key << "translation_unit" << YAML::Value << m.translation_unit;
  e << YAML::Key << "input_unit" << YAML::Value << m.input_unit;
  e << YAML::Key << "data_identity" << YAML::Value << m.data_identity;
  e << YAML::Key << "created" << YAML::Value << m.created;
  e << YAML::Key << "dropout_rate" << YAML::Value << m.dropout_rate;
  e << YAML::Key << "members" << YAML::Value << YAML::BeginSeq;
  for (const auto& mm : m.members) {
    e << YAML::BeginMap;
    e << YAML::Key << "file" << YAML::Value << mm.file;
    e << YAML::Key << "seed" << YAML::Value << mm.seed;
    e << YAML::Key << "crc32" << YAML::Value << mm.crc32;
    if (mm.bytes != 0) e << YAML::Key << "bytes" << YAML::Value << mm.bytes;
    e << YAML::Key << "val_position_mm" << YAML::Value << mm.val_position_mm;
    e << YAML::Key << "val_rotation_deg" << YAML::Value << mm.val_rotation_deg;
    e << YAML::EndMap;
  }
  e << YAML::EndSeq;
  if (m.probe_min_pairwise_mm > 0)
    e << YAML::Key << "probe_min_pairwise_mm" << YAML::Value << m.probe_min_pairwise_mm;
  if (m.validation.present) {
    const ManifestValidation& v = m.validation;
    e << YAML::Key << "validation" << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "samples" << YAML::Value << v.samples;
    e << YAML::Key << "ensemble_position_mm" << YAML::Value << v.ensemble_position_mm;
    e << YAML::Key << "ensemble_rotation_deg" << YAML::Value << v.ensemble_rotation_deg;
    e << YAML::Key << "trivial_position_mm" << YAML::Value << v.trivial_position_mm;
    e << YAML::Key << "trivial_rotation_deg" << YAML::Value << v.trivial_rotation_deg;
    if (!v.bins.empty()) {
      e << YAML::Key << "by_true_translation_mm" << YAML::Value << YAML::BeginSeq;
      for (const auto& b : v.bins)
        e << YAML::Flow << YAML::BeginMap << YAML::Key << "lo" << YAML::Value << b.lo_mm
          << YAML::Key << "hi" << YAML::Value << b.hi_mm << YAML::Key << "samples" << YAML::Value
          << b.samples << YAML::Key << "ensemble_position_mm" << YAML::Value
          << b.ensemble_position_mm << YAML::Key << "ensemble_rotation_deg" << YAML::Value
          << b.ensemble_rotation_deg << YAML::Key << "trivial_position_mm" << YAML::Value
          << b.trivial_position_mm << YAML::Key << "trivial_rotation_deg" << YAML::Value
          << b.trivial_rotation_deg << YAML::EndMap;
      e << YAML::EndSeq;
    }
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  if (!e.good())
    throw ModelError(dir + "/manifest.yaml: cannot emit the manifest: " + e.GetLastError());
  io::write_file((fs::path(dir) / "manifest.yaml").string(), std::string(e.c_str()) + "\n");
}

Manifest read_manifest(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw ModelError(dir + ": ensemble directory not found");
  const std::string path = (fs::path(dir) / "manifest.yaml").string();
  if (!fs::exists(path, ec)) throw ModelError(path + ": manifest not found");
  // The strict loader: a key given twice (the loader would keep one silently) is refused.
  // One read: the identity is the CRC of the very text parsed.
  YAML::Node n;
  std::string text;
  try {
    text = io::read_yaml_text(path);
    n = io::parse_yaml_text(text, path);
  } catch (const ConfigError& e) {
    throw ModelError(e.what());
  }
  if (!n.IsMap()) throw ModelError(path + ": not a map");
  if (need<std::string>(n, "format", path) != "tissueguard-deformernet-ensemble")
    throw ModelError(path + ": format is not tissueguard-deformernet-ensemble");
  Manifest m;
  {
    char hex[16];
    std::snprintf(hex, sizeof hex, "%08x", crc32(text.data(), text.size()));
    const fs::path abs = fs::weakly_canonical(fs::absolute(dir, ec), ec);
    m.identity = (abs.empty() ? dir : abs.string()) + " (manifest crc32 " + hex + ")";
  }
  m.architecture = parse_architecture(n["architecture"], path);
  m.translation_unit = need<std::string>(n, "translation_unit", path);
  m.input_unit = need<std::string>(n, "input_unit", path);
  if (m.translation_unit != "mm") throw ModelError(path + ": translation_unit must be mm");
  if (m.input_unit != "m") throw ModelError(path + ": input_unit must be m");
  m.data_identity = need<std::string>(n, "data_identity", path);
  m.created = need<std::string>(n, "created", path);
  m.dropout_rate = need<double>(n, "dropout_rate", path);
  if (m.dropout_rate < 0 || m.dropout_rate >= 1)
    throw ModelError(path + ": dropout_rate must lie in [0, 1)");
  const YAML::Node members = n["members"];
  if (!members || !members.IsSequence() || members.size() == 0)
    throw ModelError(path + ": 'members' must be a non-empty list");
  for (std::size_t i = 0; i < members.size(); ++i) {
    const std::string w = path + ": members[" + std::to_string(i) + "]";
    ManifestMember mm;
    mm.file = need<std::string>(members[i], "file", w);
    mm.seed = need<long>(members[i], "seed", w);
    mm.crc32 = need<std::uint32_t>(members[i], "crc32", w);
    mm.val_position_mm = need<double>(members[i], "val_position_mm", w);
    mm.val_rotation_deg = need<double>(members[i], "val_rotation_deg", w);
    // Manifests written before the field existed state no size: the reader's bound applies.
    if (members[i]["bytes"]) mm.bytes = need<std::uint64_t>(members[i], "bytes", w);
    for (const auto& other : m.members)
      if (other.file == mm.file) throw ModelError(w + ": file " + mm.file + " is listed twice");
    m.members.push_back(mm);
  }
  if (n["probe_min_pairwise_mm"]) {
    m.probe_min_pairwise_mm = need<double>(n, "probe_min_pairwise_mm", path);
    if (m.probe_min_pairwise_mm < 0)
      throw ModelError(path + ": probe_min_pairwise_mm must not be negative");
  }
  if (const YAML::Node v = n["validation"]) {
    const std::string w = path + ": validation";
    if (!v.IsMap()) throw ModelError(w + " must be a map");
    m.validation.present = true;
    m.validation.samples = need<long>(v, "samples", w);
    m.validation.ensemble_position_mm = need<double>(v, "ensemble_position_mm", w);
    m.validation.ensemble_rotation_deg = need<double>(v, "ensemble_rotation_deg", w);
    m.validation.trivial_position_mm = need<double>(v, "trivial_position_mm", w);
    m.validation.trivial_rotation_deg = need<double>(v, "trivial_rotation_deg", w);
    if (const YAML::Node bins = v["by_true_translation_mm"]) {
      if (!bins.IsSequence()) throw ModelError(w + ".by_true_translation_mm must be a list");
      for (std::size_t i = 0; i < bins.size(); ++i) {
        const std::string wb = w + ".by_true_translation_mm[" + std::to_string(i) + "]";
        ValidationBin b;
        b.lo_mm = need<double>(bins[i], "lo", wb);
        b.hi_mm = need_upper_bound(bins[i], "hi", wb);
        b.samples = need<long>(bins[i], "samples", wb);
        b.ensemble_position_mm = need<double>(bins[i], "ensemble_position_mm", wb);
        b.ensemble_rotation_deg = need<double>(bins[i], "ensemble_rotation_deg", wb);
        b.trivial_position_mm = need<double>(bins[i], "trivial_position_mm", wb);
        b.trivial_rotation_deg = need<double>(bins[i], "trivial_rotation_deg", wb);
        m.validation.bins.push_back(b);
      }
    }
  }
  return m;
}

}  // namespace tissueguard::policy
