#include "tissueguard/cloud/cloud_file.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <type_traits>
#include <vector>

#include "test_data.h"
#include "tissueguard/core/error.h"

using namespace tissueguard;
using tissueguard::test::test_data;

TEST_CASE("binary_compressed real captures load with their documented sizes") {
  auto milk = cloud::load_cloud_file(test_data("milk.pcd"));
  CHECK(milk.points_m.cols() == 13704);
  CHECK(milk.width == 0);  // unorganised
  auto table = cloud::load_cloud_file(test_data("ros_industrial_table.pcd"));
  CHECK(table.points_m.cols() == 23239);
  CHECK(table.points_m.row(2).minCoeff() == doctest::Approx(-0.005).epsilon(0.2));
}

TEST_CASE("PCD and PLY written by us read back identically") {
  Eigen::Matrix3Xf pts = Eigen::Matrix3Xf::Random(3, 257);
  for (const char* ext : {".pcd", ".ply"}) {
    std::string path = std::string("/tmp/tg_cloud_roundtrip") + ext;
    cloud::save_cloud_file(path, pts);
    auto back = cloud::load_cloud_file(path);
    REQUIRE(back.points_m.cols() == 257);
    CHECK((back.points_m - pts).cwiseAbs().maxCoeff() == 0.0f);
  }
}

TEST_CASE("truncated, headerless, missing and unknown files are format errors naming the file") {
  // Truncate a real file in the middle of its data.
  std::ifstream in(test_data("milk.pcd"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const std::string cut = "/tmp/tg_truncated.pcd";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(cut), doctest::Contains(cut.c_str()), FormatError);
  const std::string junk = "/tmp/tg_junk.pcd";
  std::ofstream(junk) << "this is not a point cloud\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(junk), doctest::Contains(junk.c_str()), FormatError);
  CHECK_THROWS_AS(cloud::load_cloud_file("/tmp/does_not_exist.pcd"), FormatError);
  std::filesystem::create_directories("/tmp/tg_directory.pcd");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_directory.pcd"),
                       doctest::Contains("tg_directory.pcd: is not a regular file"), FormatError);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(test_data("README.md")), doctest::Contains("unknown point-cloud format"),
                       FormatError);
}

TEST_CASE("a PCD header pairing a TYPE with a size PCL cannot read is refused before PCL reads it") {
  // The fuzzer's finding: SIZE 3 for float fields made PCL allocate terabytes.
  const std::string path = "/tmp/tg_bad_size.pcd";
  {
    std::ofstream out(path, std::ios::binary);
    out << "# junk comment\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 12\n"
           "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 12\nDATA binary\n"
        << std::string(12 * 11, '\x01');
  }
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("TYPE F with SIZE 3"), FormatError);
  {
    std::ofstream out(path, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n"
           "0 0 0\n";
  }
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains(path.c_str()), FormatError);
}

TEST_CASE("a PLY with zero vertices is a format error naming the file, not undefined behaviour in PCL") {
  const std::string path = "/tmp/tg_empty.ply";
  std::ofstream(path, std::ios::binary) << "ply\nformat binary_little_endian 1.0\nelement vertex 0\n"
                                           "property float x\nproperty float y\nproperty float z\nend_header\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("has no points"), FormatError);
}

TEST_CASE("PLY headers with a negative count, an unknown type or short data are refused naming the file") {
  const std::string path = "/tmp/tg_bad_header.ply";
  auto write = [&](const std::string& text) { std::ofstream(path, std::ios::binary) << text; };
  const std::string props = "property float x\nproperty float y\nproperty float z\nend_header\n";
  // The fuzzer's finding: PCL sized a buffer from 'element vertex -03'.
  write("ply\nformat binary_little_endian 1.0\nelement vertex -03\n" + props);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("bad count"), FormatError);
  write("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty quad x\n" + props);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("tg_bad_header.ply:4"), FormatError);
  write("ply\nformat binary_little_endian 1.0\nelement vertex 1000\n" + props + std::string(24, '\0'));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("truncated"), FormatError);
  write("ply\nformat ascii 1.0\nelement vertex 1\n" + props.substr(0, props.size() - 11));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("end_header"), FormatError);
}

