// `heed monitor SOURCE --events F`: the live monitor (docs/method.md M11) replaying a drive folder.
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <thread>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/cli/limits.h"
#include "heed/io/output_dir.h"
#include "heed/monitor/dashboard.h"
#include "heed/monitor/replay.h"
#include "heed/pipeline/pipeline.h"
#include "heed/ros/monitor_node.h"

namespace heed::cli {
namespace {

struct MonitorArgs {
  std::string source;
  std::string events;
  std::string stats;
  std::string sites;
  std::string policy = "object-aware";
  std::string topics;  // topic map of a recording (M10)
  bool realtime = false;
  bool strict_glances = false;
  double speed = 1.0;
  bool quiet = false;
  std::string serve;         // [HOST:]PORT of the dashboard
  double serve_wait_s = 0.0;  // wait this long for a page before the replay starts
  bool ros = false;           // a live ROS 1 node instead of a replay
  std::string master;         // --master URI (default $ROS_MASTER_URI)
  double reorder_s = ros_node::MonitorNodeOptions{}.reorder_window_s;
  std::vector<std::string> allowed_hosts;  // --allowed-host: Host headers the dashboard accepts
  RecordingLimits limits;                  // --max-chunk-mib, --max-record-mib
};

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted = true; }

// `--ros`: the live node until SIGINT/SIGTERM, then the events and stats are written.
int RunLive(const MonitorArgs& a, const ingest::TopicMap& map,
            const monitor::MonitorOptions& options, const std::vector<Site>& sites,
            const monitor::EventSink& sink, const monitor::StateHook& hook,
            io::OutputStream& events) {
  ros_node::MonitorNodeOptions node;
  node.master_uri = a.master;
  node.reorder_window_s = a.reorder_s;
  g_interrupted = false;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const Vec2 eye = pipeline::LiveEyePoint(map);
  auto summary =
      ros_node::RunMonitorNode(node, map, options, sites, eye, sink, hook, g_interrupted, a.quiet);
  if (!summary) return ReportError(summary.status());
  if (const Status st = events.Commit(); !st.ok()) return ReportError(st);
  const double data_s = summary->messages > 0 ? summary->last_t - summary->first_t : 0.0;
  if (!a.stats.empty()) {
    nlohmann::ordered_json j;
    j["messages"] = summary->messages;
    j["events"] = summary->events;
    j["late"] = summary->late;
    j["undecodable"] = summary->undecodable;
    j["reconnects"] = summary->reconnects;
    j["data_s"] = data_s;
    j["wall_s"] = summary->wall_s;
    j["latency_ms"] = {{"p50", summary->latency.Quantile(0.5) * 1e3},
                       {"p99", summary->latency.Quantile(0.99) * 1e3}};
    j["transport_latency_ms"] = {{"p50", summary->latency_transport.Quantile(0.5) * 1e3},
                                 {"p99", summary->latency_transport.Quantile(0.99) * 1e3}};
    if (const Status st = io::WriteOutput(a.stats, j.dump(2) + "\n"); !st.ok()) {
      return ReportError(st);
    }
  }
  if (!a.quiet) {
    fmt::print(stderr,
               "heed monitor: {} messages ({} late, {} undecodable), {:.1f} s of data, {} "
               "events -> {}\n",
               summary->messages, summary->late, summary->undecodable, data_s, summary->events,
               a.events);
  }
  return 0;
}

int RunMonitor(const MonitorArgs& a) {
  if (a.events == "-" && a.stats == "-") {
    return ReportError(InvalidInput("--events - and --stats -: only one output can be stdout"));
  }
  {
    io::InputFiles inputs;
    if (pipeline::IsRecordingInput(a.source)) {
      inputs.Add(a.source, true);
    } else if (!a.source.empty()) {
      inputs.AddFiles(a.source, {"head.csv", "objects.csv", "ego.csv", "drive.yaml"});
    }
    inputs.Add(a.topics);
    inputs.Add(a.sites);
    for (const auto& [opt, path] : {std::pair{"--events", a.events}, {"--stats", a.stats}}) {
      if (const Status st = inputs.CheckOutput(path, opt); !st.ok()) return ReportError(st);
    }
  }
  monitor::MonitorOptions options;
  if (!monitor::ParsePolicy(a.policy, &options.policy)) {
    return ReportError(InvalidInput(
        fmt::format("--policy: '{}' is not object-aware or head-only", a.policy)));
  }
  options.excuse_relevant_only = a.strict_glances;
  if (a.ros && !a.source.empty()) {
    return ReportError(InvalidInput(
        fmt::format("--ros follows a live ROS master: no SOURCE ('{}') with it", a.source)));
  }
  if (a.ros && a.topics.empty()) {
    return ReportError(
        InvalidInput("--ros needs --topics FILE (the topic map, docs/method.md M10)"));
  }
  if (!a.ros && a.source.empty()) {
    return ReportError(InvalidInput("monitor: SOURCE is required (or --ros for a live node)"));
  }
  const bool is_recording = !a.ros && pipeline::IsRecordingInput(a.source);
  if (is_recording && a.topics.empty()) {
    return ReportError(InvalidInput(fmt::format(
        "{}: a recording needs --topics FILE (the topic map, docs/method.md M10)", a.source)));
  }
  // The sites, and the topic map of a recording or of the live node (pipeline).
  pipeline::InputOptions input_options;
  input_options.topics_path = a.topics;
  input_options.sites_path = a.sites;
  input_options.command = "monitor";
  input_options.require_topics = a.ros;
  input_options.mcap = a.limits.mcap;
  input_options.bag = a.limits.bag;
  const std::vector<std::string> sources = a.ros ? std::vector<std::string>{}
                                                 : std::vector<std::string>{a.source};
  auto study = pipeline::ReadStudyInputs(input_options, sources);
  if (!study) return ReportError(study.status());
  const std::vector<Site>& sites = study->sites;
  // A drive folder (streamed) or a recording (M10: .bag, .mcap, rosbag2 folder, read into
  // memory with the topic map), replayed in time order.
  std::optional<pipeline::ReplaySource> source;
  if (!a.ros) {
    auto s = pipeline::OpenReplaySource(a.source, *study);
    if (!s) return ReportError(s.status());
    source = std::move(*s);
  }
  // events.csv streamed to a temporary beside it and renamed into place at the end (nothing
  // half-written when the replay fails); "-", a FIFO or a device: streamed in place.
  auto events_out = io::OutputStream::Open(a.events);
  if (!events_out) return ReportError(events_out.status());
  io::OutputStream& events = **events_out;
  if (const Status st = events.Write(std::string(monitor::kEventsHeader) + "\n"); !st.ok()) {
    return ReportError(st);
  }
  monitor::ReplayOptions replay;
  replay.realtime = a.realtime;
  replay.speed = a.speed;
  std::unique_ptr<monitor::Dashboard> dashboard;
  if (!a.serve.empty()) {
    auto dopt = monitor::ParseServeAddress(a.serve);
    if (!dopt) return ReportError(dopt.status());
    dopt->allowed_hosts = a.allowed_hosts;
    const Vec2 eye = source ? source->eye_point_m : pipeline::LiveEyePoint(*study->topics);
    auto d = monitor::Dashboard::Start(*dopt, options, eye);
    if (!d) return ReportError(d.status());
    dashboard = std::move(*d);
    // The URL on stderr even with -q: a caller that asked for port 0 needs it.
    fmt::print(stderr, "heed monitor: dashboard at http://{}:{}/\n", dopt->host,
               dashboard->port());
    std::fflush(stderr);
    if (a.serve_wait_s > 0) dashboard->WaitForClient(a.serve_wait_s);
  }
  // Not when the events already go to stdout (--events -).
  const bool echo = !a.quiet && (a.realtime || a.ros) && a.events != "-";
  std::vector<monitor::MonitorEvent> for_dashboard;  // events of the current message
  auto sink = [&](const std::vector<monitor::MonitorEvent>& batch) -> Status {
    std::string text;
    for (const auto& e : batch) {
      text += monitor::FormatEvent(e);
      text += '\n';
    }
    if (echo) {
      fmt::print("{}", text);
      std::fflush(stdout);  // a live operator (or a pipe) sees each event at once
    }
    if (dashboard) for_dashboard = batch;
    HEED_RETURN_IF_ERROR(events.Write(text));
    // A stream (stdout, a FIFO): each event reaches its reader at once.
    return events.atomic() ? Status::Ok() : events.Flush();
  };
  monitor::StateHook hook;
  if (dashboard) {
    hook = [&](const monitor::Monitor& m) {
      dashboard->Publish(m, for_dashboard);
      for_dashboard.clear();
    };
  }
  if (a.ros) return RunLive(a, *study->topics, options, sites, sink, hook, events);
  auto summary = pipeline::Replay(*source, options, sites, replay, sink, hook);
  if (!summary) return ReportError(summary.status());
  if (const Status st = events.Commit(); !st.ok()) return ReportError(st);
  if (!a.stats.empty()) {
    nlohmann::ordered_json j;
    j["messages"] = summary->messages;
    j["events"] = summary->events;
    j["data_s"] = summary->messages > 0 ? summary->last_t - summary->first_t : 0.0;
    j["wall_s"] = summary->wall_s;
    j["latency_ms"] = {{"p50", summary->latency.Quantile(0.5) * 1e3},
                       {"p99", summary->latency.Quantile(0.99) * 1e3}};
    if (const Status st = io::WriteOutput(a.stats, j.dump(2) + "\n"); !st.ok()) {
      return ReportError(st);
    }
  }
  if (!a.quiet) {
    const double data_s = summary->messages > 0 ? summary->last_t - summary->first_t : 0.0;
    fmt::print(stderr,
               "heed monitor: {} messages, {:.1f} s of data in {:.3f} s ({:.0f}x real time), "
               "{} events -> {}\n",
               summary->messages, data_s, summary->wall_s,
               summary->wall_s > 0 ? data_s / summary->wall_s : 0.0, summary->events, a.events);
  }
  if (dashboard) {
    // The page keeps showing the final state until the process is interrupted.
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    fmt::print(stderr, "heed monitor: replay done; serving the dashboard until interrupted\n");
    std::fflush(stderr);
    while (!g_interrupted) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return 0;
}

}  // namespace

void RegisterMonitor(CLI::App& app, CommandContext& ctx) {
  auto args = std::make_shared<MonitorArgs>();
  CLI::App* sub = app.add_subcommand(
      "monitor",
      "Live monitor (docs/method.md M11): replays a drive folder or a recording in time order and "
      "writes the\n"
      "warnings (distraction, vats, unattended, unavailable; low/high escalation) to events.csv;\n"
      "with --ros, follows a live ROS 1 master instead (until SIGINT).");
  sub->add_option("SOURCE", args->source,
                  "Drive folder (head.csv, objects.csv, ego.csv), or a recording (.bag, .mcap,\n"
                  "rosbag2 folder) with --topics; none with --ros");
  sub->add_option("--topics", args->topics, "Topic map YAML of a recording (docs/method.md M10)");
  sub->add_option("--events", args->events, "Output events.csv (t,level,kind,detail; - : stdout)")
      ->required();
  sub->add_option("--stats", args->stats,
                  "Output JSON: messages, latency_ms {p50, p99} from receipt to decision (- : "
                  "stdout)");
  sub->add_option("--sites", args->sites, "Sites GeoJSON (map frame); default: everywhere");
  sub->add_option("--policy", args->policy,
                  "object-aware (M11) or head-only (openpilot-style: no road users)")
      ->capture_default_str();
  sub->add_flag("--strict-glances", args->strict_glances,
                "Not M11: a turned head is attention only at pedestrians, cyclists and moving\n"
                "vehicles at a site, not at parked cars");
  sub->add_flag("--realtime", args->realtime, "Pace the replay by the data's clock");
  sub->add_option("--speed", args->speed, "With --realtime: data seconds per wall second")
      ->capture_default_str();
  sub->add_option("--serve", args->serve,
                  "Live dashboard at [HOST:]PORT (default host 127.0.0.1; port 0: a free one,\n"
                  "printed on stderr); after the replay it stays up until interrupted");
  sub->add_option("--serve-wait-s", args->serve_wait_s,
                  "With --serve: wait up to this long for a page to connect before replaying")
      ->check(CLI::NonNegativeNumber);
  AddAllowedHostFlag(sub, &args->allowed_hosts);
  AddRecordingLimitFlags(sub, &args->limits);
  sub->add_flag("--ros", args->ros,
                "Live: a ROS 1 node subscribing to the --topics map's topics (any message type,\n"
                "decoded from the publisher's definition); events also on /heed/events\n"
                "(std_msgs/String, JSON), state at 1 Hz on /diagnostics; SIGINT writes and exits");
  sub->add_option("--master", args->master, "With --ros: the master URI (default $ROS_MASTER_URI)");
  sub->add_option("--reorder-s", args->reorder_s,
                  "With --ros: each message waits this long so that messages of different topics\n"
                  "enter in time order (0: at once)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("-q,--quiet", args->quiet, "No summary on stderr");
  ctx.runs.emplace_back(sub, [args]() { return RunMonitor(*args); });
}

}  // namespace heed::cli
