// The one UTC timestamp of the written files: ISO 8601 to the second, in UTC, now.
#include "tissueguard/core/utc_time.h"

#include <doctest/doctest.h>

#include <ctime>
#include <regex>

TEST_CASE("the UTC timestamp is ISO 8601 to the second and names the current time") {
  const std::time_t before = std::time(nullptr);
  const std::string s = tissueguard::utc_now_iso8601();
  const std::time_t after = std::time(nullptr);
  REQUIRE(std::regex_match(s, std::regex(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z)")));
  std::tm tm{};
  REQUIRE(strptime(s.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm) != nullptr);
  const std::time_t t = timegm(&tm);  // read back as UTC: a local-time stamp would be off
  CHECK(t >= before);
  CHECK(t <= after);
}
