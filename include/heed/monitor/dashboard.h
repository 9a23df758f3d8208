// The live monitor's dashboard: one self-contained page (nothing from a CDN) served over HTTP
// with Server-Sent Events -- head yaw/pitch trace, top-down view with the ROI, the FV/PV wedge
// and the road users, the warning level and the event log. Loopback by default.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "heed/core/status.h"
#include "heed/monitor/monitor.h"

namespace heed::monitor {

// The server is one thread polling every socket (no thread per client): a client that sends
// nothing, or reads nothing, holds no thread, and stopping takes one wake-up.
struct DashboardOptions {
  std::string host = "127.0.0.1";
  int port = 0;                      // 0: a free port, see Dashboard::port()
  double publish_interval_s = 0.04;  // state snapshots at most this often (25 Hz)
  size_t max_events_kept = 500;      // the event log a new page starts with
  // Limits against hostile or stuck clients. Over them a client gets "503 Service
  // Unavailable" (and the connection is closed).
  size_t max_connections = 1024;  // open connections, streams included
  size_t max_streams = 32;        // open /events streams
  double request_timeout_s = 5.0;  // a request line and headers must arrive within this
  double write_timeout_s = 10.0;   // a client that takes no byte for this long is dropped
  size_t max_stream_backlog_bytes = size_t{4} << 20;  // unsent bytes of a stream, then dropped
  // Host headers accepted besides IP literals, `host` itself and, on a loopback address,
  // "localhost": any other name is refused with "421 Misdirected Request" (a DNS-rebinding
  // page in a browser reaches the dashboard under its own name).
  std::vector<std::string> allowed_hosts;
  std::string Validate() const;
};

// Parses "HOST:PORT" or "PORT" (host 127.0.0.1); PORT 0 picks a free port.
Result<DashboardOptions> ParseServeAddress(const std::string& address);

class Dashboard {
 public:
  // Binds and starts serving on a thread of its own.
  static Result<std::unique_ptr<Dashboard>> Start(const DashboardOptions& options,
                                                  const MonitorOptions& monitor_options,
                                                  Vec2 eye_m);
  ~Dashboard();  // stops the server
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  int port() const;
  // Thread-safe. A snapshot of the engine (at most every publish_interval_s of wall time, and
  // always when `events` is not empty); `events` go to the log.
  void Publish(const Monitor& m, const std::vector<MonitorEvent>& events);
  // Blocks until a page has connected to the event stream, or `timeout_s` passed; true when one
  // did.
  bool WaitForClient(double timeout_s);

 private:
  struct Impl;
  explicit Dashboard(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::monitor
