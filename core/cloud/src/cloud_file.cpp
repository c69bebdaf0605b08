#include "tissueguard/cloud/cloud_file.h"

#include <pcl/io/lzf.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "tissueguard/core/error.h"

// Both formats are read here, not by PCL: PCL's readers trust their headers (fuzzing and
// crafted files made them crash, abort on an assertion, allocate gigabytes from a 114-byte
// file, or read counts that disagree with the data without a word). Every size a header
// declares is multiplied with overflow checks and compared with the bytes the file really
// holds before anything is allocated.

namespace tissueguard::cloud {

namespace {
using u64 = std::uint64_t;

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string str(u64 v) { return std::to_string(v); }

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// a x b of header sizes, refused when it does not fit in 64 bits.
u64 mul(const std::string& path, u64 a, u64 b, const std::string& what) {
  u64 out = 0;
  if (__builtin_mul_overflow(a, b, &out))
    throw FormatError(path + ": " + what + " overflows (" + str(a) + " x " + str(b) + ")");
  return out;
}

u64 add(const std::string& path, u64 a, u64 b, const std::string& what) {
  u64 out = 0;
  if (__builtin_add_overflow(a, b, &out))
    throw FormatError(path + ": " + what + " overflows (" + str(a) + " + " + str(b) + ")");
  return out;
}

// The whole file: its real length is what every declared size is checked against.
std::string read_bytes(const std::string& path) {
  // A directory opens but throws on the first read (libstdc++), a FIFO blocks the open.
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
    throw FormatError(path + ": is not a regular file (a point-cloud file was expected)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path + ": cannot open point-cloud file");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw FormatError(path + ": cannot read point-cloud file");
  return bytes;
}

// One line from `pos` without its '\n' (and a '\r' before it); false at the end.
bool next_line(const std::string& bytes, std::size_t& pos, std::string& line) {
  if (pos >= bytes.size()) return false;
  std::size_t end = bytes.find('\n', pos);
  if (end == std::string::npos) end = bytes.size();
  line.assign(bytes, pos, end - pos);
  pos = end < bytes.size() ? end + 1 : end;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

void split(const std::string& line, std::vector<std::string>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) out.emplace_back(line, i, j - i);
    i = j;
  }
}

// Anything but whitespace after the declared data is junk, not padding.
bool only_space_from(const std::string& bytes, std::size_t pos) {
  return std::all_of(bytes.begin() + static_cast<std::ptrdiff_t>(std::min(pos, bytes.size())),
                     bytes.end(), [](char c) { return c == '\n' || is_space(c); });
}

// A header count: digits only and at most 9 of them (std::stol would take '12\xbd' as 12
// where another reader sees another number; nine digits keep every product in 64 bits).
u64 header_count(const std::string& path, const std::string& what, const std::string& text) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string::npos)
    throw FormatError(path + ": " + what + " '" + text.substr(0, 20) +
                      "' is not a non-negative integer (at most 9 digits)");
  return std::stoull(text);
}

// The scalar types both formats declare.
enum class Scalar { I8, U8, I16, U16, I32, U32, I64, U64, F32, F64 };

std::size_t bytes_of(Scalar t) {
  switch (t) {
    case Scalar::I8:
    case Scalar::U8:
      return 1;
    case Scalar::I16:
    case Scalar::U16:
      return 2;
    case Scalar::I32:
    case Scalar::U32:
    case Scalar::F32:
      return 4;
    default:
      return 8;
  }
}

bool is_float(Scalar t) { return t == Scalar::F32 || t == Scalar::F64; }

// Range of an integer type as (min, max) in long double (exact for all of them).
std::pair<long double, long double> int_range(Scalar t) {
  switch (t) {
    case Scalar::I8:
      return {-128.0L, 127.0L};
    case Scalar::U8:
      return {0.0L, 255.0L};
    case Scalar::I16:
      return {-32768.0L, 32767.0L};
    case Scalar::U16:
      return {0.0L, 65535.0L};
    case Scalar::I32:
      return {-2147483648.0L, 2147483647.0L};
    case Scalar::U32:
      return {0.0L, 4294967295.0L};
    case Scalar::I64:
      return {-9223372036854775808.0L, 9223372036854775807.0L};
    default:
      return {0.0L, 18446744073709551615.0L};
  }
}