TEST_CASE("PCD header counts must be plain non-negative integers and COUNT must match FIELDS") {
  const std::string path = "/tmp/tg_bad_count.pcd";
  auto write = [&](const std::string& count_line, const std::string& points) {
    std::ofstream(path, std::ios::binary) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n" << count_line
                                          << "WIDTH 1\nHEIGHT 1\nPOINTS " << points << "\nDATA ascii\n0 0 0\n";
  };
  // The fuzzer's finding: 'POINTS 12\xbd' read as 12 by us and otherwise by PCL (a SEGV).
  write("COUNT 1 1 1\n", "1\xbd");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("POINTS"), FormatError);
  write("COUNT 1 1 1\n", "-1");
  CHECK_THROWS_AS(cloud::load_cloud_file(path), FormatError);
  write("COUNT 1 9\n", "1");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("disagree"), FormatError);
  write("COUNT 1 1 1\n", "1");
  CHECK(cloud::load_cloud_file(path).points_m.cols() == 1);
}

TEST_CASE("every input the fuzzer found is a format error naming the file, never a crash") {
  // tests/fuzz/corpus/cloud_file/regression-*: the first byte picks .pcd (even) or .ply (odd),
  // the rest is the file, as in fuzz_cloud_file.
  namespace fs = std::filesystem;
  int n = 0;
  for (const auto& e : fs::directory_iterator(std::string(TG_SOURCE_DIR) + "/tests/fuzz/corpus/cloud_file")) {
    if (e.path().filename().string().rfind("regression-", 0) != 0) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    REQUIRE(!bytes.empty());
    const std::string path = std::string("/tmp/tg_regression") + ((bytes[0] & 1) ? ".ply" : ".pcd");
    std::ofstream(path, std::ios::binary) << bytes.substr(1);
    CAPTURE(e.path().string());
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains(path.c_str()), FormatError);
    ++n;
  }
  CHECK(n >= 5);
}

TEST_CASE("x, y and z must be single floats in a PCD header") {
  const std::string path = "/tmp/tg_xyz_count.pcd";
  std::ofstream(path, std::ios::binary) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 9 1\nWIDTH 1\n"
                                           "HEIGHT 1\nPOINTS 1\nDATA ascii\n0 1 2 3 4 5 6 7 8 9 0\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("field y must be TYPE F with COUNT 1"),
                       FormatError);
  std::ofstream(path, std::ios::binary) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F I F\nCOUNT 1 1 1\nWIDTH 1\n"
                                           "HEIGHT 1\nPOINTS 1\nDATA ascii\n0 1 2\n";
  CHECK_THROWS_AS(cloud::load_cloud_file(path), FormatError);
}

TEST_CASE("ASCII PCD data is read point by point and a malformed line names the point") {
  const std::string path = "/tmp/tg_ascii.pcd";
  const std::string head = "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 2\n"
                           "HEIGHT 1\nPOINTS 2\nDATA ascii\n";
  std::ofstream(path, std::ios::binary) << head << "0.1 0.2 0.3 7\nnan nan nan 0\n";
  const CameraFrame f = cloud::load_cloud_file(path);
  REQUIRE(f.points_m.cols() == 2);
  CHECK(f.points_m(2, 0) == doctest::Approx(0.3f));
  CHECK(std::isnan(f.points_m(0, 1)));
  std::ofstream(path, std::ios::binary) << head << "0.1 0.2 0.3 7\n0.1 zz 0.3 7\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("point 2"), FormatError);
  std::ofstream(path, std::ios::binary) << head << "0.1 0.2 0.3\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("wrong number of values"), FormatError);
  std::ofstream(path, std::ios::binary) << head << "0.1 0.2 0.3 7\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("1 of 2 points"), FormatError);
}

