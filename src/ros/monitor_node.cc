#include "heed/ros/monitor_node.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "heed/ingest/live_roles.h"
#include "src/ros/ros_io.h"

namespace heed::ros_node {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

class Node {
 public:
  Node(const MonitorNodeOptions& o, ingest::LiveRoles roles,
       const monitor::MonitorOptions& mo, const std::vector<Site>& sites, Vec2 eye_m,
       const monitor::EventSink& sink, const monitor::StateHook& hook, bool quiet)
      : o_(o), roles_(std::move(roles)), engine_(mo, sites, eye_m), sink_(sink), hook_(hook),
        quiet_(quiet) {}

  Result<MonitorNodeSummary> Run(const std::atomic<bool>& stop);

 private:
  void Register();
  void OnMessage(const rosio::RawIn& in);
  // A decoded message waiting in the reorder window.
  struct Pending {
    ingest::LiveInput in;
    int order = 0;  // at equal times: ego pose, perception step, head sample (as a replay)
    uint64_t seq = 0;
    Clock::time_point entry;
    double receipt_s = 0.0;
    bool Before(const Pending& o) const {
      if (in.t != o.in.t) return in.t < o.in.t;
      if (order != o.order) return order < o.order;
      return seq < o.seq;
    }
  };
  // Delivers the pending messages whose window has passed (all of them when `all`), earliest
  // time first; returns the wall time of the next release (or max()).
  Clock::time_point Release(Clock::time_point now, bool all);
  Status Deliver(const Pending& p);
  void Publish(const std::vector<monitor::MonitorEvent>& events);
  void IdleAdvance();
  void PublishDiagnostics();
  void Note(const std::string& line) const {
    if (!quiet_) {
      fmt::print(stderr, "heed monitor: {}\n", line);
      std::fflush(stderr);
    }
  }

  const MonitorNodeOptions& o_;
  ingest::LiveRoles roles_;
  monitor::Monitor engine_;
  const monitor::EventSink& sink_;
  const monitor::StateHook& hook_;
  bool quiet_ = false;

  std::unique_ptr<rosio::Node> ros_;
  std::vector<std::string> topics_;
  bool master_up_ = false;

  ingest::LiveInput input_;
  std::vector<Pending> pending_;
  uint64_t seq_ = 0;
  bool have_input_ = false;
  double last_input_t_ = kNaN;
  Clock::time_point last_input_wall_;
  std::string warning_;  // the current warning's text ("" = none)
  std::set<std::string> reported_;  // problems already reported (one line each, 100 at most)
  Status fatal_;
  MonitorNodeSummary summary_;
};

void Node::Register() {
  ros_->Register(topics_, o_.queue_size, [this](const rosio::RawIn& in) { OnMessage(in); },
                 o_.events_topic, o_.diagnostics_topic);
}

void Node::OnMessage(const rosio::RawIn& in) {
  const Clock::time_point entry = Clock::now();
  if (!fatal_.ok()) return;
  const Status st = roles_.Decode(in.index, *in.type, *in.definition, {in.data, in.size},
                                  rosio::Now(), &input_);
  if (!st.ok()) {
    ++summary_.undecodable;
    // One line per distinct problem (a publisher of a wrong type would repeat it every message).
    if (reported_.size() < 100 && reported_.insert(st.message().substr(0, 200)).second) {
      Note(fmt::format("{} (from {}); such messages are skipped", st.message(), *in.publisher));
    }
    return;
  }
  using Type = ingest::LiveInput::Type;
  if (input_.type == Type::kNone) return;
  Pending p;
  p.order = input_.type == Type::kEgo ? 0 : input_.type == Type::kStep ? 1 : 2;
  p.seq = seq_++;
  p.entry = entry;
  p.receipt_s = in.receipt_s;
  p.in = std::move(input_);
  if (o_.reorder_window_s <= 0) {
    if (const Status d = Deliver(p); !d.ok()) fatal_ = d;
    input_ = std::move(p.in);  // keeps its buffers for the next message
    return;
  }
  pending_.push_back(std::move(p));
}

void Node::Publish(const std::vector<monitor::MonitorEvent>& events) {
  for (const auto& e : events) {
    if (e.kind == monitor::Kind::kWarning) warning_ = e.detail;
    if (e.kind == monitor::Kind::kReset) warning_.clear();
    ros_->PublishEvent(EventJson(e));
  }
  summary_.events += events.size();
}

Clock::time_point Node::Release(Clock::time_point now, bool all) {
  const auto window = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o_.reorder_window_s));
  while (!pending_.empty() && fatal_.ok()) {
    // The oldest arrival sets the pace: once it is due, everything earlier in time goes first.
    Clock::time_point oldest = pending_[0].entry;
    size_t first = 0;
    for (size_t i = 1; i < pending_.size(); ++i) {
      oldest = std::min(oldest, pending_[i].entry);
      if (pending_[i].Before(pending_[first])) first = i;
    }
    if (!all && now - oldest < window) return oldest + window;
    const Pending p = std::move(pending_[first]);
    pending_.erase(pending_.begin() + static_cast<std::ptrdiff_t>(first));
    if (const Status d = Deliver(p); !d.ok()) fatal_ = d;
  }
  return Clock::time_point::max();
}