// A text value of a declared type: the whole token, inside the type's range. Empty when it
// is, else why not. NaN and infinities are values of the float types.
std::string parse_value(const std::string& token, Scalar t, double& out) {
  const char* s = token.c_str();
  char* end = nullptr;
  errno = 0;
  if (is_float(t)) {
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0') return "is not a number";
    if ((errno == ERANGE && std::isinf(v)) ||
        (t == Scalar::F32 && std::isfinite(v) && std::abs(v) > static_cast<double>(FLT_MAX)))
      return "is out of range for its " + std::string(t == Scalar::F32 ? "4" : "8") +
             "-byte float type";
    out = v;
    return "";
  }
  const auto [lo, hi] = int_range(t);
  // Signed parsing for a '-' even in an unsigned type (strtoull would wrap '-1' round).
  const long double v = lo < 0 || token[0] == '-'
                            ? static_cast<long double>(std::strtoll(s, &end, 10))
                            : static_cast<long double>(std::strtoull(s, &end, 10));
  if (end == s || *end != '\0') return "is not an integer";
  if (errno == ERANGE || v < lo || v > hi)
    return "is out of range for its " + str(bytes_of(t)) + "-byte " +
           std::string(lo < 0 ? "signed" : "unsigned") + " type";
  out = static_cast<double>(v);
  return "";
}

template <typename T>
T load(const unsigned char* p, bool swap) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// One binary value as a double; `swap` for data of the other byte order (x86-64 and aarch64
// Linux are little-endian).
double value_at(const unsigned char* p, Scalar t, bool swap) {
  switch (t) {
    case Scalar::I8:
      return load<std::int8_t>(p, swap);
    case Scalar::U8:
      return load<std::uint8_t>(p, swap);
    case Scalar::I16:
      return load<std::int16_t>(p, swap);
    case Scalar::U16:
      return load<std::uint16_t>(p, swap);
    case Scalar::I32:
      return load<std::int32_t>(p, swap);
    case Scalar::U32:
      return load<std::uint32_t>(p, swap);
    case Scalar::I64:
      return static_cast<double>(load<std::int64_t>(p, swap));
    case Scalar::U64:
      return static_cast<double>(load<std::uint64_t>(p, swap));
    case Scalar::F32:
      return load<float>(p, swap);
    default:
      return load<double>(p, swap);
  }
}

// The frame being filled; every coordinate is checked against the physical bound as it is
// read (NaN is a hole of an organised cloud, kept: users drop such points).
struct Points {
  const std::string& path;
  CameraFrame frame;

  // `room`: the most points the data can hold, which bounds what is allocated (a header's
  // count may be anything until the data has been read).
  Points(const std::string& p, u64 n, u64 room) : path(p) {
    frame.points_m.resize(3, static_cast<Eigen::Index>(std::min(n, room)));
    frame.frame_id = p;
  }

  void set(u64 i, const std::array<double, 3>& xyz) {
    if (i >= static_cast<u64>(frame.points_m.cols()))
      throw FormatError(path + ": point " + str(i + 1) + " does not fit in the file's data");
    for (int c = 0; c < 3; ++c) {
      const double v = xyz[static_cast<std::size_t>(c)];
      if (!std::isnan(v) && !(std::abs(v) <= static_cast<double>(kMaxCloudCoordinate_m)))
        throw FormatError(path + ": point " + str(i + 1) + " has " + std::string(1, "xyz"[c]) +
                          " = " + number(v) + " m, beyond the bound of a tissue scene (|x|, |y|, " +
                          "|z| <= " + number(kMaxCloudCoordinate_m) + " m)");
      frame.points_m(c, static_cast<Eigen::Index>(i)) = static_cast<float>(v);
    }
  }
};

// ---------------------------------------------------------------------------------- PCD

struct PcdField {
  std::string name;
  Scalar type{Scalar::F32};
  u64 size{4}, count{1};
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::array<std::size_t, 3> xyz{};  // field index of x, y, z
  u64 width{0}, height{1}, points{0};
  u64 record{0};  // bytes of one point
  u64 values{0};  // numbers per point (ASCII)
  std::string kind;
  std::size_t data_at{0};
  int data_line{0};  // 1-based line of the first data line
};

