// `heed monitor --serve 127.0.0.1:0 --realtime` with real HTTP clients reading the dashboard's
// event stream and page while the replay runs: the server's polling thread, the engine's
// Publish and the clients at the same time. In the tsan build (heed_tsan_tests, `ctest --preset
// tsan`) the heed binary is the ThreadSanitizer one, so a race in the dashboard shows up as its
// report on stderr, which fails the test.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <poll.h>
#include <signal.h>
#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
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

// A raw TCP connection to the dashboard (no client library: hostile clients send half a
// request, or never read).
int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return -1;
  }
  return fd;
}

bool SendAll(int fd, const std::string& s) {
  return send(fd, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
}

// What the server sends within `timeout` (until it closes, or `enough` bytes came).
std::string ReadFor(int fd, std::chrono::milliseconds timeout, size_t enough = 1 << 20) {
  std::string out;
  const auto deadline = Clock::now() + timeout;
  while (out.size() < enough) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left)) <= 0) break;
    char buf[4096];
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  return out;
}

// Issue #22: 500 unfinished requests, or 8 open event streams, left a new client unanswered
// (cpp-httplib's pool of 8 threads), SIGTERM waited for slow clients to leave, and any Host
// header was served (DNS rebinding). The dashboard now polls every socket on one thread.
TEST(MonitorServeTest, DashboardAnswersWhileHostileClientsHang) {
  ScratchDir dir;
  const RunResult sim = RunHeed("simulate -q --seed 3 --hours 0.02 --out " + dir.Sub("study"));
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const auto t0 = Clock::now();
  Child heed({HEED_BINARY, "monitor", dir.Sub("study/drive_L"), "--events", dir.Sub("events.csv"),
              "--serve", "127.0.0.1:0", "-q"});
  ASSERT_TRUE(heed.started());
  std::string line;
  ASSERT_TRUE(heed.WaitFor("dashboard at http://127.0.0.1:", t0 + std::chrono::seconds(30), &line))
      << heed.stderr_text();
  const int port = std::stoi(line.substr(line.rfind(':') + 1));
  ASSERT_TRUE(heed.WaitFor("replay done", t0 + std::chrono::seconds(60))) << heed.stderr_text();

  std::vector<int> fds;
  // 500 clients that send half a request and wait.
  for (int i = 0; i < 500; ++i) {
    const int fd = Connect(port);
    ASSERT_GE(fd, 0) << "connection " << i;
    ASSERT_TRUE(SendAll(fd, "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n"));
    fds.push_back(fd);
  }
  // 40 event streams that are never read past their first bytes: 32 (max_streams) are
  // served, the others refused with 503.
  int streaming = 0, refused = 0;
  for (int i = 0; i < 40; ++i) {
    const int fd = Connect(port);
    ASSERT_GE(fd, 0);
    ASSERT_TRUE(SendAll(fd, "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    const std::string head = ReadFor(fd, std::chrono::seconds(3), 12);
    if (head.rfind("HTTP/1.1 200", 0) == 0) ++streaming;
    if (head.rfind("HTTP/1.1 503", 0) == 0) ++refused;
    fds.push_back(fd);
  }
  EXPECT_EQ(streaming, 32);
  EXPECT_EQ(refused, 8);

  // A new page is answered at once.
  const auto asked = Clock::now();
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(2, 0);
  c.set_read_timeout(2, 0);
  auto page = c.Get("/");
  ASSERT_TRUE(page) << "no answer while 540 clients hang";
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("<html"), std::string::npos);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - asked).count(), 2.0);

  // Host: only this address (or an IP literal / localhost on loopback).
  auto host_reply = [&](const std::string& host) {
    const int fd = Connect(port);
    EXPECT_GE(fd, 0);
    EXPECT_TRUE(SendAll(fd, "GET / HTTP/1.1\r\nHost: " + host + "\r\n\r\n"));
    const std::string r = ReadFor(fd, std::chrono::seconds(2), 12);
    close(fd);
    return r.substr(0, 12);
  };
  EXPECT_EQ(host_reply("attacker.example:" + std::to_string(port)), "HTTP/1.1 421");
  EXPECT_EQ(host_reply("localhost:" + std::to_string(port)), "HTTP/1.1 200");
  EXPECT_EQ(host_reply("127.0.0.1:" + std::to_string(port)), "HTTP/1.1 200");

  // A client that stalls past request_timeout_s (5 s) is answered 408 and closed.
  const std::string timed_out = ReadFor(fds[0], std::chrono::seconds(8), 12);
  EXPECT_EQ(timed_out.substr(0, 12), "HTTP/1.1 408") << timed_out;

  // SIGTERM stops the server within a second, whatever the clients do.
  const auto term = Clock::now();
  const int exit_code = heed.Stop(SIGTERM, std::chrono::milliseconds(1000));
  const double stop_s = std::chrono::duration<double>(Clock::now() - term).count();
  for (const int fd : fds) close(fd);
  EXPECT_EQ(exit_code, 0) << heed.stderr_text();
  EXPECT_LT(stop_s, 1.0);
  EXPECT_EQ(heed.stderr_text().find("ThreadSanitizer"), std::string::npos) << heed.stderr_text();
}

}  // namespace
}  // namespace heed::cli
