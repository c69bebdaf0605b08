#include <doctest/doctest.h>

#include <cmath>
#include <fstream>

#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"

using namespace tissueguard;

TEST_CASE("an episode record round-trips line by line") {
  const std::string path = "/tmp/tg_record_test.jsonl";
  {
    io::EpisodeRecordWriter w(path);
    w.write({{"kind", "header"}, {"scenario", "default"}});
    w.write({{"kind", "step"}, {"step", 1}, {"var_p", 0.5}});
    CHECK(w.lines() == 2);
  }
  auto lines = io::read_episode_record(path);
  REQUIRE(lines.size() == 2);
  CHECK(lines[1]["step"] == 1);
}

TEST_CASE("NaN values are written as null, never as invalid JSON") {
  const std::string path = "/tmp/tg_record_nan.jsonl";
  {
    io::EpisodeRecordWriter w(path);
    w.write({{"v", std::nan("")}});
  }
  auto lines = io::read_episode_record(path);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0]["v"].is_null());
}

TEST_CASE("a torn last line is ignored but a bad middle line names the file and line") {
  const std::string path = "/tmp/tg_record_torn.jsonl";
  std::ofstream(path) << "{\"a\":1}\n{\"b\":2}\n{\"c\":";
  CHECK(io::read_episode_record(path).size() == 2);
  std::ofstream(path) << "{\"a\":1}\nnot json\n{\"c\":3}\n";
  CHECK_THROWS_WITH_AS(io::read_episode_record(path), doctest::Contains((path + ":2:").c_str()),
                       FormatError);
}

TEST_CASE("a full disk is reported as an error naming the record") {
  // /dev/full accepts the open and fails every write with ENOSPC.
  io::EpisodeRecordWriter w("/dev/full", false);
  CHECK_THROWS_WITH_AS(w.write({{"kind", "step"}}), doctest::Contains("/dev/full:1"), FormatError);
}
