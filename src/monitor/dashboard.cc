#include "heed/monitor/dashboard.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <list>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "dashboard_page.h"

namespace heed::monitor {
namespace {
using Clock = std::chrono::steady_clock;

constexpr size_t kMaxRequestBytes = 16 * 1024;  // request line and headers
constexpr auto kKeepAlive = std::chrono::seconds(1);  // a comment line on an idle stream

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool IsIpLiteral(const std::string& h) {
  in_addr a4;
  in6_addr a6;
  return inet_pton(AF_INET, h.c_str(), &a4) == 1 || inet_pton(AF_INET6, h.c_str(), &a6) == 1;
}

bool IsLoopbackName(const std::string& h) {
  return h == "localhost" || h == "::1" || h.rfind("127.", 0) == 0;
}

// The host part of a Host header: "name:port" -> "name", "[::1]:80" -> "::1".
std::string HostPart(std::string v) {
  v = Lower(v);
  if (!v.empty() && v.front() == '[') {
    const size_t close = v.find(']');
    return close == std::string::npos ? v : v.substr(1, close - 1);
  }
  const size_t colon = v.find(':');
  return colon == std::string::npos ? v : v.substr(0, colon);
}

std::string Response(int status, const char* reason, const std::string& type,
                     const std::string& body) {
  std::string r = fmt::format("HTTP/1.1 {} {}\r\nConnection: close\r\n", status, reason);
  if (!type.empty()) r += "Content-Type: " + type + "\r\n";
  r += fmt::format("Content-Length: {}\r\n\r\n", body.size());
  return r + body;
}

std::string Refusal(int status, const char* reason, const std::string& why) {
  return Response(status, reason, "text/plain; charset=utf-8", why + "\n");
}
}  // namespace

std::string DashboardOptions::Validate() const {
  if (host.empty()) return "host must not be empty";
  if (port < 0 || port > 65535) return "port must be in [0, 65535]";
  if (!(publish_interval_s > 0.0)) return "publish_interval_s must be > 0";
  if (max_events_kept == 0) return "max_events_kept must be > 0";
  if (max_connections == 0) return "max_connections must be > 0";
  if (max_streams == 0) return "max_streams must be > 0";
  if (!(request_timeout_s > 0.0)) return "request_timeout_s must be > 0";
  if (!(write_timeout_s > 0.0)) return "write_timeout_s must be > 0";
  if (max_stream_backlog_bytes == 0) return "max_stream_backlog_bytes must be > 0";
  return {};
}

Result<DashboardOptions> ParseServeAddress(const std::string& address) {
  const size_t colon = address.rfind(':');
  DashboardOptions o;  // a bare PORT listens on the loopback interface
  if (colon == 0 || (colon != std::string::npos && colon + 1 == address.size())) {
    return InvalidInput(fmt::format("--serve: '{}' is not [HOST:]PORT", address));
  }
  if (colon != std::string::npos) o.host = address.substr(0, colon);
  const std::string port = colon == std::string::npos ? address : address.substr(colon + 1);
  const auto [p, ec] = std::from_chars(port.data(), port.data() + port.size(), o.port);
  if (ec != std::errc() || p != port.data() + port.size() || o.port < 0 || o.port > 65535) {
    return InvalidInput(fmt::format("--serve: '{}' is not a port number", port));
  }
  return o;
}

struct Dashboard::Impl {
  DashboardOptions o;
  std::string config_json;
  std::thread thread;
  int port = 0;
  int listen_fd = -1;
  int wake_fd = -1;  // eventfd: Publish and the destructor wake the loop

  std::mutex mu;
  std::condition_variable cv;
  uint64_t state_seq = 0;
  std::string state_json;
  uint64_t event_seq = 0;                              // seq of the latest event
  std::deque<std::pair<uint64_t, std::string>> events;  // (seq, json), the latest ones
  Clock::time_point last_publish{};
  int clients = 0;  // pages that opened the event stream (ever)
  std::atomic<bool> stopping{false};

