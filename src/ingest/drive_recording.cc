#include "heed/ingest/drive_recording.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "heed/recording/bag_writer.h"
#include "heed/recording/mcap_writer.h"
#include "heed/recording/ros_encoder.h"

namespace heed::ingest {

using recording::BagConnection;
using recording::BagWriter;
using recording::BagWriterOptions;
using recording::McapWriter;
namespace {

// Sink for either container.
class Out {
 public:
  virtual ~Out() = default;
  virtual Result<uint32_t> Topic(const std::string& topic, const std::string& type,
                                 const std::string& md5, const std::string& def) = 0;
  virtual Status Write(uint32_t id, double t, std::span<const uint8_t> data) = 0;
  virtual Result<uint64_t> Close() = 0;
  static int64_t Ns(double t) {
    const double sec = std::floor(t);
    return static_cast<int64_t>(sec) * 1000000000 +
           static_cast<int64_t>(std::min(999999999.0, std::nearbyint((t - sec) * 1e9)));
  }
};

class BagOut : public Out {
 public:
  explicit BagOut(std::unique_ptr<BagWriter> w) : w_(std::move(w)) {}
  Result<uint32_t> Topic(const std::string& topic, const std::string& type,
                         const std::string& md5, const std::string& def) override {
    BagConnection c;
    c.topic = topic;
    c.type = type;
    c.md5sum = md5;
    c.message_definition = def;
    c.callerid = "/heed_simulate";
    return w_->AddConnection(c);
  }
  Status Write(uint32_t id, double t, std::span<const uint8_t> data) override {
    return w_->Write(id, Ns(t), data);
  }
  Result<uint64_t> Close() override {
    auto s = w_->Close();
    if (!s) return s.status();
    return s->bytes;
  }

 private:
  std::unique_ptr<BagWriter> w_;
};

class McapOut : public Out {
 public:
  explicit McapOut(std::unique_ptr<McapWriter> w) : w_(std::move(w)) {}
  Result<uint32_t> Topic(const std::string& topic, const std::string& type, const std::string&,
                         const std::string& def) override {
    const size_t slash = type.find('/');
    auto schema = w_->AddSchema(type.substr(0, slash) + "/msg" + type.substr(slash), def);
    if (!schema) return schema.status();
    auto ch = w_->AddChannel(topic, *schema);
    if (!ch) return ch.status();
    return static_cast<uint32_t>(*ch);
  }
  Status Write(uint32_t id, double t, std::span<const uint8_t> data) override {
    return w_->Write(static_cast<uint16_t>(id), Ns(t), data);
  }
  Result<uint64_t> Close() override {
    auto s = w_->Close();
    if (!s) return s.status();
    return s->bytes;
  }

