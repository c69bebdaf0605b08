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
  // is read: the loader never rescales).
  const int n = 12;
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
