#include "heed/monitor/dashboard.h"

#include <fmt/format.h>
#include <httplib.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "dashboard_page.h"

namespace heed::monitor {
namespace {
using Clock = std::chrono::steady_clock;
}  // namespace

std::string DashboardOptions::Validate() const {
  if (host.empty()) return "host must not be empty";
  if (port < 0 || port > 65535) return "port must be in [0, 65535]";
  if (!(publish_interval_s > 0.0)) return "publish_interval_s must be > 0";
  if (max_events_kept == 0) return "max_events_kept must be > 0";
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
  httplib::Server server;
  std::thread thread;
  int port = 0;

  std::mutex mu;
  std::condition_variable cv;
  uint64_t state_seq = 0;
  std::string state_json;
  uint64_t event_seq = 0;                              // seq of the latest event
  std::deque<std::pair<uint64_t, std::string>> events;  // (seq, json), the latest ones
  Clock::time_point last_publish{};
  int clients = 0;
  bool stopping = false;

  // The event-stream body of one page: config, the kept log, then state and new events.
  bool Stream(uint64_t* seen_state, uint64_t* seen_event, bool* started, httplib::DataSink& sink) {
    std::string out;
    {
      std::unique_lock<std::mutex> lock(mu);
      if (!*started) {
        *started = true;
        ++clients;
        cv.notify_all();
        out += "event: config\ndata: " + config_json + "\n\n";
      } else {
        cv.wait_for(lock, std::chrono::milliseconds(250), [&] {
          return stopping || state_seq != *seen_state || event_seq != *seen_event;
        });
      }
      if (stopping) {
        sink.done();
        return true;
      }
      for (const auto& [seq, json] : events) {
        if (seq > *seen_event) out += "event: log\ndata: " + json + "\n\n";
      }
      *seen_event = event_seq;
      if (state_seq != *seen_state && !state_json.empty()) {
        out += "event: state\ndata: " + state_json + "\n\n";
        *seen_state = state_seq;
      }
    }
    if (out.empty()) out = ": keep-alive\n\n";
    return sink.write(out.data(), out.size());
  }
};

Dashboard::Dashboard(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Dashboard::~Dashboard() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  impl_->server.stop();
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
  Impl* p = impl.get();
  p->server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(kDashboardPage, "text/html; charset=utf-8");
  });
  p->server.Get("/events", [p](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    auto seen_state = std::make_shared<uint64_t>(0);
    auto seen_event = std::make_shared<uint64_t>(0);
    auto started = std::make_shared<bool>(false);
    res.set_chunked_content_provider(
        "text/event-stream", [p, seen_state, seen_event, started](size_t, httplib::DataSink& sink) {
          return p->Stream(seen_state.get(), seen_event.get(), started.get(), sink);
        });
  });
  p->server.Get("/favicon.ico", [](const httplib::Request&, httplib::Response& res) {
    res.status = 204;
  });
  p->port = options.port == 0 ? p->server.bind_to_any_port(options.host)
                              : (p->server.bind_to_port(options.host, options.port)
                                     ? options.port
                                     : -1);
  if (p->port <= 0) {
    return IoError(fmt::format("--serve: cannot listen on {}:{}", options.host, options.port));
  }
  p->thread = std::thread([p] { p->server.listen_after_bind(); });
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
}

}  // namespace heed::monitor