 private:
  std::unique_ptr<McapWriter> w_;
};

}  // namespace

std::string DriveRecordingOptions::Validate() const {
  if (!(min_confidence >= 0.0 && min_confidence <= 1.0)) return "min_confidence must be in [0, 1]";
  if (topics.head.empty() || topics.ego.empty() || topics.objects.empty()) {
    return "topic names must not be empty";
  }
  return {};
}

Result<DriveRecordingSummary> WriteDriveRecording(const Drive& drive, const std::string& path,
                                                  const DriveRecordingOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) return InvalidInput(e);
  const bool ros2 = options.format == RecordingFormat::kMcap;
  std::unique_ptr<Out> out;
  if (ros2) {
    auto w = McapWriter::Create(path);
    if (!w) return w.status();
    out = std::make_unique<McapOut>(std::move(*w));
  } else {
    BagWriterOptions bo;
    bo.compression = "lz4";
    auto w = BagWriter::Create(path, bo);
    if (!w) return w.status();
    out = std::make_unique<BagOut>(std::move(*w));
  }
  auto head_id = out->Topic(options.topics.head, "geometry_msgs/PoseStamped",
                            "d3812c3cbc69362b77dc0b19b345f8f5", recording::internal::PoseStampedDef(ros2));
  if (!head_id) return head_id.status();
  auto ego_id = out->Topic(options.topics.ego, "nav_msgs/Odometry",
                           "cd5e73d190d741a2f92e81eda573aca7", recording::internal::OdometryDef(ros2));
  if (!ego_id) return ego_id.status();
  auto obj_id =
      // The real ROS MD5 (genpy's, of the definition below): `rosbag play` refuses "*".
      out->Topic(options.topics.objects, "heed_msgs/TrackedObjectArray",
                 "accbc47e2fca595a476b38e83ff57b22", recording::internal::TrackedObjectArrayDef(ros2));
  if (!obj_id) return obj_id.status();
  DriveRecordingSummary sum;
  recording::internal::Encoder enc(ros2);
  // The three streams merged in time order (ties: ego, head, objects).
  size_t ih = 0, ie = 0, io = 0;
  const auto& head = drive.head;
  const auto& ego = drive.ego;
  const auto& obj = drive.objects;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  uint32_t seq = 0;
  while (ih < head.size() || ie < ego.size() || io < obj.size()) {
    const double th = ih < head.size() ? head[ih].t : kInf;
    const double te = ie < ego.size() ? ego[ie].t : kInf;
    const double to = io < obj.size() ? obj[io].t : kInf;
    enc.Reset();
    if (te <= th && te <= to) {
      const EgoPose& e = ego[ie++];
      enc.Header(e.t, seq++, "map");
      enc.Str("base_link");
      enc.Pose(e.x_m, e.y_m, 0.0, 0.0, std::sin(e.heading_rad / 2), std::cos(e.heading_rad / 2));
      for (int i = 0; i < 36; ++i) enc.Put<double>(0.0);
      const double v = e.speed_mps;
      for (double x : {v, 0.0, 0.0, 0.0, 0.0, 0.0}) enc.Put<double>(x);
      for (int i = 0; i < 36; ++i) enc.Put<double>(0.0);
      HEED_RETURN_IF_ERROR(out->Write(*ego_id, e.t, enc.bytes()));
    } else if (th <= to) {
      const HeadSample& h = head[ih++];
      enc.Header(h.t, seq++, "base_link");
      constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
      if (std::isfinite(h.yaw_deg) && h.confidence >= options.min_confidence) {
        // Z-Y-X with pitch up positive (head.csv) = REP 103 pitch down positive negated.
        const double d = M_PI / 180.0;
        const double yaw = h.yaw_deg * d;
        const double pitch = std::isfinite(h.pitch_deg) ? -h.pitch_deg * d : 0.0;
        const double roll = std::isfinite(h.roll_deg) ? h.roll_deg * d : 0.0;
        const double cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
        const double cp = std::cos(pitch / 2), sp = std::sin(pitch / 2);
        const double cr = std::cos(roll / 2), sr = std::sin(roll / 2);
        enc.Pose(0.0, 0.0, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                 cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy);
      } else {
        enc.Pose(0.0, 0.0, kNan, kNan, kNan, kNan);
      }
      HEED_RETURN_IF_ERROR(out->Write(*head_id, h.t, enc.bytes()));
    } else {
      const double t = obj[io].t;
      size_t end = io;
      while (end < obj.size() && obj[end].t == t) ++end;
      enc.Header(t, seq++, "base_link");
      enc.Put<uint32_t>(static_cast<uint32_t>(end - io));
      for (; io < end; ++io) {
        const Detection& d = obj[io];
        enc.Put<int64_t>(d.id);
        enc.Str(ObjectClassName(d.cls));
        for (double v : {d.x_m, d.y_m, d.width_m, d.length_m}) enc.Put<double>(v);
      }
      HEED_RETURN_IF_ERROR(out->Write(*obj_id, t, enc.bytes()));
    }
    ++sum.messages;
  }
  auto bytes = out->Close();
  if (!bytes) return bytes.status();
  sum.bytes = *bytes;
  return sum;
}

std::string DriveRecordingTopicMap(const DriveRecordingTopics& t) {
  return fmt::format(
      "# Topic map of the recordings `heed simulate --format bag|mcap` writes (docs/method.md "
      "M10).\n"
      "head:\n  pose: {}\n"
      "ego:\n  pose: {}\n"
      "objects:\n  topic: {}\n  array: objects\n"
      "  fields: {{id: id, class: label, x: x, y: y, width: width, length: length}}\n"
      "  frame: vehicle\n  tracked: true\n",
      t.head, t.ego, t.objects);
}

}  // namespace heed::ingest