TEST_CASE("binary PCD data with float and double coordinates reads back, and extra header values are refused") {
  const std::string path = "/tmp/tg_binary.pcd";
  {
    std::ofstream out(path, std::ios::binary);
    out << "VERSION 0.7\nFIELDS x y z rgb\nSIZE 8 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
           "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA binary\n";
    for (int p = 0; p < 2; ++p) {
      const double x = 0.5 + p;
      const float y = 1.5f + static_cast<float>(p), z = -2.0f;
      const std::uint32_t rgb = 0xffffffu;
      out.write(reinterpret_cast<const char*>(&x), 8);
      out.write(reinterpret_cast<const char*>(&y), 4);
      out.write(reinterpret_cast<const char*>(&z), 4);
      out.write(reinterpret_cast<const char*>(&rgb), 4);
    }
  }
  const CameraFrame f = cloud::load_cloud_file(path);
  REQUIRE(f.points_m.cols() == 2);
  CHECK(f.points_m(0, 1) == doctest::Approx(1.5f));
  CHECK(f.points_m(1, 1) == doctest::Approx(2.5f));
  CHECK(f.points_m(2, 0) == doctest::Approx(-2.0f));
  // The fuzzer's last finding had 'HEIGHT 1 0'.
  std::ofstream(path, std::ios::binary) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\n"
                                           "HEIGHT 1 0\nPOINTS 1\nDATA ascii\n0 0 0\n";
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("HEIGHT has 2 values"), FormatError);
}

namespace {
// Packs one value of a PLY scalar type, little- or big-endian.
template <typename T>
void pack(std::string& out, double v, bool big) {
  T x = static_cast<T>(std::is_integral<T>::value ? std::round(v) : v);
  char b[sizeof(T)];
  std::memcpy(b, &x, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}
}  // namespace

TEST_CASE(
    "PLY coordinates of every scalar type are read as written, ASCII and binary of both byte "
    "orders") {
  // Points on a 1 mm grid; integer types hold the grid index (what such a file says is what
  // is read: the loader never rescales), at most 10, inside kMaxCloudCoordinate_m.
  const int n = 10;
  struct Type {
    std::string name;
    double scale;  // file value = grid metres * scale
    void (*put)(std::string&, double, bool);
  };
  const std::vector<Type> types = {{"double", 1.0, pack<double>},
                                   {"float64", 1.0, pack<double>},
                                   {"float", 1.0, pack<float>},
                                   {"float32", 1.0, pack<float>},
                                   {"int", 1000.0, pack<std::int32_t>},
                                   {"int32", 1000.0, pack<std::int32_t>},
                                   {"uint", 1000.0, pack<std::uint32_t>},
                                   {"short", 1000.0, pack<std::int16_t>},
                                   {"ushort", 1000.0, pack<std::uint16_t>},
                                   {"char", 1000.0, pack<std::int8_t>},
                                   {"uchar", 1000.0, pack<std::uint8_t>},
                                   {"uint8", 1000.0, pack<std::uint8_t>}};
  for (const auto& t : types)
    for (const std::string format : {"ascii", "binary_little_endian", "binary_big_endian"}) {
      INFO(t.name << " " << format);
      std::string text = "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(n) +
                         "\nproperty " + t.name + " x\nproperty " + t.name + " y\nproperty " +
                         t.name + " z\nend_header\n";
      Eigen::Matrix3Xf expected(3, n);
      for (int i = 0; i < n; ++i) {
        const int grid[3] = {i + 1, 2 * (i % 5), 7 + i % 3};  // [mm]
        for (int c = 0; c < 3; ++c) {
          const double v = grid[c] / 1000.0 * t.scale;
          expected(c, i) = static_cast<float>(v);
          if (format == "ascii")
            text += (t.scale == 1.0 ? std::to_string(v) : std::to_string(std::lround(v))) +
                    (c < 2 ? " " : "\n");
          else
            t.put(text, v, format == "binary_big_endian");
        }
      }
      const std::string path = "/tmp/tg_cloud_type_" + t.name + "_" + format + ".ply";
      std::ofstream(path, std::ios::binary) << text;
      const auto f = cloud::load_cloud_file(path);
      REQUIRE(f.points_m.cols() == n);
      CHECK((f.points_m - expected).cwiseAbs().maxCoeff() < 1e-6f);
      CHECK(f.points_m.row(2).minCoeff() > 0.0f);  // never the origin
    }
}

namespace {
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// A PCD header of x y z floats (and `extra` fields of the same kind, if any).
std::string pcd_head(long width, long height, const std::string& data, long points = -1) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
         std::to_string(width) + "\nHEIGHT " + std::to_string(height) +
         "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
         std::to_string(points < 0 ? width * height : points) + "\nDATA " + data + "\n";
}

// n points of a 5 x 5 cm patch at z = 2 cm: ASCII lines, or packed little-endian floats.
std::string ascii_points(int n) {
  std::string s;
  for (int i = 0; i < n; ++i)
    s += std::to_string(0.001 * (i % 50)) + " " + std::to_string(0.001 * (i / 50)) + " 0.02\n";
  return s;
}

std::string binary_points(int n) {
  std::string s;
  for (int i = 0; i < n; ++i) {
    pack<float>(s, 0.001 * (i % 50), false);
    pack<float>(s, 0.001 * (i / 50), false);
    pack<float>(s, 0.02, false);
  }
  return s;
}

std::string ply_head(const std::string& format, long vertices, const std::string& more = "") {
  return "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\n" + more + "end_header\n";
}
}  // namespace

