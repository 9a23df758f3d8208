// `heed monitor --ros`: the live monitor (docs/method.md M11) as a ROS 1 node. It subscribes to the
// topics of a topic map (M10) with a raw-bytes message type of any type (no generated code for
// the inputs), decodes each message with the definition from its publisher's connection header
// (heed/ingest/live_roles.h) and feeds the same engine a replay uses (heed/monitor/monitor.h).
// Each event goes out on /heed/events (std_msgs/String, the event as JSON) and the state at
// 1 Hz on /diagnostics (diagnostic_msgs/DiagnosticArray). The only part of heed that links
// roscpp; the core libraries stay ROS-free.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/monitor/monitor.h"
#include "heed/monitor/replay.h"
#include "heed/ingest/topic_map.h"

namespace heed::ros_node {

struct MonitorNodeOptions {
  std::string master_uri;                 // "" = $ROS_MASTER_URI
  std::string node_name = "heed_monitor";
  std::string events_topic = "/heed/events";
  std::string diagnostics_topic = "/diagnostics";
  double diagnostics_period_s = 1.0;
  double master_check_period_s = 1.0;     // how often the master is asked whether it is up
  uint32_t queue_size = 1000;             // per subscription
  // The `unavailable` timer runs on the wall clock when no message arrives: the stream time is
  // estimated as the latest input's time plus the wall time since it was received.
  double spin_period_s = 0.01;            // the loop's wait for callbacks (timer resolution)
  // Topics arrive on separate connections, so a message can overtake an older one of another
  // topic. Each message waits this long (wall time) and the waiting ones enter the engine in
  // time order (ties: ego pose, perception step, head sample, as in a replay); one still older
  // than the stream time after that is `late` and dropped. 0: each message enters at once.
  double reorder_window_s = 0.02;
  std::string Validate() const;
};

struct MonitorNodeSummary {
  size_t messages = 0;        // inputs fed to the engine (head samples, steps, ego poses)
  size_t events = 0;
  size_t late = 0;            // messages older than the stream time (arrived out of order): not fed
  size_t undecodable = 0;     // messages whose type or bytes could not be read: not fed
  size_t reconnects = 0;      // re-registrations after the master came back
  double first_t = kNaN, last_t = kNaN;
  double wall_s = 0.0;
  monitor::LatencyHistogram latency;            // callback entry -> decision
  monitor::LatencyHistogram latency_transport;  // roscpp's receipt time -> decision
};

// Runs the node until `stop` becomes true (the CLI's SIGINT/SIGTERM handler sets it; roscpp's
// own SIGINT handler is not installed). Waits for the master (reporting on stderr) if it is not
// up yet. `sink` gets each batch of events, `hook` the engine after each input (for the
// dashboard); either may be empty. Errors: bad options, a topic map the node cannot follow.
Result<MonitorNodeSummary> RunMonitorNode(const MonitorNodeOptions& options,
                                          const ingest::TopicMap& map,
                                          const monitor::MonitorOptions& monitor_options,
                                          const std::vector<Site>& sites, Vec2 eye_m,
                                          const monitor::EventSink& sink,
                                          const monitor::StateHook& hook,
                                          const std::atomic<bool>& stop, bool quiet);

// An event as the JSON text published on /heed/events:
// {"t": 12.5, "level": "low", "kind": "warning", "detail": "..."}.
std::string EventJson(const monitor::MonitorEvent& e);

}  // namespace heed::ros_node
