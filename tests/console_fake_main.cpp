// The console over the scripted FakeSession, for the tmux test of the screen itself
// (independent of the simulator and the policy): console_fake [request_step] [crash].
// "crash" raises SIGSEGV two seconds in, to check that a fatal signal restores the tty.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <thread>
#include <cstdlib>
#include <exception>

#include "console_fake_session.h"
#include "tissueguard/ui/console.h"

int main(int argc, char** argv) {
  const int request_at = argc > 1 ? std::atoi(argv[1]) : 3;
  tissueguard::ui::testing::FakeSession session(request_at);
  if (argc > 2 && std::strcmp(argv[2], "crash") == 0)
    std::thread([] {
      std::this_thread::sleep_for(std::chrono::seconds(2));
      std::raise(SIGSEGV);
    }).detach();
  tissueguard::ui::ConsoleOptions opt;
  if (const char* d = std::getenv("TG_SNAPSHOT_DIR")) opt.settings.snapshot_dir = d;
  try {
    const int rc = tissueguard::ui::run_console(session, opt);
    std::printf("console exited: %d, jogs %d, stopped %d\n", rc, session.jogs(), session.stopped() ? 1 : 0);
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "console_fake: %s\n", e.what());
    return 1;
  }
}