Status Node::Deliver(const Pending& p) {
  const ingest::LiveInput& in = p.in;
  using Type = ingest::LiveInput::Type;
  // Topics arrive on separate connections: a message older than the stream time (one that lost
  // a race with another topic's newer message) cannot enter a causal engine.
  if (in.t < engine_.state().stream_t) {
    ++summary_.late;
    return Status::Ok();
  }
  Status st;
  switch (in.type) {
    case Type::kHead:
      st = engine_.OnHead(in.head);
      break;
    case Type::kEgo:
      st = engine_.OnEgo(in.ego);
      break;
    case Type::kStep:
      st = engine_.OnPerception(in.t, in.step);
      break;
    case Type::kNone:
      return Status::Ok();
  }
  if (!st.ok()) {  // e.g. a non-finite time: skipped like an undecodable message
    ++summary_.undecodable;
    if (reported_.size() < 100 && reported_.insert(st.message()).second) {
      Note(st.message() + "; skipped");
    }
    return Status::Ok();
  }
  std::vector<monitor::MonitorEvent> events = engine_.TakeEvents();
  const Clock::time_point decided = Clock::now();
  summary_.latency.Add(Seconds(decided - p.entry));
  summary_.latency_transport.Add(std::max(0.0, rosio::Now() - p.receipt_s));
  ++summary_.messages;
  if (std::isnan(summary_.first_t)) summary_.first_t = in.t;
  summary_.last_t = in.t;
  have_input_ = true;
  last_input_t_ = in.t;
  last_input_wall_ = decided;
  Publish(events);
  if (!events.empty() && sink_) HEED_RETURN_IF_ERROR(sink_(events));
  if (hook_) hook_(engine_);
  return Status::Ok();
}

// The unavailable timer on the wall clock: with no message at all the stream time would stand
// still, so once the estimated stream time (the latest input's time plus the wall time since)
// passes the timer, the engine is advanced just past it -- no further, so that messages that
// resume later with their own stamps are not made late.
void Node::IdleAdvance() {
  const monitor::MonitorState& s = engine_.state();
  if (!have_input_ || !pending_.empty() || !s.available || !std::isfinite(s.head_t)) return;
  const double due = s.head_t + engine_.options().unavailable_after_s;
  const double estimate = last_input_t_ + Seconds(Clock::now() - last_input_wall_);
  if (!(estimate > due)) return;
  const double t = std::max(std::nextafter(due, std::numeric_limits<double>::infinity()),
                            s.stream_t);
  if (!engine_.AdvanceTo(t).ok()) return;
  std::vector<monitor::MonitorEvent> events = engine_.TakeEvents();
  Publish(events);
  if (!events.empty() && sink_) {
    if (const Status st = sink_(events); !st.ok()) fatal_ = st;
  }
  if (hook_) hook_(engine_);
}

void Node::PublishDiagnostics() {
  const monitor::MonitorState& s = engine_.state();
  rosio::Diagnostics d;
  d.name = "heed_monitor: driver attention";
  d.hardware_id = o_.node_name;
  enum : uint8_t { kOk = 0, kWarn = 1, kError = 2 };  // diagnostic_msgs/DiagnosticStatus
  if (s.level == monitor::Level::kHigh) {
    d.level = kError;
    d.message = warning_.empty() ? "high warning" : warning_;
  } else if (s.level == monitor::Level::kLow) {
    d.level = kWarn;
    d.message = warning_.empty() ? "low warning" : warning_;
  } else if (!s.available) {
    d.level = kWarn;
    d.message = "monitoring unavailable: no head pose";
  } else {
    d.level = kOk;
    d.message = "attentive";
  }
  auto kv = [&](const char* key, std::string value) { d.values.emplace_back(key, std::move(value)); };
  kv("warning", monitor::LevelName(s.level));
  kv("available", s.available ? "true" : "false");
  kv("stream_t", fmt::format("{:.6f}", s.stream_t));
  kv("head_yaw_deg", fmt::format("{:.1f}", s.yaw_deg));
  kv("head_pitch_deg", fmt::format("{:.1f}", s.pitch_deg));
  kv("messages", fmt::format("{}", summary_.messages));
  kv("events", fmt::format("{}", summary_.events));
  kv("late", fmt::format("{}", summary_.late));
  kv("undecodable", fmt::format("{}", summary_.undecodable));
  kv("reconnects", fmt::format("{}", summary_.reconnects));
  ros_->PublishDiagnostics(d);
}