PcdHeader read_pcd_header(const std::string& path, const std::string& bytes) {
  PcdHeader out;
  std::map<std::string, std::vector<std::string>> h;
  std::size_t pos = 0;
  std::string line;
  std::vector<std::string> tokens;
  int n = 0;
  bool data = false;
  while (!data && n < 64 && next_line(bytes, pos, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    split(line, tokens);
    if (tokens.empty()) continue;
    const std::string key = tokens[0];
    if (key != "VERSION" && key != "FIELDS" && key != "SIZE" && key != "TYPE" && key != "COUNT" &&
        key != "WIDTH" && key != "HEIGHT" && key != "VIEWPOINT" && key != "POINTS" && key != "DATA")
      throw FormatError(path + ":" + std::to_string(n) + ": not a PCD header line: '" +
                        line.substr(0, 40) + "'");
    // A second line of a key would be merged with or override the first, as a reader sees it.
    if (h.count(key))
      throw FormatError(path + ":" + std::to_string(n) + ": PCD header has a second " + key +
                        " line");
    h[key].assign(tokens.begin() + 1, tokens.end());
    if (key == "DATA") data = true;
  }
  if (!data) throw FormatError(path + ": PCD header has no DATA line (in its first 64 lines)");
  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "POINTS", "DATA"})
    if (h[k].empty()) throw FormatError(path + ": PCD header has no " + std::string(k) + " line");
  for (const char* k : {"VERSION", "WIDTH", "HEIGHT", "POINTS", "DATA"})
    if (h.count(k) && h[k].size() != 1)
      throw FormatError(path + ": PCD header " + std::string(k) + " has " +
                        std::to_string(h[k].size()) + " values, expected one");
  if (h.count("VIEWPOINT")) {
    if (h["VIEWPOINT"].size() != 7)
      throw FormatError(path + ": PCD header VIEWPOINT needs 7 values");
    double v = 0;
    for (const auto& t : h["VIEWPOINT"])
      if (!parse_value(t, Scalar::F64, v).empty() || !std::isfinite(v))
        throw FormatError(path + ": PCD header VIEWPOINT '" + t.substr(0, 20) +
                          "' is not a number");
  }
  const auto& names = h["FIELDS"];
  const bool has_count = h.count("COUNT") > 0;
  if (h["SIZE"].size() != names.size() || h["TYPE"].size() != names.size() ||
      (has_count && h["COUNT"].size() != names.size()))
    throw FormatError(path + ": PCD header FIELDS, SIZE, TYPE and COUNT disagree in length");
  std::set<std::string> seen;
  std::array<bool, 3> found{false, false, false};
  for (std::size_t i = 0; i < names.size(); ++i) {
    PcdField f;
    f.name = names[i];
    // "_" is PCL's name for padding and may repeat; any other name twice is two readings of
    // one field.
    if (f.name != "_" && !seen.insert(f.name).second)
      throw FormatError(path + ": PCD header FIELDS names " + f.name.substr(0, 20) + " twice");
    f.count = has_count ? header_count(path, "PCD header COUNT", h["COUNT"][i]) : 1;
    f.size = header_count(path, "PCD header SIZE", h["SIZE"][i]);
    if (f.size == 0 || f.size > 8 || f.count == 0 || f.count > (1u << 20))
      throw FormatError(path + ": PCD header has a bad SIZE or COUNT for field " + f.name);
    const std::string& type = h["TYPE"][i];
    const bool int_size = f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8;
    if (!((type == "F" && (f.size == 4 || f.size == 8)) ||
          ((type == "I" || type == "U") && int_size)))
      throw FormatError(path + ": PCD header field " + f.name + " has TYPE " + type.substr(0, 8) +
                        " with SIZE " + str(f.size) + " (F: 4 or 8; I, U: 1, 2, 4 or 8)");
    static const std::map<std::pair<char, u64>, Scalar> kTypes = {
        {{'F', 4}, Scalar::F32}, {{'F', 8}, Scalar::F64}, {{'I', 1}, Scalar::I8},
        {{'I', 2}, Scalar::I16}, {{'I', 4}, Scalar::I32}, {{'I', 8}, Scalar::I64},
        {{'U', 1}, Scalar::U8},  {{'U', 2}, Scalar::U16}, {{'U', 4}, Scalar::U32},
        {{'U', 8}, Scalar::U64}};
    f.type = kTypes.at({type[0], f.size});
    for (std::size_t c = 0; c < 3; ++c)
      if (f.name == std::string(1, static_cast<char>('x' + c))) {
        // x, y and z are plain floats, one each.
        if (type != "F" || f.count != 1)
          throw FormatError(path + ": PCD field " + f.name +
                            " must be TYPE F with COUNT 1 (has TYPE " + type + ", COUNT " +
                            str(f.count) + ")");
        out.xyz[c] = i;
        found[c] = true;
      }
    out.record =
        add(path, out.record, mul(path, f.size, f.count, "PCD field size"), "PCD point size");
    out.values = add(path, out.values, f.count, "PCD values per point");
    out.fields.push_back(f);
  }
  if (!found[0] || !found[1] || !found[2])
    throw FormatError(path + ": point cloud has no x, y, z fields");
  out.width = header_count(path, "PCD header WIDTH", h["WIDTH"][0]);
  out.height = h.count("HEIGHT") ? header_count(path, "PCD header HEIGHT", h["HEIGHT"][0]) : 1;
  out.points = header_count(path, "PCD header POINTS", h["POINTS"][0]);
  if (out.points != mul(path, out.width, out.height, "PCD WIDTH x HEIGHT"))
    throw FormatError(path + ": PCD header POINTS " + str(out.points) + " is not WIDTH x HEIGHT (" +
                      str(out.width) + " x " + str(out.height) + ")");
  if (out.points == 0) throw FormatError(path + ": point cloud has no points");
  out.kind = h["DATA"][0];
  if (out.kind != "ascii" && out.kind != "binary" && out.kind != "binary_compressed")
    throw FormatError(path + ": PCD DATA kind '" + out.kind.substr(0, 20) + "' is unknown");
  out.data_at = pos;
  out.data_line = n + 1;
  return out;
}