TEST_CASE("header sizes whose product overflows are refused before anything is allocated") {
  // POINTS 2^29 x a 2^35-byte point is 2^64: wrapped to 0 it passed the old length check and
  // the reader walked 2^29 points through an empty buffer (a SIGSEGV).
  std::string fields = "x y z", sizes = "4 4 4", types = "F F F", counts = "1 1 1";
  for (int i = 0; i < 4095; ++i) {
    fields += " f" + std::to_string(i);
    sizes += " 8";
    types += " U";
    counts += " 1048576";
  }
  fields += " g h";
  sizes += " 4 4";
  types += " U U";
  counts += " 1048576 1048573";
  for (const std::string data : {"binary", "binary_compressed"}) {
    const std::string path = "/tmp/tg_overflow_" + data + ".pcd";
    write_bytes(path, "VERSION 0.7\nFIELDS " + fields + "\nSIZE " + sizes + "\nTYPE " + types +
                          "\nCOUNT " + counts +
                          "\nWIDTH 536870912\nHEIGHT 1\nPOINTS 536870912\nDATA " + data + "\n" +
                          std::string(64, '\0'));
    INFO(data);
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("overflows"), FormatError);
  }
  // PCL sized its buffer as vertices x 12 bytes in 32 bits: 357913942 x 12 wraps to 8 (a face
  // element with a list first let the old check stop early).
  const std::string ply = "/tmp/tg_overflow.ply";
  write_bytes(ply,
              "ply\nformat binary_little_endian 1.0\nelement face 1\n"
              "property list uchar int vertex_indices\nelement vertex 357913942\n"
              "property float x\nproperty float y\nproperty float z\nend_header\n" +
                  std::string(1, '\0') + binary_points(4));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(ply), doctest::Contains("357913942 x 12 bytes"),
                       FormatError);
}

TEST_CASE("a 114-byte PLY declaring 150 million vertices is refused from its length, not read") {
  // The old reader sized 150 M vertices first: 2 GB resident for a 114-byte file.
  for (const std::string format : {"ascii", "binary_little_endian"}) {
    const std::string path = "/tmp/tg_huge_" + format + ".ply";
    std::string text = ply_head(format, 150000000);
    text += format == "ascii" ? std::string("0 0 0\n") : binary_points(1);
    write_bytes(path, text);
    INFO(format << " " << text.size() << " bytes");
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains("150000000"), FormatError);
  }
}

