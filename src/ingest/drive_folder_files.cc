// DriveFolderFiles (to_drive.h): a recording's drive as drive-folder files (M2), every number
// the shortest text that reads back to the same double.
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "heed/ingest/to_drive.h"

namespace heed::ingest {

namespace {

// Shortest round-trip text of a double; "" for a non-finite one (an empty, optional cell).
std::string Num(double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); }

}  // namespace

std::vector<std::pair<std::string, std::string>> DriveFolderFiles(const RecordingDrive& d) {
  std::vector<std::pair<std::string, std::string>> files;
  if (d.has_head) {
    std::string s = "t,yaw_deg,pitch_deg,roll_deg,confidence\n";
    s.reserve(s.size() + d.drive.head.size() * 64);
    for (const HeadSample& h : d.drive.head) {
      s += fmt::format("{},{},{},{},{}\n", h.t, Num(h.yaw_deg), Num(h.pitch_deg), Num(h.roll_deg),
                       h.confidence);
    }
    files.emplace_back("head.csv", std::move(s));
  }
  if (d.has_objects) {
    std::string s = "t,id,class,x_m,y_m,width_m,length_m\n";
    s.reserve(s.size() + d.drive.objects.size() * 64);
    for (const Detection& o : d.drive.objects) {
      s += fmt::format("{},{},{},{},{},{},{}\n", o.t, o.id, ObjectClassName(o.cls), o.x_m, o.y_m,
                       Num(o.width_m), Num(o.length_m));
    }
    files.emplace_back("objects.csv", std::move(s));
  }
  if (d.has_ego) {
    std::string s = "t,x_m,y_m,heading_rad,speed_mps\n";
    s.reserve(s.size() + d.drive.ego.size() * 64);
    for (const EgoPose& e : d.drive.ego) {
      s += fmt::format("{},{},{},{},{}\n", e.t, e.x_m, e.y_m, e.heading_rad, Num(e.speed_mps));
    }
    files.emplace_back("ego.csv", std::move(s));
  }
  const DriveMeta& m = d.drive.meta;
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << m.drive << YAML::Key << "driver"
    << YAML::Value << m.driver << YAML::Key << "eye_point_m" << YAML::Value << YAML::Flow
    << YAML::BeginSeq << fmt::format("{}", m.eye_point_m.x) << fmt::format("{}", m.eye_point_m.y)
    << YAML::EndSeq;
  if (!m.laps.empty()) {
    y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
    for (const auto& l : m.laps) {
      y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
        << "start" << YAML::Value << fmt::format("{}", l.start) << YAML::Key << "end" << YAML::Value
        << fmt::format("{}", l.end) << YAML::EndMap;
    }
    y << YAML::EndSeq;
  }
  y << YAML::EndMap;
  files.emplace_back("drive.yaml", std::string(y.c_str()) + "\n");
  return files;
}

}  // namespace heed::ingest