CameraFrame organised(CameraFrame f, const PcdHeader& h) {
  if (h.height > 1) {
    f.width = static_cast<int>(h.width);
    f.height = static_cast<int>(h.height);
  }
  return f;
}

// Each value of text takes a character and a separator (or the end of the file): `rest`
// bytes hold at most this many lines of `values` values.
u64 ascii_room(u64 rest, u64 values) { return (rest + 1) / (2 * std::max<u64>(values, 1)); }

CameraFrame read_pcd_ascii(const std::string& path, const std::string& bytes, const PcdHeader& h) {
  Points pts(path, h.points, ascii_room(bytes.size() - h.data_at, h.values));
  std::size_t pos = h.data_at;
  std::string line;
  std::vector<std::string> tokens;
  for (u64 p = 0; p < h.points; ++p) {
    const std::string at = path + ":" + str(h.data_line + p) + ": PCD ASCII point " + str(p + 1);
    if (!next_line(bytes, pos, line))
      throw FormatError(path + ": PCD ASCII data has " + str(p) + " of " + str(h.points) +
                        " points");
    split(line, tokens);
    if (tokens.size() != h.values)
      throw FormatError(at + " has the wrong number of values (" + str(tokens.size()) + ", " +
                        str(h.values) + " expected)");
    std::array<double, 3> xyz{};
    std::size_t k = 0;
    for (std::size_t i = 0; i < h.fields.size(); ++i)
      for (u64 c = 0; c < h.fields[i].count; ++c, ++k) {
        double v = 0;
        const std::string why = parse_value(tokens[k], h.fields[i].type, v);
        if (!why.empty())
          throw FormatError(at + ", field " + h.fields[i].name + ": '" + tokens[k].substr(0, 20) +
                            "' " + why);
        for (std::size_t a = 0; a < 3; ++a)
          if (h.xyz[a] == i) xyz[a] = v;
      }
    pts.set(p, xyz);
  }
  if (!only_space_from(bytes, pos))
    throw FormatError(path + ":" + str(h.data_line + h.points) +
                      ": PCD ASCII data goes on after its " + str(h.points) + " points (POINTS)");
  return organised(std::move(pts.frame), h);
}

