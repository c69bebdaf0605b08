// The dataset shard format: round trip, torn tails, resume, corruption.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <Eigen/Geometry>
#include <random>
#include <unistd.h>

#include "tissueguard/core/error.h"
#include "tissueguard/io/dataset.h"

namespace fs = std::filesystem;
using tissueguard::FormatError;
using tissueguard::io::DatasetReader;
using tissueguard::io::DatasetWriter;
using tissueguard::io::Sample;

namespace {

fs::path fresh_dir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("tg_dataset_test_" + name + "_" +
                                            std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A sample whose every value is derived from its index, so a read-back can be checked exactly.
Sample make_sample(int index, int points, int channels) {
  Sample s;
  s.seed = 1000003ull * static_cast<unsigned>(index) + 7;
  s.scenario_id = static_cast<std::uint32_t>(index % 3);
  std::mt19937 rng(static_cast<unsigned>(index));
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  s.current.resize(channels, points);
  s.goal.resize(3, points);
  for (int i = 0; i < points; ++i) {
    for (int c = 0; c < 3; ++c) s.current(c, i) = u(rng);
    for (int c = 3; c < channels; ++c) s.current(c, i) = (i % (c + 2) == 0) ? 1.f : 0.f;
    for (int c = 0; c < 3; ++c) s.goal(c, i) = u(rng);
  }
  const int arms = channels - 3;
  for (int a = 0; a < arms; ++a) {
    s.grasp_m.emplace_back(u(rng), u(rng), u(rng));
    s.translation_m.emplace_back(u(rng), u(rng), u(rng));
    Eigen::Matrix3f r;
    r = Eigen::AngleAxisf(u(rng) * 5, Eigen::Vector3f::UnitZ());
    s.rotation.push_back(r);
  }
  return s;
}

void check_equal(const Sample& a, const Sample& b) {
  CHECK(a.seed == b.seed);
  CHECK(a.scenario_id == b.scenario_id);
  REQUIRE(a.current.rows() == b.current.rows());
  REQUIRE(a.current.cols() == b.current.cols());
  CHECK((a.current - b.current).cwiseAbs().maxCoeff() == 0.f);
  CHECK((a.goal - b.goal).cwiseAbs().maxCoeff() == 0.f);
  REQUIRE(a.grasp_m.size() == b.grasp_m.size());
  for (std::size_t k = 0; k < a.grasp_m.size(); ++k) {
    CHECK(a.grasp_m[k] == b.grasp_m[k]);
    CHECK(a.translation_m[k] == b.translation_m[k]);
    CHECK(a.rotation[k] == b.rotation[k]);
  }
}

// Record size for P points, C channels, k = C-3 arms: 4 (length) + 8 + 4 + 4*(C*P + 3P + 15k)
// + 4 (CRC). For P = 16, C = 4: 4 + 8 + 4 + 4*(64 + 48 + 15) + 4 = 528 bytes.
constexpr std::uintmax_t kRecord16x4 = 528;
constexpr std::uintmax_t kHeader = 16;

}  // namespace

TEST_CASE("samples written to a shard read back bit for bit, in order") {
  auto dir = fresh_dir("roundtrip");
  const auto path = (dir / tissueguard::io::shard_file_name(0, 1)).string();
  {
    DatasetWriter w(path, 16, 4);
    for (int i = 0; i < 5; ++i) w.write(make_sample(i, 16, 4));
    w.flush();
    CHECK(w.count() == 5);
  }
  CHECK(fs::file_size(path) == kHeader + 5 * kRecord16x4);
  DatasetReader r(path);
  CHECK(r.points() == 16);
  CHECK(r.channels() == 4);
  CHECK(r.count() == 5);
  Sample s;
  for (int i = 0; i < 5; ++i) {
    REQUIRE(r.next(s));
    check_equal(s, make_sample(i, 16, 4));
  }
  CHECK_FALSE(r.next(s));
  r.rewind();
  REQUIRE(r.next(s));
  check_equal(s, make_sample(0, 16, 4));
  fs::remove_all(dir);
}

TEST_CASE("a bimanual dataset directory reads all shards in name order") {
  auto dir = fresh_dir("bimanual");
  {
    DatasetWriter w1((dir / tissueguard::io::shard_file_name(1, 2)).string(), 8, 5);
    w1.write(make_sample(10, 8, 5));
    DatasetWriter w0((dir / tissueguard::io::shard_file_name(0, 2)).string(), 8, 5);
    w0.write(make_sample(0, 8, 5));
    w0.write(make_sample(1, 8, 5));
  }
  DatasetReader r(dir.string());
  CHECK(r.channels() == 5);
  CHECK(r.count() == 3);
  Sample s;
  // shard-0000 first (samples 0, 1), then shard-0001 (sample 10).
  for (int expected : {0, 1, 10}) {
    REQUIRE(r.next(s));
    CHECK(s.grasp_m.size() == 2);
    check_equal(s, make_sample(expected, 8, 5));
  }
  CHECK_FALSE(r.next(s));
  fs::remove_all(dir);
}

TEST_CASE("a torn tail record is ignored by readers and truncated away by a resuming writer") {
  auto dir = fresh_dir("torn");
  const auto path = (dir / "shard-0000-of-0001.tgds").string();
  {
    DatasetWriter w(path, 16, 4);
    for (int i = 0; i < 4; ++i) w.write(make_sample(i, 16, 4));
  }
  // Simulate a writer killed in the middle of record 3: 100 of its 528 bytes made it.
  fs::resize_file(path, kHeader + 3 * kRecord16x4 + 100);
  {
    DatasetReader r(path);
    CHECK(r.count() == 3);
    Sample s;
    int n = 0;
    while (r.next(s)) ++n;
    CHECK(n == 3);
  }
  {
    DatasetWriter w(path, 16, 4);
    CHECK(w.count() == 3);  // resumed after the three whole records
    w.write(make_sample(3, 16, 4));
  }
  CHECK(fs::file_size(path) == kHeader + 4 * kRecord16x4);
  // A file system that extended the file with zeros before the data landed: also torn.
  fs::resize_file(path, kHeader + 4 * kRecord16x4 + 300);
  {
    DatasetReader z(path);
    CHECK(z.count() == 4);
  }
  {
    DatasetWriter w(path, 16, 4);
    CHECK(w.count() == 4);
  }
  CHECK(fs::file_size(path) == kHeader + 4 * kRecord16x4);
  DatasetReader r(path);
  Sample s;
  for (int i = 0; i < 4; ++i) {
    REQUIRE(r.next(s));
    check_equal(s, make_sample(i, 16, 4));
  }
  CHECK_FALSE(r.next(s));
  fs::remove_all(dir);
}

TEST_CASE("a flipped byte fails the CRC and the error names the file and the record index") {
  auto dir = fresh_dir("crc");
  const auto path = (dir / "shard-0000-of-0001.tgds").string();
  {
    DatasetWriter w(path, 16, 4);
    for (int i = 0; i < 3; ++i) w.write(make_sample(i, 16, 4));
  }
  {
    // Flip one byte inside record 1's goal cloud (offset 300 into the record).
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(kHeader + kRecord16x4 + 300));
    char c = 0;
    f.seekg(f.tellp());
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x5a);
    f.seekp(static_cast<std::streamoff>(kHeader + kRecord16x4 + 300));
    f.write(&c, 1);
  }
  DatasetReader r(path);
  Sample s;
  REQUIRE(r.next(s));  // record 0 is intact
  std::string message;
  try {
    r.next(s);
  } catch (const FormatError& e) {
    message = e.what();
  }
  CHECK(message.find(path) != std::string::npos);
  CHECK(message.find("record 1") != std::string::npos);
  CHECK(message.find("CRC") != std::string::npos);
  // A resuming writer refuses a shard with a corrupt record before its tail.
  CHECK_THROWS_AS(DatasetWriter(path, 16, 4), FormatError);
  fs::remove_all(dir);
}

