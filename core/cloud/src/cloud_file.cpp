#include "tissueguard/cloud/cloud_file.h"

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "tissueguard/core/error.h"

namespace tissueguard::cloud {

namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A header count: digits only (std::stol would take '12\xbd' as 12 where PCL reads another
// number: a fuzzer finding that ended in a SEGV inside PCL).
long header_count(const std::string& path, const std::string& key, const std::string& text) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string::npos)
    throw FormatError(path + ": PCD header " + key + " '" + text.substr(0, 20) + "' is not a non-negative integer");
  return std::stol(text);
}

// PCL's PCD reader trusts its header and can crash on junk; check the header and the size
// of the data ourselves first, so a bad file is an error naming it, never a crash.
struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<long> counts, sizes;
  long width{0}, height{1}, points{0};
  std::string kind;
  std::streamoff data_at{-1};
};

PcdHeader check_pcd_header(const std::string& path) {
  PcdHeader out;
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::map<std::string, std::vector<std::string>> h;
  std::streamoff data_at = -1;
  for (int n = 0; n < 64 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key, v;
    ls >> key;
    if (key != "VERSION" && key != "FIELDS" && key != "SIZE" && key != "TYPE" && key != "COUNT" &&
        key != "WIDTH" && key != "HEIGHT" && key != "VIEWPOINT" && key != "POINTS" && key != "DATA")
      throw FormatError(path + ":" + std::to_string(n + 1) + ": not a PCD header line: '" +
                        line.substr(0, 40) + "'");
    while (ls >> v) h[key].push_back(v);
    if (key == "DATA") {
      data_at = in.tellg();
      break;
    }
  }
  for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "POINTS", "DATA"})
    if (h[k].empty()) throw FormatError(path + ": PCD header has no " + std::string(k) + " line");
  // Exactly one value where PCL reads one (it and we could otherwise read different ones).
  for (const char* k : {"VERSION", "WIDTH", "HEIGHT", "POINTS", "DATA"})
    if (h.count(k) && h[k].size() > 1)
      throw FormatError(path + ": PCD header " + std::string(k) + " has " + std::to_string(h[k].size()) +
                        " values, expected one");
  if (h.count("VIEWPOINT") && h["VIEWPOINT"].size() != 7)
    throw FormatError(path + ": PCD header VIEWPOINT needs 7 values");
  const auto& fields = h["FIELDS"];
  if (h["SIZE"].size() != fields.size() || h["TYPE"].size() != fields.size() ||
      (!h["COUNT"].empty() && h["COUNT"].size() != fields.size()))
    throw FormatError(path + ": PCD header FIELDS, SIZE, TYPE and COUNT disagree in length");
  long point_bytes = 0;
  try {
    for (std::size_t i = 0; i < fields.size(); ++i) {
      long count = h["COUNT"].size() == fields.size() ? header_count(path, "COUNT", h["COUNT"][i]) : 1;
      long size = header_count(path, "SIZE", h["SIZE"][i]);
      if (size <= 0 || size > 8 || count <= 0 || count > 1 << 20)
        throw FormatError(path + ": PCD header has a bad SIZE or COUNT for field " + fields[i]);
      // PCL switches on (TYPE, SIZE) and reads garbage for any other pair (found by fuzzing:
      // SIZE 3 with TYPE F made it allocate terabytes).
      const std::string& type = h["TYPE"][i];
      const bool int_size = size == 1 || size == 2 || size == 4 || size == 8;
      if (!((type == "F" && (size == 4 || size == 8)) || ((type == "I" || type == "U") && int_size)))
        throw FormatError(path + ": PCD header field " + fields[i] + " has TYPE " + type + " with SIZE " +
                          std::to_string(size) + " (F: 4 or 8; I, U: 1, 2, 4 or 8)");
      // x, y and z must be plain floats: PCL's readers misbehave on anything else (a
      // fuzzer finding: COUNT 9 on y made PCL's ASCII reader allocate terabytes).
      if ((fields[i] == "x" || fields[i] == "y" || fields[i] == "z") && (type != "F" || count != 1))
        throw FormatError(path + ": PCD field " + fields[i] + " must be TYPE F with COUNT 1 (has TYPE " + type +
                          ", COUNT " + std::to_string(count) + ")");
      point_bytes += size * count;
      out.counts.push_back(count);
      out.sizes.push_back(size);
    }
    const long width = header_count(path, "WIDTH", h["WIDTH"][0]);
    const long height = h["HEIGHT"].empty() ? 1 : header_count(path, "HEIGHT", h["HEIGHT"][0]);
    const long points = header_count(path, "POINTS", h["POINTS"][0]);
    if (width < 0 || height < 0 || points != width * height)
      throw FormatError(path + ": PCD header POINTS is not WIDTH x HEIGHT");
    in.seekg(0, std::ios::end);
    const long rest = static_cast<long>(in.tellg() - data_at);
    const std::string& kind = h["DATA"][0];
    if (kind == "binary" && rest < points * point_bytes)
      throw FormatError(path + ": PCD binary data is truncated (" + std::to_string(rest) + " of " +
                        std::to_string(points * point_bytes) + " bytes)");
    if (kind == "binary_compressed") {
      if (rest < 8) throw FormatError(path + ": PCD compressed data is truncated");
      in.seekg(data_at);
      std::uint32_t sizes[2] = {0, 0};
      in.read(reinterpret_cast<char*>(sizes), 8);
      if (static_cast<long>(sizes[0]) > rest - 8)
        throw FormatError(path + ": PCD compressed data is truncated (" + std::to_string(rest - 8) +
                          " of " + std::to_string(sizes[0]) + " bytes)");
      if (static_cast<long>(sizes[1]) != points * point_bytes)
        throw FormatError(path + ": PCD compressed data size disagrees with the header");
    }
    if (kind != "ascii" && kind != "binary" && kind != "binary_compressed")
      throw FormatError(path + ": PCD DATA kind '" + kind + "' is unknown");
    out.fields = fields;
    out.width = width;
    out.height = height;
    out.points = points;
    out.kind = kind;
    out.data_at = data_at;
  } catch (const std::logic_error&) {
    throw FormatError(path + ": PCD header has a non-numeric SIZE, COUNT, WIDTH, HEIGHT or POINTS");
  }
  return out;
}