// x, y, z of packed records (binary: point after point) or of field-major columns
// (binary_compressed once inflated: all x, then all y, ...).
CameraFrame decode_pcd(const std::string& path, const unsigned char* data, const PcdHeader& h,
                       bool columns) {
  std::array<u64, 3> offset{};
  u64 at = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    for (std::size_t a = 0; a < 3; ++a)
      if (h.xyz[a] == i) offset[a] = at;
    const u64 bytes = h.fields[i].size * h.fields[i].count;
    at += columns ? bytes * h.points : bytes;  // within points x record, checked by the caller
  }
  Points pts(path, h.points, h.points);  // the caller matched the data's length
  for (u64 p = 0; p < h.points; ++p) {
    std::array<double, 3> xyz{};
    for (std::size_t a = 0; a < 3; ++a) {
      const PcdField& f = h.fields[h.xyz[a]];
      const u64 where = columns ? offset[a] + p * f.size : p * h.record + offset[a];
      xyz[a] = value_at(data + where, f.type, false);
    }
    pts.set(p, xyz);
  }
  return organised(std::move(pts.frame), h);
}

CameraFrame read_pcd_binary(const std::string& path, const std::string& bytes, const PcdHeader& h) {
  const u64 rest = bytes.size() - h.data_at;
  const u64 need = mul(path, h.points, h.record, "PCD data size (POINTS x bytes per point)");
  if (rest < need)
    throw FormatError(path + ": PCD binary data is truncated (" + str(rest) + " of " + str(need) +
                      " bytes: POINTS " + str(h.points) + " x " + str(h.record) + " bytes)");
  if (rest > need)
    throw FormatError(path + ": PCD binary data has " + str(rest - need) +
                      " bytes after its last point (" + str(need) + " declared)");
  return decode_pcd(path, reinterpret_cast<const unsigned char*>(bytes.data()) + h.data_at, h,
                    false);
}

CameraFrame read_pcd_compressed(const std::string& path, const std::string& bytes,
                                const PcdHeader& h) {
  const u64 rest = bytes.size() - h.data_at;
  const u64 need = mul(path, h.points, h.record, "PCD data size (POINTS x bytes per point)");
  if (rest < 8) throw FormatError(path + ": PCD compressed data is truncated (no sizes)");
  std::uint32_t sizes[2] = {0, 0};
  std::memcpy(sizes, bytes.data() + h.data_at, 8);
  const u64 packed = sizes[0], unpacked = sizes[1];
  if (unpacked != need)
    throw FormatError(path + ": PCD compressed data inflates to " + str(unpacked) +
                      " bytes, the header declares " + str(need) + " (POINTS x bytes per point)");
  if (packed == 0 || packed > rest - 8)
    throw FormatError(path + ": PCD compressed data is truncated (" + str(rest - 8) + " of " +
                      str(packed) + " bytes)");
  // LZF's best is 264 bytes out of a 3-byte back-reference: a larger ratio is a lie, refused
  // before the output is allocated.
  if (unpacked > 88 * packed)
    throw FormatError(path + ": PCD compressed data of " + str(packed) +
                      " bytes cannot inflate to " + str(unpacked));
  // PCL's writers pad compressed files with zeros; anything else after the data is junk.
  if (!std::all_of(bytes.begin() + static_cast<std::ptrdiff_t>(h.data_at + 8 + packed), bytes.end(),
                   [](char c) { return c == '\0'; }))
    throw FormatError(path + ": PCD compressed data is followed by " + str(rest - 8 - packed) +
                      " bytes that are not zero padding");
  std::vector<unsigned char> out(static_cast<std::size_t>(unpacked));
  const unsigned int got =
      pcl::lzfDecompress(bytes.data() + h.data_at + 8, static_cast<unsigned int>(packed),
                         out.data(), static_cast<unsigned int>(unpacked));
  if (got != unpacked)
    throw FormatError(path + ": PCD compressed data is corrupt (inflates to " + str(got) + " of " +
                      str(unpacked) + " bytes)");
  return decode_pcd(path, out.data(), h, true);
}

CameraFrame read_pcd(const std::string& path, const std::string& bytes) {
  const PcdHeader h = read_pcd_header(path, bytes);
  if (h.kind == "ascii") return read_pcd_ascii(path, bytes, h);
  if (h.kind == "binary") return read_pcd_binary(path, bytes, h);
  return read_pcd_compressed(path, bytes, h);
}

// ---------------------------------------------------------------------------------- PLY

struct PlyProperty {
  std::string name;
  Scalar type{Scalar::F32};
  bool list{false};
  Scalar count_type{Scalar::U8};  // of a list
};