TEST_CASE("the writer refuses non-finite values and wrong shapes, and resuming another shape") {
  auto dir = fresh_dir("validate");
  const auto path = (dir / "s.tgds").string();
  DatasetWriter w(path, 16, 4);
  Sample s = make_sample(0, 16, 4);
  s.goal(1, 3) = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_AS(w.write(s), FormatError);
  Sample t = make_sample(0, 8, 4);
  CHECK_THROWS_AS(w.write(t), FormatError);
  Sample u = make_sample(0, 16, 4);
  u.rotation.clear();
  CHECK_THROWS_AS(w.write(u), FormatError);
  CHECK(w.count() == 0);
  w.write(make_sample(1, 16, 4));
  w.flush();
  CHECK_THROWS_AS(DatasetWriter(path, 32, 4), FormatError);
  fs::remove_all(dir);
}

TEST_CASE("a file that is not a shard is rejected with its name") {
  auto dir = fresh_dir("magic");
  const auto path = (dir / "junk.tgds").string();
  std::ofstream(path) << "this is not a dataset at all";
  std::string message;
  try {
    DatasetReader r(path);
  } catch (const FormatError& e) {
    message = e.what();
  }
  CHECK(message.find("junk.tgds") != std::string::npos);
  CHECK(message.find("magic") != std::string::npos);
  fs::remove_all(dir);
}
