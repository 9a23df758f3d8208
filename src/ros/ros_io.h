// Internal to heed_ros: everything that touches roscpp, behind a plain interface. Compiled as
// C++17 (Debian's generated message headers use std::allocator<void>::rebind, gone in C++20),
// so this header uses nothing newer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace heed::ros_node::rosio {

// One message as received: its publisher's connection header fields and its bytes.
struct RawIn {
  size_t index = 0;  // which of the subscribed topics
  const std::string* type = nullptr;
  const std::string* definition = nullptr;
  const std::string* publisher = nullptr;
  const uint8_t* data = nullptr;
  size_t size = 0;
  double receipt_s = 0.0;  // roscpp's receipt time (ROS time)
};
using RawCallback = std::function<void(const RawIn&)>;

struct Diagnostics {
  uint8_t level = 0;  // diagnostic_msgs/DiagnosticStatus OK 0, WARN 1, ERROR 2
  std::string name, hardware_id, message;
  std::vector<std::pair<std::string, std::string>> values;
};

// ros::init without roscpp's SIGINT handler; `master_uri` "" = $ROS_MASTER_URI.
void Init(const std::string& master_uri, const std::string& node_name);
void Shutdown();
bool MasterUp();  // the master answers (does not wait)
std::string MasterUri();
std::string NodeName();
double Now();     // ROS time, seconds

class Node {
 public:
  Node();
  ~Node();
  // Subscribes to `topics` (any type: raw bytes) and advertises the outputs.
  void Register(const std::vector<std::string>& topics, uint32_t queue_size,
                const RawCallback& callback, const std::string& events_topic,
                const std::string& diagnostics_topic);
  void Unregister();
  // Calls the callbacks of the messages received, waiting up to `wait_s` for the first.
  void Spin(double wait_s);
  void PublishEvent(const std::string& json);
  void PublishDiagnostics(const Diagnostics& d);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace heed::ros_node::rosio