struct PlyElement {
  std::string name;
  u64 count{0};
  std::vector<PlyProperty> props;
  bool has_list{false};
  u64 fixed{0};  // bytes of one instance without lists
  int line{0};
};

struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
  std::size_t vertex{0};             // index of the vertex element
  std::array<std::size_t, 3> xyz{};  // property index of x, y, z in it
  std::size_t data_at{0};
  int data_line{0};
};

PlyHeader read_ply_header(const std::string& path, const std::string& bytes) {
  PlyHeader out;
  std::size_t pos = 0;
  std::string line;
  std::vector<std::string> t;
  auto fail = [&](int n, const std::string& what) {
    throw FormatError(path + ":" + std::to_string(n) + ": " + what);
  };
  if (!next_line(bytes, pos, line) || line != "ply") fail(1, "not a PLY file (no 'ply' line)");
  static const std::map<std::string, Scalar> kTypes = {
      {"char", Scalar::I8},    {"int8", Scalar::I8},     {"uchar", Scalar::U8},
      {"uint8", Scalar::U8},   {"short", Scalar::I16},   {"int16", Scalar::I16},
      {"ushort", Scalar::U16}, {"uint16", Scalar::U16},  {"int", Scalar::I32},
      {"int32", Scalar::I32},  {"uint", Scalar::U32},    {"uint32", Scalar::U32},
      {"float", Scalar::F32},  {"float32", Scalar::F32}, {"double", Scalar::F64},
      {"float64", Scalar::F64}};
  auto type_of = [&](int n, const std::string& name) {
    const auto it = kTypes.find(name);
    if (it == kTypes.end()) fail(n, "PLY property type '" + name.substr(0, 20) + "' is unknown");
    return it->second;
  };
  bool ended = false;
  int n = 1;
  std::set<std::string> element_names;
  std::set<std::string> property_names;
  while (n < 256 && next_line(bytes, pos, line)) {
    ++n;
    split(line, t);
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "end_header") {
      if (t.size() != 1) fail(n, "PLY end_header line has more on it");
      ended = true;
      break;
    }
    if (t[0] == "format") {
      if (!out.format.empty()) fail(n, "PLY header has a second format line");
      if (t.size() != 3 ||
          (t[1] != "ascii" && t[1] != "binary_little_endian" && t[1] != "binary_big_endian"))
        fail(n, "PLY format '" + line.substr(0, 40) + "' is unknown");
      if (t[2] != "1.0") fail(n, "PLY format version '" + t[2].substr(0, 20) + "' is not 1.0");
      out.format = t[1];
    } else if (t[0] == "element") {
      PlyElement e;
      e.name = t.size() > 1 ? t[1] : "";
      const std::string count = t.size() > 2 ? t[2] : "";
      if (e.name.empty() || t.size() != 3 || count.empty() || count.size() > 9 ||
          count.find_first_not_of("0123456789") != std::string::npos)
        fail(n, "PLY element '" + e.name.substr(0, 20) + "' has a bad count '" +
                    count.substr(0, 20) + "'");
      if (!element_names.insert(e.name).second)
        fail(n, "PLY header declares element " + e.name.substr(0, 20) + " twice");
      e.count = std::stoull(count);
      e.line = n;
      out.elements.push_back(e);
      property_names.clear();
    } else if (t[0] == "property") {
      if (out.elements.empty()) fail(n, "PLY property before any element");
      PlyElement& e = out.elements.back();
      PlyProperty p;
      if (t.size() > 1 && t[1] == "list") {
        if (t.size() != 5) fail(n, "PLY list property needs a count type, an item type and a name");
        p.list = true;
        p.count_type = type_of(n, t[2]);
        p.type = type_of(n, t[3]);
        if (is_float(p.count_type)) fail(n, "PLY list count type '" + t[2] + "' is not an integer");
        // A vertex of varying size is nothing a point cloud holds (PCL asserts on a list
        // count it cannot read there).
        if (e.name == "vertex")
          fail(n, "PLY vertex element has a list property (" + t[4].substr(0, 20) + ")");
        p.name = t[4];
        e.has_list = true;
      } else {
        if (t.size() != 3) fail(n, "PLY property line needs a type and a name");
        p.type = type_of(n, t[1]);
        p.name = t[2];
        e.fixed += bytes_of(p.type);
      }
      if (!property_names.insert(p.name).second)
        fail(n, "PLY element " + e.name.substr(0, 20) + " has property " + p.name.substr(0, 20) +
                    " twice");
      e.props.push_back(p);
    } else {
      fail(n, "not a PLY header line: '" + line.substr(0, 40) + "'");
    }
  }
  if (!ended) throw FormatError(path + ": PLY header has no end_header line");
  if (out.format.empty()) throw FormatError(path + ": PLY header has no format line");
  bool vertex = false;
  for (std::size_t i = 0; i < out.elements.size(); ++i) {
    const PlyElement& e = out.elements[i];
    // Each instance then takes at least one byte (or one value of text): the data bounds
    // the work. PCL writes 'element face 0' with none.
    if (e.props.empty() && e.count > 0)
      throw FormatError(path + ":" + std::to_string(e.line) + ": PLY element " +
                        e.name.substr(0, 20) + " has no properties");
    if (e.name == "vertex") {
      out.vertex = i;
      vertex = true;
    }
  }
  if (!vertex) throw FormatError(path + ": PLY header has no vertex element");
  const PlyElement& v = out.elements[out.vertex];
  std::array<bool, 3> found{false, false, false};
  for (std::size_t i = 0; i < v.props.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c)
      if (v.props[i].name == std::string(1, static_cast<char>('x' + c))) {
        out.xyz[c] = i;
        found[c] = true;
      }
  if (!found[0] || !found[1] || !found[2])
    throw FormatError(path + ": point cloud has no x, y, z fields");
  if (v.count == 0) throw FormatError(path + ": point cloud has no points");
  out.data_at = pos;
  out.data_line = n + 1;
  return out;
}

