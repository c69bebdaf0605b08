// libFuzzer target: the application config loader (config::load_app_config). A bad file
// must end in tissueguard::Error (ConfigError with file:line: key); any other exception,
// a crash or a sanitizer report is a finding.
#include <cstdint>

#include "fuzz_input_file.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = tg_fuzz::scratch_path(".yaml");
  tg_fuzz::write_input(path, data, size);
  try {
    (void)tissueguard::config::load_app_config(path);
  } catch (const tissueguard::Error&) {
    // the documented outcome of a bad config
  }
  return 0;
}