// ASCII PCD data read by us: PCL's ASCII reader crashes on malformed lines (a fuzzer
// finding, SEGV). One line per point, one number per field entry ("nan" allowed).
CameraFrame read_pcd_ascii(const std::string& path, const PcdHeader& h) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(h.data_at);
  long per_point = 0;
  std::array<long, 3> at{-1, -1, -1};
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    for (int c = 0; c < 3; ++c)
      if (h.fields[i] == std::string(1, static_cast<char>('x' + c))) at[static_cast<std::size_t>(c)] = per_point;
    per_point += h.counts[i];
  }
  if (at[0] < 0 || at[1] < 0 || at[2] < 0) throw FormatError(path + ": point cloud has no x, y, z fields");
  if (h.points == 0) throw FormatError(path + ": point cloud has no points");
  CameraFrame f;
  f.points_m.resize(3, static_cast<Eigen::Index>(h.points));
  std::string line, token;
  std::vector<double> values(static_cast<std::size_t>(per_point));
  for (long p = 0; p < h.points; ++p) {
    if (!std::getline(in, line))
      throw FormatError(path + ": PCD ASCII data has " + std::to_string(p) + " of " + std::to_string(h.points) +
                        " points");
    std::istringstream ls(line);
    long k = 0;
    while (ls >> token) {
      if (k >= per_point) break;
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0')
        throw FormatError(path + ": PCD ASCII point " + std::to_string(p + 1) + ": '" + token.substr(0, 20) +
                          "' is not a number");
      values[static_cast<std::size_t>(k++)] = v;
    }
    if (k != per_point || (ls >> token))
      throw FormatError(path + ": PCD ASCII point " + std::to_string(p + 1) + " has the wrong number of values (" +
                        std::to_string(per_point) + " expected)");
    for (int c = 0; c < 3; ++c)
      f.points_m(c, static_cast<Eigen::Index>(p)) = static_cast<float>(values[static_cast<std::size_t>(at[static_cast<std::size_t>(c)])]);
  }
  f.frame_id = path;
  if (h.height > 1) {
    f.width = static_cast<int>(h.width);
    f.height = static_cast<int>(h.height);
  }
  return f;
}