CameraFrame read_ply_binary(const std::string& path, const std::string& bytes, const PlyHeader& h) {
  const bool swap = h.format == "binary_big_endian";
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const u64 end = bytes.size();
  u64 pos = h.data_at;
  CameraFrame frame;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const PlyElement& e = h.elements[ei];
    if (!e.has_list) {
      const u64 need = mul(path, e.count, e.fixed, "PLY element " + e.name + " size");
      if (need > end - pos)
        throw FormatError(path + ": PLY binary data is truncated: element " + e.name + " (" +
                          str(e.count) + " x " + str(e.fixed) + " bytes) needs " + str(need) +
                          " bytes, " + str(end - pos) + " are left");
      if (ei == h.vertex) {
        std::array<u64, 3> offset{};
        u64 at = 0;
        for (std::size_t i = 0; i < e.props.size(); ++i) {
          for (std::size_t c = 0; c < 3; ++c)
            if (h.xyz[c] == i) offset[c] = at;
          at += bytes_of(e.props[i].type);
        }
        Points pts(path, e.count, e.count);  // checked against the bytes left above
        for (u64 p = 0; p < e.count; ++p) {
          std::array<double, 3> xyz{};
          for (std::size_t c = 0; c < 3; ++c)
            xyz[c] = value_at(data + pos + p * e.fixed + offset[c], e.props[h.xyz[c]].type, swap);
          pts.set(p, xyz);
        }
        frame = std::move(pts.frame);
      }
      pos += need;
      continue;
    }
    // Elements with lists (faces, edges) are walked to find where the data ends; each step is
    // bounded by the bytes left, never by a count the file declares.
    for (u64 k = 0; k < e.count; ++k)
      for (const PlyProperty& p : e.props) {
        u64 items = 1;
        if (p.list) {
          if (bytes_of(p.count_type) > end - pos)
            throw FormatError(path + ": PLY binary data is truncated in element " + e.name + " " +
                              str(k + 1) + " of " + str(e.count));
          const double n = value_at(data + pos, p.count_type, swap);
          if (n < 0)
            throw FormatError(path + ": PLY " + e.name + " " + str(k + 1) + " has a list " +
                              p.name + " of " + number(n) + " items");
          pos += bytes_of(p.count_type);
          items = static_cast<u64>(n);
        }
        const u64 need = items * bytes_of(p.type);  // items < 2^32, 8 bytes at most
        if (need > end - pos)
          throw FormatError(path + ": PLY binary data is truncated in element " + e.name + " " +
                            str(k + 1) + " of " + str(e.count) + " (" + p.name + ")");
        pos += need;
      }
  }
  if (pos != end)
    throw FormatError(path + ": PLY binary data has " + str(end - pos) +
                      " bytes after its last element (the header's counts account for " +
                      str(pos - h.data_at) + ")");
  return frame;
}