TEST_CASE("data longer than the header declares, or followed by junk, is refused naming the file") {
  struct Row {
    std::string name, text, message;
  };
  const std::vector<Row> rows = {
      {"long.pcd", pcd_head(100, 1, "ascii") + ascii_points(101), "goes on after its 100 points"},
      {"junk.pcd", pcd_head(100, 1, "ascii") + ascii_points(100) + "garbage\n", "goes on after"},
      {"junk_bin.pcd", pcd_head(100, 1, "binary") + binary_points(100) + "JUNK",
       "4 bytes after its last point"},
      {"long_bin.pcd", pcd_head(99, 1, "binary") + binary_points(100), "12 bytes after"},
      {"long.ply", ply_head("ascii", 99) + ascii_points(100), "goes on after"},
      {"junk.ply", ply_head("ascii", 100) + ascii_points(100) + "end\n", "goes on after"},
      {"long_bin.ply", ply_head("binary_little_endian", 99) + binary_points(100),
       "12 bytes after its last element"},
      {"junk_bin.ply", ply_head("binary_little_endian", 100) + binary_points(100) + "JUNK",
       "4 bytes after"},
  };
  for (const auto& r : rows) {
    const std::string path = "/tmp/tg_" + r.name;
    write_bytes(path, r.text);
    INFO(r.name);
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains(path.c_str()),
                         FormatError);
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains(r.message.c_str()),
                         FormatError);
  }
  // The same files with the counts right read (and trailing blank lines are not data).
  write_bytes("/tmp/tg_right.pcd", pcd_head(100, 1, "ascii") + ascii_points(100) + "\n \n");
  CHECK(cloud::load_cloud_file("/tmp/tg_right.pcd").points_m.cols() == 100);
  write_bytes("/tmp/tg_right.ply", ply_head("binary_little_endian", 100) + binary_points(100));
  CHECK(cloud::load_cloud_file("/tmp/tg_right.ply").points_m.cols() == 100);
}

TEST_CASE("data shorter than the header declares is refused, ASCII and binary") {
  write_bytes("/tmp/tg_short.ply", ply_head("ascii", 100) + ascii_points(99));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_short.ply"),
                       doctest::Contains("99 of 100 vertex lines"), FormatError);
  write_bytes("/tmp/tg_short.pcd", pcd_head(100, 1, "binary") + binary_points(99));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_short.pcd"),
                       doctest::Contains("truncated (1188 of 1200 bytes"), FormatError);
}

TEST_CASE("compressed PCD data is checked against its sizes: zero padding is PCL's, junk is not") {
  const std::string bytes = read_bytes(test_data("milk.pcd"));
  const std::string padded = "/tmp/tg_milk_padded.pcd";
  write_bytes(padded, bytes + std::string(100, '\0'));
  CHECK(cloud::load_cloud_file(padded).points_m.cols() == 13704);
  const std::string junk = "/tmp/tg_milk_junk.pcd";
  write_bytes(junk, bytes + "JUNK");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(junk), doctest::Contains("not zero padding"),
                       FormatError);
  // A size word claiming more than LZF can inflate to is refused before the output exists.
  const std::string head = pcd_head(300000000, 1, "binary_compressed");
  std::string text = head;
  const std::uint32_t sizes[2] = {16, 3600000000u};
  text.append(reinterpret_cast<const char*>(sizes), 8);
  text += std::string(16, '\x01');
  const std::string liar = "/tmp/tg_lzf_liar.pcd";
  write_bytes(liar, text);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(liar), doctest::Contains("cannot inflate"),
                       FormatError);
}