// The same for PLY: PCL's PLY reader sizes its buffers from the header's element counts
// (found by fuzzing: 'element vertex -03' made it allocate 64 GiB).
void check_ply_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  auto fail = [&](int n, const std::string& what) {
    throw FormatError(path + ":" + std::to_string(n) + ": " + what);
  };
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r")) fail(1, "not a PLY file (no 'ply' line)");
  static const std::map<std::string, int> kTypeBytes = {
      {"char", 1},  {"uchar", 1},  {"int8", 1},  {"uint8", 1},  {"short", 2},   {"ushort", 2},  {"int16", 2},
      {"uint16", 2}, {"int", 4},   {"uint", 4},  {"int32", 4},  {"uint32", 4},  {"float", 4},   {"float32", 4},
      {"double", 8}, {"float64", 8}};
  struct Element {
    std::string name;
    long count{0};
    long bytes{0};
    bool has_list{false};
  };
  std::vector<Element> elements;
  std::string format;
  bool ended = false;
  for (int n = 2; n < 256 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "end_header") {
      ended = true;
      break;
    }
    if (key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "format") {
      std::string version;
      ls >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        fail(n, "PLY format '" + format + "' is unknown");
    } else if (key == "element") {
      Element e;
      std::string count;
      ls >> e.name >> count;
      if (e.name.empty() || count.empty() || count.size() > 9 ||
          count.find_first_not_of("0123456789") != std::string::npos)
        fail(n, "PLY element '" + e.name + "' has a bad count '" + count.substr(0, 20) + "'");
      e.count = std::stol(count);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) fail(n, "PLY property before any element");
      std::string type;
      ls >> type;
      if (type == "list") {
        std::string count_type, item_type;
        ls >> count_type >> item_type;
        if (!kTypeBytes.count(count_type) || !kTypeBytes.count(item_type)) fail(n, "PLY list property has an unknown type");
        elements.back().has_list = true;
      } else {
        auto it = kTypeBytes.find(type);
        if (it == kTypeBytes.end()) fail(n, "PLY property type '" + type.substr(0, 20) + "' is unknown");
        elements.back().bytes += it->second;
      }
    } else {
      fail(n, "not a PLY header line: '" + line.substr(0, 40) + "'");
    }
  }
  if (!ended) throw FormatError(path + ": PLY header has no end_header line");
  if (format.empty()) throw FormatError(path + ": PLY header has no format line");
  if (std::none_of(elements.begin(), elements.end(), [](const Element& e) { return e.name == "vertex"; }))
    throw FormatError(path + ": PLY header has no vertex element");
  if (format != "ascii") {
    // The fixed-size elements before the first list must fit in the bytes that follow.
    const std::streamoff data_at = in.tellg();
    in.seekg(0, std::ios::end);
    const long rest = static_cast<long>(in.tellg() - data_at);
    long need = 0;
    for (const auto& e : elements) {
      if (e.has_list) break;
      need += e.count * e.bytes;
    }
    if (need > rest)
      throw FormatError(path + ": PLY binary data is truncated (" + std::to_string(rest) + " of " +
                        std::to_string(need) + " bytes)");
  }
}