Result<MonitorNodeSummary> Node::Run(const std::atomic<bool>& stop) {
  const Clock::time_point wall0 = Clock::now();
  bool said = false;
  while (!stop && !rosio::MasterUp()) {
    if (!said) Note(fmt::format("waiting for the ROS master at {}", rosio::MasterUri()));
    said = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (stop) return summary_;
  master_up_ = true;
  ros_ = std::make_unique<rosio::Node>();
  for (const auto& t : roles_.topics()) topics_.push_back(t.topic);
  Register();
  std::string list;
  for (const auto& t : roles_.topics()) {
    list += fmt::format("{}{} ({})", list.empty() ? "" : ", ", t.topic, LiveRoleName(t.role));
  }
  Note(fmt::format("node {} at master {}: subscribed to {}; events on {}, state on {}",
                   rosio::NodeName(), rosio::MasterUri(), list, o_.events_topic,
                   o_.diagnostics_topic));
  Clock::time_point next_diag = Clock::now();
  Clock::time_point next_check = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                    std::chrono::duration<double>(
                                                        o_.master_check_period_s));
  Clock::time_point next_release = Clock::time_point::max();
  while (!stop && fatal_.ok()) {
    const double wait_s = std::clamp(Seconds(next_release - Clock::now()), 0.0, o_.spin_period_s);
    ros_->Spin(wait_s);
    next_release = Release(Clock::now(), false);
    IdleAdvance();
    const Clock::time_point now = Clock::now();
    if (now >= next_check) {
      next_check = now + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(o_.master_check_period_s));
      const bool up = rosio::MasterUp();
      if (!up && master_up_) {
        Note("lost the ROS master; connections to running publishers stay, waiting for it");
      } else if (up && !master_up_) {
        // A restarted master knows nothing of this node: subscribe and advertise again.
        ros_->Unregister();
        Register();
        ++summary_.reconnects;
        Note("the ROS master is back: registered again");
      }
      master_up_ = up;
    }
    if (now >= next_diag) {
      next_diag = now + std::chrono::duration_cast<Clock::duration>(
                            std::chrono::duration<double>(o_.diagnostics_period_s));
      PublishDiagnostics();
    }
  }
  // Messages already queued are decided before leaving (SIGINT flushes).
  if (fatal_.ok()) ros_->Spin(0.0);
  Release(Clock::now(), true);
  ros_.reset();
  summary_.wall_s = Seconds(Clock::now() - wall0);
  if (!fatal_.ok()) return fatal_;
  return summary_;
}

}  // namespace

std::string MonitorNodeOptions::Validate() const {
  if (node_name.empty()) return "node_name must not be empty";
  if (events_topic.empty() || diagnostics_topic.empty()) return "topics must not be empty";
  if (!(reorder_window_s >= 0) || !std::isfinite(reorder_window_s)) {
    return "reorder_window_s must be >= 0";
  }
  if (!(diagnostics_period_s > 0) || !(master_check_period_s > 0) || !(spin_period_s > 0)) {
    return "periods must be > 0";
  }
  if (queue_size == 0) return "queue_size must be > 0";
  return {};
}

std::string EventJson(const monitor::MonitorEvent& e) {
  nlohmann::ordered_json j;
  j["t"] = e.t;
  j["level"] = monitor::LevelName(e.level);
  j["kind"] = monitor::KindName(e.kind);
  j["detail"] = e.detail;
  return j.dump();
}

Result<MonitorNodeSummary> RunMonitorNode(const MonitorNodeOptions& options,
                                          const ingest::TopicMap& map,
                                          const monitor::MonitorOptions& monitor_options,
                                          const std::vector<Site>& sites, Vec2 eye_m,
                                          const monitor::EventSink& sink,
                                          const monitor::StateHook& hook,
                                          const std::atomic<bool>& stop, bool quiet) {
  if (const std::string e = options.Validate(); !e.empty()) return InvalidInput("--ros: " + e);
  if (const std::string e = monitor_options.Validate(); !e.empty()) {
    return InvalidInput("monitor options: " + e);
  }
  auto roles = ingest::LiveRoles::Create(map);
  if (!roles) return roles.status();
  rosio::Init(options.master_uri, options.node_name);
  Node node(options, std::move(*roles), monitor_options, sites, eye_m, sink, hook, quiet);
  auto summary = node.Run(stop);
  rosio::Shutdown();
  return summary;
}

}  // namespace heed::ros_node