TEST_CASE("a field or property named twice is refused, in PCD and in PLY") {
  const std::string pcd = "/tmp/tg_dup.pcd";
  write_bytes(pcd,
              "VERSION 0.7\nFIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\n"
              "HEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0.02 5\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(pcd), doctest::Contains("names x twice"),
                       FormatError);
  write_bytes(pcd,
              "VERSION 0.7\nFIELDS x y z\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n"
              "HEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0.02\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(pcd),
                       doctest::Contains("tg_dup.pcd:3: PCD header has a second FIELDS"),
                       FormatError);
  // PCL's padding fields '_' may repeat.
  write_bytes(pcd,
              "VERSION 0.7\nFIELDS x _ y _ z\nSIZE 4 4 4 4 4\nTYPE F F F F F\nWIDTH 1\n"
              "HEIGHT 1\nPOINTS 1\nDATA ascii\n0.01 0 0.02 0 0.03\n");
  CHECK(cloud::load_cloud_file(pcd).points_m(2, 0) == doctest::Approx(0.03f));
  const std::string ply = "/tmp/tg_dup.ply";
  write_bytes(ply, ply_head("ascii", 1, "property float x\n") + "0 0 0.02 5\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(ply),
                       doctest::Contains("tg_dup.ply:7: PLY element vertex has property x twice"),
                       FormatError);
  write_bytes(ply, ply_head("binary_little_endian", 1, "element vertex 1\nproperty float x\n") +
                       binary_points(1) + std::string(4, '\0'));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file(ply), doctest::Contains("element vertex twice"),
                       FormatError);
}

TEST_CASE("an ASCII value outside its declared type is refused naming the file, line and field") {
  struct Row {
    std::string name, text, message;
  };
  const std::string pcd_u8 =
      "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 1\nTYPE F F F U\nWIDTH 1\n"
      "HEIGHT 1\nPOINTS 1\nDATA ascii\n";
  const std::string pcd_i8 =
      "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 1\nTYPE F F F I\nWIDTH 1\n"
      "HEIGHT 1\nPOINTS 1\nDATA ascii\n";
  const std::vector<Row> rows = {
      {"uchar.ply", ply_head("ascii", 2, "property uchar red\n") + "0 0 0.02 255\n0 0 0.02 300\n",
       "tg_uchar.ply:10: PLY vertex 2, red: '300' is out of range for its 1-byte unsigned type"},
      {"uchar_neg.ply", ply_head("ascii", 1, "property uchar red\n") + "0 0 0.02 -1\n",
       "out of range"},
      {"char_frac.ply", ply_head("ascii", 1, "property char label\n") + "0 0 0.02 1.5\n",
       "'1.5' is not an integer"},
      {"float.ply", ply_head("ascii", 1) + "0 0 1e39\n",
       "'1e39' is out of range for its 4-byte float"},
      {"u8.pcd", pcd_u8 + "0 0 0.02 300\n", "tg_u8.pcd:9: PCD ASCII point 1, field label: '300'"},
      {"i8.pcd", pcd_i8 + "0 0 0.02 -129\n", "1-byte signed type"},
  };
  for (const auto& r : rows) {
    const std::string path = "/tmp/tg_" + r.name;
    write_bytes(path, r.text);
    INFO(r.name);
    CHECK_THROWS_WITH_AS(cloud::load_cloud_file(path), doctest::Contains(r.message.c_str()),
                         FormatError);
  }
  // The edges of the range are values of the type.
  write_bytes("/tmp/tg_i8.pcd", pcd_i8 + "0 0 0.02 -128\n");
  CHECK(cloud::load_cloud_file("/tmp/tg_i8.pcd").points_m.cols() == 1);
}