  struct Conn {
    int fd = -1;
    enum class State { kRequest, kReply, kStream } state = State::kRequest;
    std::string in;
    std::string out;
    size_t sent = 0;  // bytes of `out` already written
    Clock::time_point request_deadline;
    Clock::time_point last_progress;  // of writing
    Clock::time_point last_write;     // of a stream: for the keep-alive
    uint64_t seen_state = 0, seen_event = 0;
    bool eof = false;  // the client closed its side after a request: the reply still goes out
  };
  std::list<Conn> conns;
  size_t streams = 0;
  Clock::time_point accept_paused_until{};

  ~Impl() {
    for (Conn& c : conns) close(c.fd);
    if (listen_fd >= 0) close(listen_fd);
    if (wake_fd >= 0) close(wake_fd);
  }

  void Wake() const {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = write(wake_fd, &one, sizeof one);
  }

  bool HostAllowed(const std::string& header) const {
    const std::string h = HostPart(header);
    if (h.empty()) return false;
    if (IsIpLiteral(h) || h == Lower(o.host)) return true;
    if (h == "localhost" && IsLoopbackName(Lower(o.host))) return true;
    for (const std::string& a : o.allowed_hosts) {
      if (h == Lower(a)) return true;
    }
    return false;
  }

  // New log events and a new state for a stream (caller holds mu).
  void Feed(Conn& c) {
    for (const auto& [seq, json] : events) {
      if (seq > c.seen_event) c.out += "event: log\ndata: " + json + "\n\n";
    }
    c.seen_event = event_seq;
    if (state_seq != c.seen_state && !state_json.empty()) {
      c.out += "event: state\ndata: " + state_json + "\n\n";
      c.seen_state = state_seq;
    }
  }

  void Reply(Conn& c, std::string response) {
    c.state = Conn::State::kReply;
    c.out = std::move(response);
    c.sent = 0;
    c.last_progress = Clock::now();
    c.in.clear();
  }

  // A complete request head in c.in: route it.
  void Handle(Conn& c) {
    const size_t line_end = c.in.find("\r\n");
    const std::string line = c.in.substr(0, line_end);
    const size_t sp1 = line.find(' ');
    const size_t sp2 = sp1 == std::string::npos ? std::string::npos : line.find(' ', sp1 + 1);
    if (sp2 == std::string::npos) {
      return Reply(c, Refusal(400, "Bad Request", "malformed request line"));
    }
    const std::string method = line.substr(0, sp1);
    std::string target = line.substr(sp1 + 1, sp2 - sp1 - 1);
    target = target.substr(0, target.find('?'));
    std::string host;
    bool has_host = false;
    for (size_t p = line_end + 2; p < c.in.size();) {
      const size_t e = c.in.find("\r\n", p);
      if (e == std::string::npos || e == p) break;
      const std::string h = c.in.substr(p, e - p);
      const size_t colon = h.find(':');
      if (colon != std::string::npos && Lower(h.substr(0, colon)) == "host") {
        size_t b = colon + 1;
        while (b < h.size() && (h[b] == ' ' || h[b] == '\t')) ++b;
        size_t t = h.size();
        while (t > b && (h[t - 1] == ' ' || h[t - 1] == '\t')) --t;
        host = h.substr(b, t - b);
        has_host = true;
      }
      p = e + 2;
    }
    if (!has_host) return Reply(c, Refusal(400, "Bad Request", "no Host header"));
    if (!HostAllowed(host)) {
      return Reply(c, Refusal(421, "Misdirected Request",
                              "Host '" + host + "' is not this dashboard's address"));
    }
    if (method != "GET") return Reply(c, Refusal(405, "Method Not Allowed", "GET only"));
    if (target == "/") {
      return Reply(c, Response(200, "OK", "text/html; charset=utf-8", kDashboardPage));
    }
    if (target == "/favicon.ico") return Reply(c, Response(204, "No Content", "", ""));
    if (target != "/events") return Reply(c, Refusal(404, "Not Found", "not found"));
    if (streams >= o.max_streams) {
      return Reply(c, Refusal(503, "Service Unavailable",
                              fmt::format("the dashboard serves at most {} event streams at once",
                                          o.max_streams)));
    }
    ++streams;
    c.state = Conn::State::kStream;
    c.in.clear();
    c.out =
        "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-cache\r\n"
        "Connection: close\r\n\r\n";
    c.sent = 0;
    c.last_progress = c.last_write = Clock::now();
    {
      std::lock_guard<std::mutex> lock(mu);
      c.out += "event: config\ndata: " + config_json + "\n\n";
      Feed(c);
      ++clients;
    }
    cv.notify_all();
  }

