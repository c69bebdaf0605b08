#pragma once
// The files in tests/data/ (its README.md says where each comes from and under which licence).
#include <string>

namespace tissueguard::test {

inline std::string test_data(const std::string& name) {
  return std::string(TG_SOURCE_DIR) + "/tests/data/" + name;
}

}  // namespace tissueguard::test