CameraFrame read_ply_ascii(const std::string& path, const std::string& bytes, const PlyHeader& h) {
  const u64 rest = bytes.size() - h.data_at;
  std::size_t pos = h.data_at;
  u64 line_no = static_cast<u64>(h.data_line);
  std::string line;
  std::vector<std::string> t;
  CameraFrame frame;
  for (std::size_t ei = 0; ei < h.elements.size(); ++ei) {
    const PlyElement& e = h.elements[ei];
    const bool is_vertex = ei == h.vertex;
    Points pts(path, is_vertex ? e.count : 0, ascii_room(rest, e.props.size()));
    for (u64 k = 0; k < e.count; ++k, ++line_no) {
      if (!next_line(bytes, pos, line))
        throw FormatError(path + ": PLY ASCII data has " + str(k) + " of " + str(e.count) + " " +
                          e.name + " lines");
      const std::string at = path + ":" + str(line_no) + ": PLY " + e.name + " " + str(k + 1);
      split(line, t);
      std::size_t i = 0;
      std::array<double, 3> xyz{};
      for (std::size_t pi = 0; pi < e.props.size(); ++pi) {
        const PlyProperty& p = e.props[pi];
        u64 items = 1;
        double v = 0;
        if (p.list) {
          if (i >= t.size()) throw FormatError(at + " has too few values");
          const std::string why = parse_value(t[i], p.count_type, v);
          if (!why.empty())
            throw FormatError(at + ", list " + p.name + " count '" + t[i].substr(0, 20) + "' " +
                              why);
          ++i;
          items = static_cast<u64>(v);
        }
        if (items > t.size() - i) throw FormatError(at + " has too few values");
        for (u64 m = 0; m < items; ++m, ++i) {
          const std::string why = parse_value(t[i], p.type, v);
          if (!why.empty())
            throw FormatError(at + ", " + p.name + ": '" + t[i].substr(0, 20) + "' " + why);
          for (std::size_t c = 0; c < 3; ++c)
            if (is_vertex && h.xyz[c] == pi) xyz[c] = v;
        }
      }
      if (i != t.size())
        throw FormatError(at + " has " + str(t.size()) + " values, more than its properties");
      if (is_vertex) pts.set(k, xyz);
    }
    if (is_vertex) frame = std::move(pts.frame);
  }
  if (!only_space_from(bytes, pos))
    throw FormatError(path + ":" + str(line_no) +
                      ": PLY ASCII data goes on after the elements its header declares");
  return frame;
}

CameraFrame read_ply(const std::string& path, const std::string& bytes) {
  const PlyHeader h = read_ply_header(path, bytes);
  if (h.format == "ascii") return read_ply_ascii(path, bytes, h);
  return read_ply_binary(path, bytes, h);
}
}  // namespace

CameraFrame load_cloud_file(const std::string& path) {
  if (!ends_with(path, ".pcd") && !ends_with(path, ".ply")) {
    if (!std::ifstream(path)) throw FormatError(path + ": cannot open point-cloud file");
    throw FormatError(path + ": unknown point-cloud format (expected .pcd or .ply)");
  }
  try {
    const std::string bytes = read_bytes(path);
    return ends_with(path, ".pcd") ? read_pcd(path, bytes) : read_ply(path, bytes);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    // Only reading or allocation can fail here (sizes are checked first); still an error
    // naming the file.
    throw FormatError(path + ": cannot read point cloud (" + e.what() + ")");
  }
}

void save_cloud_file(const std::string& path, const Eigen::Matrix3Xf& points_m) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (Eigen::Index i = 0; i < points_m.cols(); ++i)
    cloud.push_back(pcl::PointXYZ(points_m(0, i), points_m(1, i), points_m(2, i)));
  int rc = -1;
  if (ends_with(path, ".pcd"))
    rc = pcl::io::savePCDFileBinary(path, cloud);
  else if (ends_with(path, ".ply"))
    rc = pcl::io::savePLYFileBinary(path, cloud);
  else
    throw FormatError(path + ": unknown point-cloud format (expected .pcd or .ply)");
  if (rc < 0) throw FormatError(path + ": cannot write point cloud");
}

}  // namespace tissueguard::cloud
