// tissueguard: one executable, one subcommand per file in commands/.
#include <fcntl.h>
#include <malloc.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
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

// A closed standard stream's number would go to the next file opened (an output, which
// printing would then corrupt): it is held by /dev/null opened read-only, so that a write
// to it still fails (EBADF) as it would on the closed stream, and is reported at exit.
void hold_closed_std_streams() {
  for (int fd = 0; fd <= 2; ++fd)
    if (::fcntl(fd, F_GETFD) < 0 && errno == EBADF) {
      const int held = ::open("/dev/null", O_RDONLY);
      if (held >= 0 && held != fd) {
        ::dup2(held, fd);
        ::close(held);
      }
    }
}

// Every command's stdout is its result: what could not be written (a closed stdout, a full
// disk) fails the run (exit 1) with a message naming stdout, rather than exit 0 with the
// result lost. One check for every command, after it has returned.
int check_stdout(const std::string& name, int status) {
  errno = 0;
  std::cout.flush();  // through stdout's buffer (synced with stdio): its errno is the cause
  int e = errno;
  const bool flushed = std::fflush(stdout) == 0;
  if (e == 0) e = errno;
  if (flushed && !std::ferror(stdout) && std::cout.good()) return status;
  std::cerr << "tissueguard" << (name.empty() ? "" : " " + name)
            << ": error: cannot write standard output: "
            << (e ? std::strerror(e) : "a write failed") << "\n";
  return status == tissueguard::cli::kExitOk ? tissueguard::cli::kExitFailed : status;
}

int run_main(int argc, char** argv, std::string& name);

}  // namespace

int main(int argc, char** argv) {
  hold_closed_std_streams();
  std::string name;
  const int status = run_main(argc, argv, name);
  return check_stdout(name, status);
}

namespace {

int run_main(int argc, char** argv, std::string& name) {
  // glibc hands freed blocks back to the OS and the page faults then dominate LibTorch's
  // inference (measured 3-8x slower): keep the heap.
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, -1);

  using namespace tissueguard::cli;
  std::vector<std::string> args(argv + 1, argv + argc);
  name = "console";
  if (!args.empty() && args[0].rfind("-", 0) != 0) {
    name = args[0];
    args.erase(args.begin());
  } else if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    name.clear();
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

}  // namespace
