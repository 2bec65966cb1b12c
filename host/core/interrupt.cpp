#include "core/interrupt.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace polytile {
namespace {

// Never destroyed: the watcher may still take them while static destructors run at exit.
std::mutex& registryMutex() {
  static auto* mutex = new std::mutex;
  return *mutex;
}

std::vector<std::string>& registry() {  // guarded by registryMutex()
  static auto* paths = new std::vector<std::string>;
  return *paths;
}

void writeAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t written = ::write(fd, text.data() + done, text.size() - done);
    if (written <= 0) return;
    done += size_t(written);
  }
}

[[noreturn]] void watch(sigset_t signals, std::string program) {
  int signal_number = 0;
  while (::sigwait(&signals, &signal_number) != 0) {
  }
  // Held until _exit: a thread about to create or rename a temporary waits here forever.
  registryMutex().lock();
  for (const std::string& path : registry()) ::unlink(path.c_str());
  const char* name = signal_number == SIGINT   ? "SIGINT"
                     : signal_number == SIGHUP ? "SIGHUP"
                                               : "SIGTERM";
  // A progress bar may have left the cursor mid-line on a terminal.
  writeAll(STDERR_FILENO, std::string(::isatty(STDERR_FILENO) ? "\n" : "") + program +
                              ": interrupted by " + name + "; unfinished outputs were removed\n");
  ::_exit(128 + signal_number);
}

}  // namespace

void installInterruptHandling(const char* program) {
  static std::once_flag once;
  std::call_once(once, [program] {
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGHUP);  // the terminal went away: the same situation
    if (const int error = ::pthread_sigmask(SIG_BLOCK, &signals, nullptr); error != 0)
      throw std::system_error(error, std::generic_category(), "pthread_sigmask");
    std::thread(watch, signals, std::string(program)).detach();
  });
}

void createTemporaryFile(const std::filesystem::path& path, const std::function<void()>& create) {
  std::lock_guard lock(registryMutex());
  registry().push_back(path.string());
  try {
    create();
  } catch (...) {
    registry().pop_back();
    throw;
  }
}

void finishTemporaryFile(const std::filesystem::path& path, const std::function<void()>& finish) {
  std::lock_guard lock(registryMutex());
  auto forget = [name = path.string()] {
    std::vector<std::string>& paths = registry();
    const auto it = std::find(paths.begin(), paths.end(), name);
    if (it != paths.end()) paths.erase(it);
  };
  try {
    finish();
  } catch (...) {
    forget();
    throw;
  }
  forget();
}

}  // namespace polytile