// Uncompressed binary PCD data read by us as well (PCL's binary reader allocated terabytes
// on a header it parsed otherwise than we do: a fuzzer finding). Points are packed records
// of the fields in header order; x, y and z are 4- or 8-byte floats (checked above).
CameraFrame read_pcd_binary(const std::string& path, const PcdHeader& h) {
  if (h.points == 0) throw FormatError(path + ": point cloud has no points");
  long record = 0;
  std::array<long, 3> at{-1, -1, -1}, size{0, 0, 0};
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    for (int c = 0; c < 3; ++c)
      if (h.fields[i] == std::string(1, static_cast<char>('x' + c))) {
        at[static_cast<std::size_t>(c)] = record;
        size[static_cast<std::size_t>(c)] = h.sizes[i];
      }
    record += h.sizes[i] * h.counts[i];
  }
  if (at[0] < 0 || at[1] < 0 || at[2] < 0) throw FormatError(path + ": point cloud has no x, y, z fields");
  std::ifstream in(path, std::ios::binary);
  in.seekg(h.data_at);
  std::vector<char> data(static_cast<std::size_t>(h.points * record));
  in.read(data.data(), static_cast<std::streamsize>(data.size()));
  if (in.gcount() != static_cast<std::streamsize>(data.size()))
    throw FormatError(path + ": PCD binary data is truncated");
  CameraFrame f;
  f.points_m.resize(3, static_cast<Eigen::Index>(h.points));
  for (long p = 0; p < h.points; ++p)
    for (int c = 0; c < 3; ++c) {
      const char* src = data.data() + p * record + at[static_cast<std::size_t>(c)];
      float v;
      if (size[static_cast<std::size_t>(c)] == 8) {
        double d;
        std::memcpy(&d, src, 8);
        v = static_cast<float>(d);
      } else {
        std::memcpy(&v, src, 4);
      }
      f.points_m(c, static_cast<Eigen::Index>(p)) = v;
    }
  f.frame_id = path;
  if (h.height > 1) {
    f.width = static_cast<int>(h.width);
    f.height = static_cast<int>(h.height);
  }
  return f;
}
// Bytes of one value of a PCLPointField datatype, 0 for an unknown one.
std::size_t value_bytes(std::uint8_t type) {
  switch (type) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

template <typename T>
T load_value(const std::uint8_t* p, bool swap) {
  std::uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// One value of any PLY/PCD scalar type as a double (data in the blob's byte order).
double value_at(const std::uint8_t* p, std::uint8_t type, std::uint8_t big_endian) {
  const bool swap = big_endian != 0;  // x86-64 and aarch64 Linux are little-endian
  switch (type) {
    case pcl::PCLPointField::INT8:
      return load_value<std::int8_t>(p, swap);
    case pcl::PCLPointField::UINT8:
      return load_value<std::uint8_t>(p, swap);
    case pcl::PCLPointField::INT16:
      return load_value<std::int16_t>(p, swap);
    case pcl::PCLPointField::UINT16:
      return load_value<std::uint16_t>(p, swap);
    case pcl::PCLPointField::INT32:
      return load_value<std::int32_t>(p, swap);
    case pcl::PCLPointField::UINT32:
      return load_value<std::uint32_t>(p, swap);
    case pcl::PCLPointField::FLOAT32:
      return load_value<float>(p, swap);
    default:
      return load_value<double>(p, swap);
  }
}
}  // namespace

CameraFrame load_cloud_file(const std::string& path) {
  if (!std::ifstream(path)) throw FormatError(path + ": cannot open point-cloud file");
  pcl::PCLPointCloud2 blob;
  int rc = -1;
  // PCL prints its own diagnostics to stderr; the FormatError below is the message that counts.
  if (!ends_with(path, ".pcd") && !ends_with(path, ".ply"))
    throw FormatError(path + ": unknown point-cloud format (expected .pcd or .ply)");
  try {
    if (ends_with(path, ".pcd")) {
      const PcdHeader header = check_pcd_header(path);
      if (header.kind == "ascii") return read_pcd_ascii(path, header);
      if (header.kind == "binary") return read_pcd_binary(path, header);
      pcl::PCDReader reader;
      rc = reader.read(path, blob);
    } else {
      check_ply_header(path);
      pcl::PLYReader reader;
      rc = reader.read(path, blob);
    }
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    // PCL's header parsing throws standard exceptions (stoi and friends) on junk that our
    // own checks let through (a fuzzer finding): the message still names the file.
    throw FormatError(path + ": cannot read point cloud (" + e.what() + ")");
  }
  if (rc < 0) throw FormatError(path + ": cannot read point cloud (truncated or bad header)");
  std::array<const pcl::PCLPointField*, 3> xyz{nullptr, nullptr, nullptr};
  for (const auto& f : blob.fields)
    for (int c = 0; c < 3; ++c)
      if (f.name == std::string(1, static_cast<char>('x' + c)))
        xyz[static_cast<std::size_t>(c)] = &f;
  if (!xyz[0] || !xyz[1] || !xyz[2])
    throw FormatError(path + ": point cloud has no x, y, z fields");
  // PCL's conversion indexes point 0 of an empty cloud (found by fuzzing a PLY with
  // 'element vertex 0'); no use of a cloud file wants zero points anyway.
  if (static_cast<std::size_t>(blob.width) * blob.height == 0) throw FormatError(path + ": point cloud has no points");
  const std::size_t expected = static_cast<std::size_t>(blob.width) * blob.height * blob.point_step;
  if (blob.data.size() < expected)
    throw FormatError(path + ": point data is truncated (" + std::to_string(blob.data.size()) +
                      " of " + std::to_string(expected) + " bytes)");
  // x, y and z of whatever scalar type the file declares (PCL's conversion to PointXYZ
  // silently leaves fields of another type than float at zero: a PLY with 'property double x'
  // read as the origin).
  for (const auto* field : xyz)
    if (value_bytes(field->datatype) == 0 ||
        field->offset + value_bytes(field->datatype) > blob.point_step)
      throw FormatError(path + ": field " + field->name + " has an unsupported type or layout");
  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  CameraFrame f;
  f.points_m.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      const pcl::PCLPointField& field = *xyz[static_cast<std::size_t>(c)];
      f.points_m(c, static_cast<Eigen::Index>(i)) =
          static_cast<float>(value_at(blob.data.data() + i * blob.point_step + field.offset,
                                      field.datatype, blob.is_bigendian));
    }
  f.frame_id = path;
  if (blob.height > 1) {
    f.width = static_cast<int>(blob.width);
    f.height = static_cast<int>(blob.height);
  }
  return f;
}

void save_cloud_file(const std::string& path, const Eigen::Matrix3Xf& points_m) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (Eigen::Index i = 0; i < points_m.cols(); ++i)
    cloud.push_back(pcl::PointXYZ(points_m(0, i), points_m(1, i), points_m(2, i)));
  int rc = -1;
  if (ends_with(path, ".pcd")) rc = pcl::io::savePCDFileBinary(path, cloud);
  else if (ends_with(path, ".ply")) rc = pcl::io::savePLYFileBinary(path, cloud);
  else throw FormatError(path + ": unknown point-cloud format (expected .pcd or .ply)");
  if (rc < 0) throw FormatError(path + ": cannot write point cloud");
}

}  // namespace tissueguard::cloud
