// Runs a piece of a test in a child process with a memory cap (RLIMIT_AS), a CPU-time cap
// (RLIMIT_CPU: the bound that does not depend on how loaded the machine is) and a generous
// wall-clock bound, so a regression that hangs or exhausts memory fails the test instead of
// the machine.
#pragma once

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>

namespace heed::testing {

struct BoundedResult {
  bool finished = false;  // within the wall-clock bound
  int exit_code = -1;     // the child's exit code (-1: killed by a signal)
  double seconds = 0.0;
  std::string Describe() const {
    if (!finished) return "did not finish in time (" + std::to_string(seconds) + " s)";
    return "exit " + std::to_string(exit_code) + " after " + std::to_string(seconds) + " s";
  }
};

// The address-space cap applies only without sanitizers (they reserve terabytes of shadow).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kCapAddressSpace = false;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kCapAddressSpace = false;
#else
inline constexpr bool kCapAddressSpace = true;
#endif
#else
inline constexpr bool kCapAddressSpace = true;
#endif

// Wall-clock bound for a CPU-time cap: room for a machine loaded several times over.
inline double WallBound(int cpu_seconds) { return 30.0 + 10.0 * cpu_seconds; }

// `body` returns the child's exit code (0: what the test expects happened). Over
// `cpu_seconds` of CPU the child is killed (SIGXCPU/SIGKILL: exit_code -1).
inline BoundedResult RunBounded(const std::function<int()>& body, int cpu_seconds,
                                size_t max_bytes = size_t{1} << 30) {
  const double max_seconds = WallBound(cpu_seconds);
  BoundedResult r;
  std::fflush(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    if (kCapAddressSpace) {
      rlimit lim{max_bytes, max_bytes};
      setrlimit(RLIMIT_AS, &lim);
    }
    const rlim_t cpu = static_cast<rlim_t>(cpu_seconds);
    rlimit cpu_lim{cpu, cpu + 1};
    setrlimit(RLIMIT_CPU, &cpu_lim);
    int code = 3;
    try {
      code = body();
    } catch (...) {
      code = 4;  // std::bad_alloc under the cap, say
    }
    std::fflush(nullptr);
    _exit(code);
  }
  if (pid < 0) return r;
  for (;;) {
    int status = 0;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (waitpid(pid, &status, WNOHANG) == pid) {
      r.finished = true;
      r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      return r;
    }
    if (r.seconds > max_seconds) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
      return r;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace heed::testing