TEST_CASE("a point beyond the scene's bound is refused by file and point index, ASCII and binary") {
  REQUIRE(cloud::kMaxCloudCoordinate_m == 10.0f);
  // The old reader took a point at 1e38: a blank snapshot that still claimed 400 points.
  std::string far = ascii_points(400);
  far.replace(0, far.find('\n'), "1e38 0 0.02");
  write_bytes("/tmp/tg_far.pcd", pcd_head(400, 1, "ascii") + far);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_far.pcd"),
                       doctest::Contains("tg_far.pcd: point 1 has x = 1e+38 m"), FormatError);
  std::string big;  // big-endian; y of point 57 at -1e38
  for (int i = 0; i < 400; ++i) {
    pack<float>(big, 0.001 * (i % 50), true);
    pack<float>(big, i == 56 ? -1e38 : 0.001 * (i / 50), true);
    pack<float>(big, 0.02, true);
  }
  write_bytes("/tmp/tg_far.ply", ply_head("binary_big_endian", 400) + big);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_far.ply"),
                       doctest::Contains("tg_far.ply: point 57 has y = -1e+38 m"), FormatError);
  // An infinity is no hole; a double 11 m away is beyond the bound before it is a float.
  write_bytes("/tmp/tg_inf.pcd", pcd_head(1, 1, "ascii") + "0 inf 0.02\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_inf.pcd"),
                       doctest::Contains("point 1 has y = inf"), FormatError);
  write_bytes("/tmp/tg_far_double.ply",
              "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
              "property double y\nproperty double z\nend_header\n"
              "0 0 10\n0 0 -11\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_far_double.ply"),
                       doctest::Contains("point 2 has z = -11 m"), FormatError);
  // On the bound is inside, and NaN holes of an organised cloud stay.
  write_bytes("/tmp/tg_edge.pcd",
              pcd_head(2, 2, "ascii") + "10 -10 0.02\nnan nan nan\n0 0 0\n0 0 1\n");
  const CameraFrame edge = cloud::load_cloud_file("/tmp/tg_edge.pcd");
  CHECK(edge.points_m(0, 0) == 10.0f);
  CHECK(std::isnan(edge.points_m(0, 1)));
  CHECK(edge.width == 2);
}

TEST_CASE(
    "a list in the vertex element is refused; lists in other elements are walked, not trusted") {
  // PCL asserted (SIGABRT) on a vertex list count of 0xFFFFFFF0.
  std::string data = binary_points(1);
  const std::uint32_t huge = 0xFFFFFFF0u;
  data.append(reinterpret_cast<const char*>(&huge), 4);
  write_bytes("/tmp/tg_vlist.ply",
              ply_head("binary_little_endian", 1, "property list uint int idx\n") + data);
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_vlist.ply"),
                       doctest::Contains("tg_vlist.ply:7: PLY vertex element has a list property"),
                       FormatError);
  const std::string faces = "element face 1\nproperty list uint int vertex_indices\n";
  write_bytes("/tmp/tg_flist.ply",
              ply_head("binary_little_endian", 3, faces) + binary_points(3) + data.substr(12));
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_flist.ply"),
                       doctest::Contains("truncated in element face 1 of 1"), FormatError);
  // A real triangle reads, binary and ASCII.
  std::string tri = binary_points(3);
  for (const std::uint32_t w : {3u, 0u, 1u, 2u}) tri.append(reinterpret_cast<const char*>(&w), 4);
  write_bytes("/tmp/tg_tri.ply", ply_head("binary_little_endian", 3, faces) + tri);
  CHECK(cloud::load_cloud_file("/tmp/tg_tri.ply").points_m.cols() == 3);
  write_bytes("/tmp/tg_tri.ply", ply_head("ascii", 3, faces) + ascii_points(3) + "3 0 1 2\n");
  CHECK(cloud::load_cloud_file("/tmp/tg_tri.ply").points_m.cols() == 3);
  write_bytes("/tmp/tg_tri.ply", ply_head("ascii", 3, faces) + ascii_points(3) + "4 0 1 2\n");
  CHECK_THROWS_WITH_AS(cloud::load_cloud_file("/tmp/tg_tri.ply"),
                       doctest::Contains("tg_tri.ply:13: PLY face 1 has too few values"),
                       FormatError);
}