  void Accept() {
    for (;;) {
      const int fd = accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        // Out of descriptors: the pending connection stays queued; accepting pauses a
        // moment instead of polling a listening socket that stays readable.
        if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
          accept_paused_until = Clock::now() + std::chrono::milliseconds(100);
        }
        return;
      }
      if (conns.size() >= o.max_connections) {
        const std::string r = Refusal(
            503, "Service Unavailable",
            fmt::format("the dashboard serves at most {} connections at once", o.max_connections));
        [[maybe_unused]] const ssize_t n = send(fd, r.data(), r.size(), MSG_NOSIGNAL);
        close(fd);
        continue;
      }
      Conn c;
      c.fd = fd;
      c.request_deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(o.request_timeout_s));
      conns.push_back(std::move(c));
    }
  }

  // Reads what the client sent; false when the connection is to be closed.
  bool Read(Conn& c) {
    char buf[4096];
    for (;;) {
      const ssize_t n = recv(c.fd, buf, sizeof buf, 0);
      if (n == 0) {  // the client left, or only closed its side after its request
        c.eof = true;
        return c.state == Conn::State::kReply;
      }
      if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
      if (c.state != Conn::State::kRequest) continue;  // a body or pipelining: ignored
      c.in.append(buf, static_cast<size_t>(n));
      if (c.in.find("\r\n\r\n") != std::string::npos) {
        Handle(c);
      } else if (c.in.size() > kMaxRequestBytes) {
        Reply(c, Refusal(431, "Request Header Fields Too Large", "request head too large"));
      }
    }
  }

  // Writes what it can; false when the connection is to be closed.
  bool Write(Conn& c, Clock::time_point now) {
    while (c.sent < c.out.size()) {
      const ssize_t n = send(c.fd, c.out.data() + c.sent, c.out.size() - c.sent, MSG_NOSIGNAL);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
        return false;
      }
      c.sent += static_cast<size_t>(n);
      c.last_progress = now;
    }
    if (c.sent == c.out.size()) {
      c.out.clear();
      c.sent = 0;
      if (c.state == Conn::State::kReply) {
        shutdown(c.fd, SHUT_WR);
        return false;
      }
    }
    return true;
  }

  void Loop() {
    std::vector<pollfd> fds;
    std::vector<std::list<Conn>::iterator> of;
    while (!stopping.load()) {
      Clock::time_point now = Clock::now();
      // Streams take what was published since their last turn.
      {
        std::lock_guard<std::mutex> lock(mu);
        for (Conn& c : conns) {
          if (c.state != Conn::State::kStream) continue;
          const size_t before = c.out.size();
          Feed(c);
          if (c.out.size() == before && c.out.empty() && now - c.last_write >= kKeepAlive) {
            c.out = ": keep-alive\n\n";
          }
          if (c.out.size() != before) c.last_write = now;
        }
      }
      fds.clear();
      of.clear();
      fds.push_back({wake_fd, POLLIN, 0});
      fds.push_back({listen_fd, static_cast<short>(now < accept_paused_until ? 0 : POLLIN), 0});
      Clock::time_point next = now + kKeepAlive;
      if (now < accept_paused_until) next = std::min(next, accept_paused_until);
      for (auto it = conns.begin(); it != conns.end(); ++it) {
        short ev = it->eof ? 0 : POLLIN;
        if (it->sent < it->out.size()) {
          ev |= POLLOUT;
          next = std::min(next, it->last_progress + std::chrono::duration_cast<Clock::duration>(
                                                        std::chrono::duration<double>(
                                                            o.write_timeout_s)));
        }
        if (it->state == Conn::State::kRequest) next = std::min(next, it->request_deadline);
        fds.push_back({it->fd, ev, 0});
        of.push_back(it);
      }
      const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next - now);
      const int timeout_ms = static_cast<int>(std::clamp<int64_t>(wait.count() + 1, 1, 1000));
      if (poll(fds.data(), fds.size(), timeout_ms) < 0 && errno != EINTR) break;
      if (stopping.load()) break;
      if (fds[0].revents & POLLIN) {
        uint64_t v;
        [[maybe_unused]] const ssize_t n = read(wake_fd, &v, sizeof v);
      }
      now = Clock::now();
      for (size_t k = 0; k < of.size(); ++k) {
        Conn& c = *of[k];
        const short re = fds[k + 2].revents;
        bool keep = true;
        if (re & (POLLIN | POLLHUP | POLLERR)) keep = Read(c);
        if (keep && c.sent < c.out.size()) keep = Write(c, now);
        if (keep && c.state == Conn::State::kRequest && now >= c.request_deadline) {
          Reply(c, Refusal(408, "Request Timeout", "request not received in time"));
          keep = Write(c, now);
        }
        if (keep && c.sent < c.out.size()) {
          const auto stalled = std::chrono::duration<double>(now - c.last_progress).count();
          if (stalled > o.write_timeout_s) keep = false;  // a client that reads nothing
        }
        if (keep && c.state == Conn::State::kStream &&
            c.out.size() - c.sent > o.max_stream_backlog_bytes) {
          keep = false;  // a stream read too slowly to keep up
        }
        if (!keep) {
          if (c.state == Conn::State::kStream) --streams;
          close(c.fd);
          conns.erase(of[k]);
        }
      }
      if (fds[1].revents & POLLIN) Accept();
    }
  }

  // Binds host:port (port 0: a free one); the error says why not.
  Status Bind() {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE;
    addrinfo* res = nullptr;
    const std::string service = std::to_string(o.port);
    if (const int e = getaddrinfo(o.host.c_str(), service.c_str(), &hints, &res); e != 0) {
      return IoError(fmt::format("--serve: cannot listen on {}:{}: {}", o.host, o.port,
                                 gai_strerror(e)));
    }
    std::string why = "no address";
    for (addrinfo* a = res; a != nullptr && listen_fd < 0; a = a->ai_next) {
      const int fd = socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC,
                            a->ai_protocol);
      if (fd < 0) continue;
      const int yes = 1;
      setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      if (bind(fd, a->ai_addr, a->ai_addrlen) == 0 && listen(fd, 512) == 0) {
        listen_fd = fd;
      } else {
        why = std::strerror(errno);
        close(fd);
      }
    }
    freeaddrinfo(res);
    if (listen_fd < 0) {
      return IoError(fmt::format("--serve: cannot listen on {}:{}: {}", o.host, o.port, why));
    }
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    getsockname(listen_fd, reinterpret_cast<sockaddr*>(&ss), &len);
    port = ss.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&ss)->sin6_port)
                                    : ntohs(reinterpret_cast<sockaddr_in*>(&ss)->sin_port);
    wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (wake_fd < 0) return IoError(fmt::format("--serve: eventfd: {}", std::strerror(errno)));
    return Status::Ok();
  }
};

