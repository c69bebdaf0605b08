// tissueguard: one executable, one subcommand per file in commands/.
#include <malloc.h>

#include <iostream>
#include <new>

#include "command.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"

namespace {

void print_overview() {
  std::cout << "tissueguard - supervised autonomous soft-tissue manipulation on the dVRK\n\n"
               "usage: tissueguard [SUBCOMMAND] [--help] [flags]\n"
               "       (no subcommand: the console on the simulated default)\n\nsubcommands:\n";
  for (const auto& [name, cmd] : tissueguard::cli::registry())
    std::cout << "  " << name << std::string(name.size() < 12 ? 12 - name.size() : 1, ' ')
              << cmd.summary << "\n";
  std::cout << "\nexit status: 0 success, 1 a failed expectation or run, 2 bad usage or input\n";
}

}  // namespace

int main(int argc, char** argv) {
  // glibc hands freed blocks back to the OS and the page faults then dominate LibTorch's
  // inference (measured 3-8x slower): keep the heap.
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);

  using namespace tissueguard::cli;
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string name = "console";
  if (!args.empty() && args[0].rfind("-", 0) != 0) {
    name = args[0];
    args.erase(args.begin());
  } else if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    print_overview();
    return kExitOk;
  }
  auto it = registry().find(name);
  if (it == registry().end()) {
    std::cerr << "tissueguard: unknown subcommand '" << name << "'\n\n";
    print_overview();
    return kExitBadInput;
  }
  try {
    Args parsed(args, name);
    if (parsed.help()) {
      std::cout << "usage: tissueguard " << name << " " << it->second.usage << "\n";
      return kExitOk;
    }
    return it->second.run(parsed);
  } catch (const UsageError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n(see tissueguard " << name
              << " --help)\n";
    return kExitBadInput;
  } catch (const tissueguard::ConfigError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const tissueguard::FormatError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const tissueguard::ModelError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const tissueguard::CloudError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const tissueguard::io::OutputConflict& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const tissueguard::io::OutputError& e) {
    std::cerr << "tissueguard " << name << ": " << e.what() << "\n";
    return kExitFailed;
  } catch (const std::bad_alloc&) {
    std::cerr << "tissueguard " << name << ": error: out of memory\n";
    return kExitFailed;
  } catch (const std::exception& e) {
    std::cerr << "tissueguard " << name << ": error: " << e.what() << "\n";
    return kExitFailed;
  }
}
