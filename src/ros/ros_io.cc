#include "src/ros/ros_io.h"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <std_msgs/String.h>

#include <cstring>

namespace heed::ros_node::rosio {
namespace detail {
// A message of any type kept as its serialized bytes (what topic_tools::ShapeShifter does): the
// subscription announces type and MD5 "*", so any publisher connects, and the bytes are decoded
// with the definition the publisher sent in its connection header.
struct RawBytes {
  std::vector<uint8_t> data;
};
}  // namespace detail
}  // namespace heed::ros_node::rosio

namespace ros {
namespace message_traits {
using heed::ros_node::rosio::detail::RawBytes;
template <>
struct MD5Sum<RawBytes> {
  static const char* value() { return "*"; }
  static const char* value(const RawBytes&) { return "*"; }
};
template <>
struct DataType<RawBytes> {
  static const char* value() { return "*"; }
  static const char* value(const RawBytes&) { return "*"; }
};
template <>
struct Definition<RawBytes> {
  static const char* value() { return ""; }
  static const char* value(const RawBytes&) { return ""; }
};
}  // namespace message_traits

namespace serialization {
using heed::ros_node::rosio::detail::RawBytes;
template <>
struct Serializer<RawBytes> {
  template <typename Stream>
  static void read(Stream& stream, RawBytes& m) {
    m.data.assign(stream.getData(), stream.getData() + stream.getLength());
  }
  template <typename Stream>
  static void write(Stream& stream, const RawBytes& m) {
    if (!m.data.empty()) std::memcpy(stream.advance(m.data.size()), m.data.data(), m.data.size());
  }
  static uint32_t serializedLength(const RawBytes& m) {
    return static_cast<uint32_t>(m.data.size());
  }
};
}  // namespace serialization
}  // namespace ros

namespace heed::ros_node::rosio {

using detail::RawBytes;

void Init(const std::string& master_uri, const std::string& node_name) {
  ros::M_string remappings;
  if (!master_uri.empty()) remappings["__master"] = master_uri;
  // SIGINT is the CLI's (it writes the events); roscpp's handler would end the node itself.
  ros::init(remappings, node_name, ros::init_options::NoSigintHandler);
  // Calls to the master give up after this long instead of retrying until it is back.
  ros::master::setRetryTimeout(ros::WallDuration(2.0));
}

void Shutdown() { ros::shutdown(); }
bool MasterUp() { return ros::master::check(); }
std::string MasterUri() { return ros::master::getURI(); }
std::string NodeName() { return ros::this_node::getName(); }
double Now() { return ros::Time::now().toSec(); }

struct Node::Impl {
  ros::NodeHandle nh;
  std::vector<ros::Subscriber> subs;
  ros::Publisher events, diagnostics;
};

Node::Node() : impl_(new Impl()) {}
Node::~Node() { Unregister(); }

void Node::Register(const std::vector<std::string>& topics, uint32_t queue_size,
                    const RawCallback& callback, const std::string& events_topic,
                    const std::string& diagnostics_topic) {
  Unregister();
  for (size_t i = 0; i < topics.size(); ++i) {
    ros::SubscribeOptions ops;
    ops.template initByFullCallbackType<const ros::MessageEvent<RawBytes const>&>(
        topics[i], queue_size, [callback, i](const ros::MessageEvent<RawBytes const>& ev) {
          const auto& header = ev.getConnectionHeader();
          static const std::string empty;
          auto field = [&](const char* key) -> const std::string& {
            const auto it = header.find(key);
            return it == header.end() ? empty : it->second;
          };
          RawIn in;
          in.index = i;
          in.type = &field("type");
          in.definition = &field("message_definition");
          in.publisher = &field("callerid");
          in.data = ev.getMessage()->data.data();
          in.size = ev.getMessage()->data.size();
          in.receipt_s = ev.getReceiptTime().toSec();
          callback(in);
        });
    ops.transport_hints = ros::TransportHints().tcpNoDelay();
    impl_->subs.push_back(impl_->nh.subscribe(ops));
  }
  impl_->events = impl_->nh.advertise<std_msgs::String>(events_topic, 100);
  impl_->diagnostics = impl_->nh.advertise<diagnostic_msgs::DiagnosticArray>(diagnostics_topic, 10);
}

void Node::Unregister() {
  for (auto& s : impl_->subs) s.shutdown();
  impl_->subs.clear();
  impl_->events.shutdown();
  impl_->diagnostics.shutdown();
}

void Node::Spin(double wait_s) {
  ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(wait_s));
}

void Node::PublishEvent(const std::string& json) {
  std_msgs::String msg;
  msg.data = json;
  impl_->events.publish(msg);
}

void Node::PublishDiagnostics(const Diagnostics& d) {
  diagnostic_msgs::DiagnosticStatus s;
  s.level = d.level;
  s.name = d.name;
  s.hardware_id = d.hardware_id;
  s.message = d.message;
  for (const auto& kv : d.values) {
    diagnostic_msgs::KeyValue v;
    v.key = kv.first;
    v.value = kv.second;
    s.values.push_back(v);
  }
  diagnostic_msgs::DiagnosticArray a;
  a.header.stamp = ros::Time::now();
  a.status.push_back(s);
  impl_->diagnostics.publish(a);
}

}  // namespace heed::ros_node::rosio