Dashboard::Dashboard(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Dashboard::~Dashboard() {
  impl_->stopping = true;
  impl_->Wake();
  impl_->cv.notify_all();
  if (impl_->thread.joinable()) impl_->thread.join();
}

int Dashboard::port() const { return impl_->port; }

Result<std::unique_ptr<Dashboard>> Dashboard::Start(const DashboardOptions& options,
                                                    const MonitorOptions& mo, Vec2 eye_m) {
  if (const std::string e = options.Validate(); !e.empty()) return InvalidInput("--serve: " + e);
  auto impl = std::make_unique<Impl>();
  impl->o = options;
  nlohmann::ordered_json c;
  c["policy"] = PolicyName(mo.policy);
  c["roi"] = {{"ahead_m", mo.gaze.roi_ahead_m},
              {"side_m", mo.gaze.roi_side_m},
              {"half_fov_deg", mo.gaze.roi_half_fov_deg}};
  c["fv_half_deg"] = mo.gaze.fv_half_deg;
  c["pv_outer_deg"] = mo.glance_off_axis_deg;
  c["away_yaw_deg"] = mo.away_yaw_deg;
  c["away_pitch_deg"] = mo.away_pitch_deg;
  c["eye_m"] = {eye_m.x, eye_m.y};
  impl->config_json = c.dump();
  HEED_RETURN_IF_ERROR(impl->Bind());
  Impl* p = impl.get();
  p->thread = std::thread([p] { p->Loop(); });
  return std::unique_ptr<Dashboard>(new Dashboard(std::move(impl)));
}

bool Dashboard::WaitForClient(double timeout_s) {
  std::unique_lock<std::mutex> lock(impl_->mu);
  return impl_->cv.wait_for(lock, std::chrono::duration<double>(timeout_s),
                            [&] { return impl_->clients > 0; });
}

void Dashboard::Publish(const Monitor& m, const std::vector<MonitorEvent>& events) {
  const Clock::time_point now = Clock::now();
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lock(d.mu);
    if (events.empty() &&
        now - d.last_publish < std::chrono::duration<double>(d.o.publish_interval_s)) {
      return;
    }
  }
  // Built outside the lock: the replay thread is the only writer.
  const MonitorState& s = m.state();
  nlohmann::ordered_json j;
  j["t"] = s.stream_t;
  j["head_t"] = s.head_t;
  j["yaw_deg"] = s.yaw_deg;
  j["pitch_deg"] = s.pitch_deg;
  j["away"] = s.away;
  j["in_run"] = s.in_run;
  j["available"] = s.available;
  j["level"] = LevelName(s.level);
  j["step_t"] = s.step_t;
  auto& users = j["users"] = nlohmann::ordered_json::array();
  for (const RoadUserView& u : s.users) {
    users.push_back({{"id", u.track},
                     {"cls", ObjectClassName(u.cls)},
                     {"x", u.x_m},
                     {"y", u.y_m},
                     {"roi", u.in_roi},
                     {"relevant", u.relevant},
                     {"glanced", u.glanced},
                     {"unattended", u.unattended}});
  }
  std::vector<std::string> logged;
  for (const MonitorEvent& e : events) {
    logged.push_back(nlohmann::ordered_json{{"t", e.t},
                                            {"level", LevelName(e.level)},
                                            {"kind", KindName(e.kind)},
                                            {"detail", e.detail}}
                         .dump());
  }
  {
    std::lock_guard<std::mutex> lock(d.mu);
    d.last_publish = now;
    for (std::string& e : logged) {
      d.events.emplace_back(++d.event_seq, std::move(e));
      if (d.events.size() > d.o.max_events_kept) d.events.pop_front();
    }
    j["seq"] = ++d.state_seq;
    d.state_json = j.dump();
  }
  d.cv.notify_all();
  d.Wake();
}

}  // namespace heed::monitor
