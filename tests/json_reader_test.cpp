// The typed reader of an eval run's files: a missing key or one of another type names the file
// and the key's path; null is "not measured" only where a key may be null.
#include "tissueguard/run/json_reader.h"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tissueguard/core/error.h"

using nlohmann::json;
using tissueguard::FormatError;
using tissueguard::run::JsonReader;

namespace {
// The message of the FormatError `f` throws ("" when it throws none).
template <typename F>
std::string refusal(F f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("a missing key is an error naming the file and the key's path, never a default") {
  const json j = {{"confusion", {{"tp", 3}}}};
  const JsonReader s(j, "run/summary.json");
  CHECK(s.object("confusion").integer("tp") == 3);
  CHECK(refusal([&] { s.object("confusion").integer("fn"); }) ==
        "run/summary.json: confusion.fn: missing");
  CHECK(refusal([&] { s.object("auroc"); }) == "run/summary.json: auroc: missing");
  CHECK(refusal([&] { s.number_or_null("measured"); }) == "run/summary.json: measured: missing");
}

TEST_CASE("a key of another type is an error naming it") {
  const json j = {{"suite", 1}, {"trials", 2.5}, {"ci", {1, 2, 3}}, {"ok", "yes"}};
  const JsonReader s(j, "f.json");
  CHECK(refusal([&] { s.string("suite"); }) == "f.json: suite: not a string");
  CHECK(refusal([&] { s.integer("trials"); }) == "f.json: trials: not an integer");
  CHECK(refusal([&] { s.interval("ci"); }) == "f.json: ci: not an interval [lo, hi] or null");
  CHECK(refusal([&] { s.boolean("ok"); }) == "f.json: ok: not true or false");
  CHECK(s.number("trials") == doctest::Approx(2.5));
}

TEST_CASE("null is not measured where a key may be null, and refused where a value is needed") {
  const json j = {{"u1", nullptr}, {"ci", nullptr}, {"noise", nullptr}, {"v", 0.5}};
  const JsonReader s(j, "f.json");
  CHECK_FALSE(s.number_or_null("u1").has_value());
  CHECK_FALSE(s.interval("ci").has_value());
  CHECK_FALSE(s.object_or_null("noise").has_value());
  CHECK_FALSE(s.optional_object("absent").has_value());
  CHECK(refusal([&] { s.object_or_null("absent"); }) == "f.json: absent: missing");
  CHECK(*s.number_or_null("v") == doctest::Approx(0.5));
  CHECK(refusal([&] { s.number("u1"); }) == "f.json: u1: not a number");
}

TEST_CASE("an element of a list names its index, a member of an object its key") {
  const json j = {{"rows", json::array({{{"n", 1}}, {{"m", 2}}})}, {"kl", {{"position", 1}}}};
  const JsonReader s(j, "f.json");
  const auto rows = s.objects("rows");
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].integer("n") == 1);
  CHECK(refusal([&] { rows[1].integer("n"); }) == "f.json: rows[1].n: missing");
  CHECK(refusal([&] { s.object("kl").members(); }) == "f.json: kl.position: not an object");
}

TEST_CASE("a file that is not JSON is an error naming it") {
  const auto path = std::filesystem::temp_directory_path() / "tg_json_reader_test.json";
  std::ofstream(path) << "{\"a\": ";
  const std::string why = refusal([&] { tissueguard::run::read_json_file(path.string()); });
  CHECK(why.find(path.string() + ": not JSON") == 0);
  std::filesystem::remove(path);
  CHECK(refusal([&] { tissueguard::run::read_json_file(path.string()); }) ==
        path.string() + ": cannot be read");
}
