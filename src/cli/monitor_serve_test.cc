// `heed monitor --serve 127.0.0.1:0 --realtime` with real HTTP clients reading the dashboard's
// event stream and page while the replay runs: the server thread (cpp-httplib), the engine's
// Publish and the clients at the same time. In the tsan build (heed_tsan_tests, `ctest --preset
// tsan`) the heed binary is the ThreadSanitizer one, so a race in the dashboard shows up as its
// report on stderr, which fails the test.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "src/testing/test_util.h"

extern char** environ;

namespace heed::cli {
namespace {

using Clock = std::chrono::steady_clock;
using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::ScratchDir;

// A child process whose stderr the test reads line by line, with a deadline.
class Child {
 public:
  explicit Child(const std::vector<std::string>& argv) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
    posix_spawn_file_actions_addclose(&fa, fds[0]);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    close(fds[1]);
    fd_ = fds[0];
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (fd_ >= 0) close(fd_);
  }
  bool started() const { return pid_ > 0; }
  // Reads stderr until a line contains `what` (true) or the deadline passes / EOF (false).
  bool WaitFor(const std::string& what, Clock::time_point deadline, std::string* line = nullptr) {
    for (;;) {
      for (size_t nl; (nl = buf_.find('\n', scanned_)) != std::string::npos;) {
        const std::string l = buf_.substr(scanned_, nl - scanned_);
        scanned_ = nl + 1;
        if (l.find(what) != std::string::npos) {
          if (line != nullptr) *line = l;
          return true;
        }
      }
      if (!ReadSome(deadline)) return false;
    }
  }
  // Sends `sig` and waits up to `timeout` for the exit; the exit code, or -1.
  int Stop(int sig, std::chrono::milliseconds timeout) {
    kill(pid_, sig);
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        while (ReadSome(Clock::now() + std::chrono::milliseconds(200))) {
        }
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      ReadSome(Clock::now() + std::chrono::milliseconds(50));
    }
    return -1;
  }
  const std::string& stderr_text() const { return buf_; }

 private:
  bool ReadSome(Clock::time_point deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return false;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) return false;
    char chunk[4096];
    const ssize_t n = read(fd_, chunk, sizeof chunk);
    if (n <= 0) return false;
    buf_.append(chunk, static_cast<size_t>(n));
    return true;
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  std::string buf_;
  size_t scanned_ = 0;
};

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = 0; (p = s.find(what, p)) != std::string::npos; p += what.size()) ++n;
  return n;
}

TEST(MonitorServeTest, DashboardStreamsWhileTheReplayRuns) {
  ScratchDir dir;
  const RunResult sim = RunHeed("simulate -q --seed 3 --hours 0.02 --out " + dir.Sub("study"));
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const auto t0 = Clock::now();
  // Paced at 60x the data's clock: the replay of the drive's ~70 s of data takes about a second,
  // time enough for the clients to read while the engine publishes.
  Child heed({HEED_BINARY, "monitor", dir.Sub("study/drive_L"), "--events", dir.Sub("events.csv"),
              "--serve", "127.0.0.1:0", "--serve-wait-s", "20", "--realtime", "--speed", "60",
              "-q"});
  ASSERT_TRUE(heed.started());
  std::string line;
  ASSERT_TRUE(heed.WaitFor("dashboard at http://127.0.0.1:", t0 + std::chrono::seconds(30), &line))
      << heed.stderr_text();
  const int port = std::stoi(line.substr(line.rfind(':') + 1));
  ASSERT_GT(port, 0) << line;

  // The stream's reader: every byte until the server ends it or the test says stop.
  std::atomic<bool> stop{false};
  std::string stream;
  std::thread reader([&] {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(5, 0);
    c.Get("/events", [&](const char* data, size_t n) {
      stream.append(data, n);
      return !stop.load();
    });
  });
  // A second client loading the page over and over while the replay runs.
  int pages = 0;
  std::thread pager([&] {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(5, 0);
    while (!stop.load()) {
      auto r = c.Get("/");
      if (r && r->status == 200 && r->body.find("<html") != std::string::npos) ++pages;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const bool done = heed.WaitFor("replay done", t0 + std::chrono::seconds(120));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the last state to the reader
  stop = true;
  const int exit_code = heed.Stop(SIGTERM, std::chrono::seconds(20));
  reader.join();
  pager.join();
  EXPECT_TRUE(done) << heed.stderr_text();
  EXPECT_EQ(exit_code, 0) << heed.stderr_text();
  EXPECT_EQ(heed.stderr_text().find("ThreadSanitizer"), std::string::npos) << heed.stderr_text();
  EXPECT_EQ(Count(stream, "event: config\n"), 1u) << stream.substr(0, 400);
  EXPECT_GE(Count(stream, "event: state\n"), 3u) << stream.substr(0, 400);
  EXPECT_GE(pages, 1);
}

}  // namespace
}  // namespace heed::cli
