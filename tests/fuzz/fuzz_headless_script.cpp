// libFuzzer target: the headless-script parser (run::load_headless_script). Bad input must
// end in tissueguard::Error; anything else is a finding.
#include <cstdint>

#include "fuzz_input_file.h"
#include "tissueguard/core/error.h"
#include "tissueguard/run/headless.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = tg_fuzz::scratch_path(".yaml");
  tg_fuzz::write_input(path, data, size);
  try {
    (void)tissueguard::run::load_headless_script(path);
  } catch (const tissueguard::Error&) {
  }
  return 0;
}
