// The dataset shard format: round trip, torn tails, resume, corruption.
#include "tissueguard/io/dataset.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <tuple>
#include <vector>

#include "tissueguard/core/error.h"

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

namespace {

// Sets float `index` of the payload of record `record` (P = 16, C = 4) and fixes the
// record's CRC: a bad value that no CRC check can catch.
void patch_float(const std::string& path, std::size_t record, std::size_t index, float value) {
  std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
  const std::streamoff body_at = static_cast<std::streamoff>(kHeader + record * kRecord16x4 + 4);
  std::vector<unsigned char> body(kRecord16x4 - 4);
  f.seekg(body_at);
  f.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  std::memcpy(body.data() + 12 + 4 * index, &value, 4);
  const std::uint32_t crc = tissueguard::io::record_crc32(body.data(), body.size() - 4);
  std::memcpy(body.data() + body.size() - 4, &crc, 4);
  f.seekp(body_at);
  f.write(reinterpret_cast<const char*>(body.data()), static_cast<std::streamsize>(body.size()));
}

// Float indices in a P = 16, C = 4 payload.
constexpr std::size_t kCurrent = 0, kChannel = 3 * 16, kGoal = 4 * 16, kGrasp = 7 * 16,
                      kTranslation = kGrasp + 3, kRotation = kTranslation + 3;

std::string read_error(const std::string& path) {
  try {
    DatasetReader r(path, nullptr);
    Sample s;
    while (r.next(s)) {
    }
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE(
    "values no CRC can catch are refused when read, naming the file, the record and the value") {
  const float nan = std::numeric_limits<float>::quiet_NaN(),
              inf = std::numeric_limits<float>::infinity();
  const std::vector<std::tuple<std::size_t, float, std::string>> cases = {
      {kCurrent + 5, nan, "current cloud point 5 is not finite"},
      {kCurrent + 16 + 2, inf, "current cloud point 2 is not finite"},
      {kGoal + 32 + 7, nan, "goal cloud point 7 is not finite"},
      {kGoal + 1, 1e6f, "goal cloud point 1 is 1e+06 m from the base"},
      {kChannel + 4, 0.5f, "current cloud manipulation channel 0 of point 4 is 0.5"},
      {kGrasp + 1, nan, "grasp point 0 is not finite or absurd"},
      {kTranslation, 3e38f, "translation 0 is 3e+38 m"},
      {kTranslation + 2, -2.0f, "translation 0 is 2"},
      {kTranslation + 1, nan, "translation 0 is not finite"},
      {kRotation + 4, 2.0f, "rotation 0 is not a rotation matrix"},
      {kRotation + 8, nan, "rotation 0 is not finite"},
  };
  for (const auto& [index, value, message] : cases) {
    auto dir = fresh_dir("values");
    const auto path = (dir / "shard-0000-of-0001.tgds").string();
    {
      DatasetWriter w(path, 16, 4);
      for (int i = 0; i < 3; ++i) w.write(make_sample(i, 16, 4));
    }
    patch_float(path, 2, index, value);
    const std::string e = read_error(path);
    INFO(message << " -> " << e);
    CHECK(e.find(path + ": record 2: " + message) == 0);
    fs::remove_all(dir);
  }
  // The writer refuses the same values.
  auto dir = fresh_dir("values_w");
  DatasetWriter w((dir / "s.tgds").string(), 16, 4);
  Sample s = make_sample(0, 16, 4);
  s.translation_m[0].x() = 3e38f;
  CHECK_THROWS_AS(w.write(s), FormatError);
  s = make_sample(0, 16, 4);
  s.rotation[0] *= 2.0f;
  CHECK_THROWS_AS(w.write(s), FormatError);
  fs::remove_all(dir);
}

TEST_CASE(
    "a torn tail is reported with the counts, and so is a dataset short of its dataset.yaml "
    "count") {
  auto dir = fresh_dir("torn_warn");
  const auto path = (dir / "shard-0000-of-0001.tgds").string();
  {
    DatasetWriter w(path, 16, 4);
    for (int i = 0; i < 5; ++i) w.write(make_sample(3 * i, 16, 4));  // scenario id 0
  }
  fs::resize_file(path, kHeader + 4 * kRecord16x4 + 77);
  std::ostringstream warn;
  DatasetReader r(dir.string(), &warn);
  CHECK(r.records() == 4);
  CHECK(r.torn_bytes() == 77);
  CHECK(warn.str().find(path + ": torn tail: 77 bytes after record 4") != std::string::npos);
  CHECK(warn.str().find("4 whole records used") != std::string::npos);
  std::ofstream(dir / "dataset.yaml")
      << "format: tgds-1\nscenario_id: 0\ncount: 600\npoints: 16\nchannels: 4\n";
  std::ostringstream warn2;
  DatasetReader r2(dir.string(), &warn2);
  CHECK(warn2.str().find("4 whole samples in the shards, dataset.yaml asks for 600") !=
        std::string::npos);
  std::ostringstream quiet;
  fs::resize_file(path, kHeader + 4 * kRecord16x4);
  std::ofstream(dir / "dataset.yaml")
      << "format: tgds-1\nscenario_id: 0\ncount: 4\npoints: 16\nchannels: 4\n";
  DatasetReader r3(dir.string(), &quiet);
  CHECK(quiet.str().empty());
  fs::remove_all(dir);
}

TEST_CASE(
    "a garbage dataset.yaml and a record of a scenario it does not declare are refused by name") {
  auto dir = fresh_dir("identity");
  {
    DatasetWriter w((dir / "shard-0000-of-0001.tgds").string(), 16, 4);
    for (int i = 0; i < 3; ++i) w.write(make_sample(i, 16, 4));  // scenario ids 0, 1, 2
  }
  const std::string yaml = (dir / "dataset.yaml").string();
  auto error_with = [&](const std::string& text) {
    std::ofstream(yaml) << text;
    return read_error(dir.string());
  };
  const std::string good = "format: tgds-1\ncount: 3\npoints: 16\nchannels: 4\n";
  CHECK(error_with(good + "scenario_id: 0\nscenario_ids: [1, 2]\n") == "");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"count: [3\n", "YAML syntax error"},
      {"", "the file is empty"},
      {"- just\n- a list\n", "expected a map"},
      {"this is not yaml: [\n", "YAML syntax error"},
      {"format: tgds-2\ncount: 3\npoints: 16\nchannels: 4\nscenario_id: 0\n",
       "'format' is not tgds-1"},
      {good + "scenario_id: zero\n", "'scenario_id' is not an integer"},
      {good, "'scenario_id' is missing"},
      {"format: tgds-1\ncount: 3\npoints: 1024\nchannels: 4\nscenario_id: 0\n",
       "says 1024 points x 4 channels"},
      {good + "scenario_id: 0\nscenario_id: 1\n", "duplicate key"},
      {good + "scenario_id: 0\n", "record 1: scenario id 1 is not one of " + yaml + "'s scenarios"},
      {good + "scenario_id: 0\nscenario_ids: [2]\n", "record 1: scenario id 1"},
      {good + "scenario_id: 0\nscenario_ids: 1\n", "'scenario_ids' is not a list"},
  };
  for (const auto& [text, message] : bad) {
    const std::string e = error_with(text);
    INFO(text << " -> " << e);
    CHECK(e.find(message) != std::string::npos);
    CHECK(e.find("dataset.yaml") != std::string::npos);
  }
  fs::remove_all(dir);
}
