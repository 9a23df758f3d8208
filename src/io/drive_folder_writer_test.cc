#include "heed/io/drive_folder_writer.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <string>
#include <vector>

#include "heed/io/drive_folder.h"
#include "src/testing/test_util.h"

namespace heed::io {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;

// A drive whose numbers are awkward to write: sums that are not their decimal, thirds, tiny and
// huge magnitudes, a negative zero, missing optional values (and a pitch beside a missing yaw).
Drive AwkwardDrive() {
  Drive d;
  d.meta.drive = "awkward";
  d.meta.driver = "D1";
  d.meta.eye_point_m = {1.0 / 3.0, -0.1};
  d.meta.laps = {{1, 0.1, 1.0 / 3.0}, {2, 1.0 / 3.0, 1e5 + 1.0 / 7.0}};
  const double t[] = {0.1, 0.1 + 0.2, 1.0 / 3.0, 1e5 + 1.0 / 7.0};
  for (int i = 0; i < 4; ++i) {
    HeadSample h;
    h.t = t[i];
    h.yaw_deg = i == 1 ? kNaN : -179.99999999999997 + i / 3.0;
    h.pitch_deg = i == 2 ? kNaN : 1e-300 * (i + 1);
    h.roll_deg = i == 3 ? kNaN : 0.1 + 0.2 * i;
    h.confidence = i == 0 ? 1.0 : 1.0 / (i + 2.0);
    d.head.push_back(h);
    Detection o;
    o.t = t[i];
    o.cls = static_cast<ObjectClass>(i);
    o.x_m = i == 0 ? -0.0 : 123456.78901234567 / i;
    o.y_m = -2.5e-12 * i;
    o.id = i == 2 ? -1 : 9007199254740993 + i;
    o.width_m = i == 1 ? kNaN : 1.0 / 3.0;
    o.length_m = i == 3 ? kNaN : 4.2 + 0.1 * i;
    d.objects.push_back(o);
    EgoPose e;
    e.t = t[i];
    e.x_m = 1e15 / 3.0 + i;
    e.y_m = -0.1 * i;
    e.heading_rad = 3.141592653589793 - i / 7.0;
    e.speed_mps = i == 2 ? kNaN : 8.333333333333334 * i;
    d.ego.push_back(e);
  }
  return d;
}

// DriveFolderFiles of src/recording/to_drive.cc as it was written there before it moved to this writer (every double as fmt's
// shortest round-trip text, missing optional values empty): the Exact() format must equal it.
std::vector<std::pair<std::string, std::string>> RecordingDriveFolderFiles(const Drive& d) {
  auto num = [](double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); };
  std::vector<std::pair<std::string, std::string>> files;
  std::string s = "t,yaw_deg,pitch_deg,roll_deg,confidence\n";
  for (const HeadSample& h : d.head) {
    s += fmt::format("{},{},{},{},{}\n", h.t, num(h.yaw_deg), num(h.pitch_deg), num(h.roll_deg),
                     h.confidence);
  }
  files.emplace_back("head.csv", s);
  s = "t,id,class,x_m,y_m,width_m,length_m\n";
  for (const Detection& o : d.objects) {
    s += fmt::format("{},{},{},{},{},{},{}\n", o.t, o.id, ObjectClassName(o.cls), o.x_m, o.y_m,
                     num(o.width_m), num(o.length_m));
  }
  files.emplace_back("objects.csv", s);
  s = "t,x_m,y_m,heading_rad,speed_mps\n";
  for (const EgoPose& e : d.ego) {
    s += fmt::format("{},{},{},{},{}\n", e.t, e.x_m, e.y_m, e.heading_rad, num(e.speed_mps));
  }
  files.emplace_back("ego.csv", s);
  const DriveMeta& m = d.meta;
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << m.drive << YAML::Key << "driver"
    << YAML::Value << m.driver << YAML::Key << "eye_point_m" << YAML::Value << YAML::Flow
    << YAML::BeginSeq << fmt::format("{}", m.eye_point_m.x) << fmt::format("{}", m.eye_point_m.y)
    << YAML::EndSeq;
  y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
  for (const auto& l : m.laps) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
      << "start" << YAML::Value << fmt::format("{}", l.start) << YAML::Key << "end" << YAML::Value
      << fmt::format("{}", l.end) << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  files.emplace_back("drive.yaml", std::string(y.c_str()) + "\n");
  return files;
}

// The same double, NaN for NaN, and the same sign of zero.
bool Same(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return a == b && std::signbit(a) == std::signbit(b);
}

TEST(DriveFolderWriterTest, ExactEqualsTheRecordingWriter) {
  const Drive d = AwkwardDrive();
  EXPECT_EQ(DriveFolderFiles(d, DriveFolderFormat::Exact()), RecordingDriveFolderFiles(d));
  // The roles a recording does not name are left out; drive.yaml always comes.
  const auto only_ego = DriveFolderFiles(d, DriveFolderFormat::Exact(), {false, false, true});
  ASSERT_EQ(only_ego.size(), 2u);
  EXPECT_EQ(only_ego[0].first, "ego.csv");
  EXPECT_EQ(only_ego[1].first, "drive.yaml");
}

// Reading the folder back gives every double as it was (the missing ones as NaN).
TEST(DriveFolderWriterTest, ExactReadsBackIdentical) {
  const Drive d = AwkwardDrive();
  ScratchDir dir;
  for (const auto& [name, content] : DriveFolderFiles(d, DriveFolderFormat::Exact())) {
    dir.Write("awkward/" + name, content);
  }
  auto r = ReadDriveFolder(dir.Sub("awkward"));
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(r->head.size(), d.head.size());
  ASSERT_EQ(r->objects.size(), d.objects.size());
  ASSERT_EQ(r->ego.size(), d.ego.size());
  for (size_t i = 0; i < d.head.size(); ++i) {
    const HeadSample &a = d.head[i], &b = r->head[i];
    EXPECT_TRUE(Same(a.t, b.t) && Same(a.yaw_deg, b.yaw_deg) && Same(a.pitch_deg, b.pitch_deg) &&
                Same(a.roll_deg, b.roll_deg) && Same(a.confidence, b.confidence))
        << "head row " << i;
  }
  for (size_t i = 0; i < d.objects.size(); ++i) {
    const Detection &a = d.objects[i], &b = r->objects[i];
    EXPECT_TRUE(Same(a.t, b.t) && a.cls == b.cls && a.id == b.id && Same(a.x_m, b.x_m) &&
                Same(a.y_m, b.y_m) && Same(a.width_m, b.width_m) && Same(a.length_m, b.length_m))
        << "object row " << i;
  }
  for (size_t i = 0; i < d.ego.size(); ++i) {
    const EgoPose &a = d.ego[i], &b = r->ego[i];
    EXPECT_TRUE(Same(a.t, b.t) && Same(a.x_m, b.x_m) && Same(a.y_m, b.y_m) &&
                Same(a.heading_rad, b.heading_rad) && Same(a.speed_mps, b.speed_mps))
        << "ego row " << i;
  }
  EXPECT_EQ(r->meta.drive, "awkward");
  EXPECT_EQ(r->meta.driver, "D1");
  EXPECT_TRUE(Same(r->meta.eye_point_m.x, d.meta.eye_point_m.x));
  EXPECT_TRUE(Same(r->meta.eye_point_m.y, d.meta.eye_point_m.y));
  ASSERT_EQ(r->meta.laps.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r->meta.laps[i].lap, d.meta.laps[i].lap);
    EXPECT_TRUE(Same(r->meta.laps[i].start, d.meta.laps[i].start));
    EXPECT_TRUE(Same(r->meta.laps[i].end, d.meta.laps[i].end));
  }
}

// The streaming writer in the Fixed() format writes what the simulator's writer wrote (fixed
// decimals, "nan" for a missing width or speed, no angles without a yaw, the eye point as
// yaml-cpp writes a double).
TEST(DriveFolderWriterTest, FixedEqualsTheSimulatorWriter) {
  const Drive d = AwkwardDrive();
  std::string head = "t,yaw_deg,pitch_deg,roll_deg,confidence\n";
  std::string objects = "t,id,class,x_m,y_m,width_m,length_m\n";
  std::string ego = "t,x_m,y_m,heading_rad,speed_mps\n";
  for (const HeadSample& h : d.head) {
    head += std::isfinite(h.yaw_deg) ? fmt::format("{:.4f},{:.3f},{:.3f},{:.3f},{:.3f}\n", h.t,
                                                   h.yaw_deg, h.pitch_deg, h.roll_deg, h.confidence)
                                     : fmt::format("{:.4f},,,,{:.3f}\n", h.t, h.confidence);
  }
  for (const Detection& o : d.objects) {
    objects += fmt::format("{:.4f},{},{},{:.3f},{:.3f},{:.2f},{:.2f}\n", o.t, o.id, "Car", o.x_m,
                           o.y_m, o.width_m, o.length_m);
  }
  for (const EgoPose& e : d.ego) {
    ego += fmt::format("{:.4f},{:.3f},{:.3f},{:.5f},{:.3f}\n", e.t, e.x_m, e.y_m, e.heading_rad,
                       e.speed_mps);
  }
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << d.meta.drive << YAML::Key
    << "driver" << YAML::Value << d.meta.driver << YAML::Key << "eye_point_m" << YAML::Value
    << YAML::Flow << YAML::BeginSeq << d.meta.eye_point_m.x << d.meta.eye_point_m.y << YAML::EndSeq;
  y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
  for (const auto& l : d.meta.laps) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
      << "start" << YAML::Value << fmt::format("{:.4f}", l.start) << YAML::Key << "end"
      << YAML::Value << fmt::format("{:.4f}", l.end) << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;

  ScratchDir dir;
  auto w = DriveFolderWriter::Create(dir.Sub("sim"));  // Fixed() by default
  ASSERT_TRUE(w) << w.status().message();
  for (const HeadSample& h : d.head) w->Write(h);
  for (const Detection& o : d.objects) w->Write(o, "Car");
  for (const EgoPose& e : d.ego) w->Write(e);
  ASSERT_TRUE(w->Finish(d.meta).ok());
  EXPECT_EQ(ReadFile(dir.Sub("sim/head.csv")), head);
  EXPECT_EQ(ReadFile(dir.Sub("sim/objects.csv")), objects);
  EXPECT_EQ(ReadFile(dir.Sub("sim/ego.csv")), ego);
  EXPECT_EQ(ReadFile(dir.Sub("sim/drive.yaml")), std::string(y.c_str()) + "\n");
  EXPECT_NE(head.find("0.3000,,,,0.333\n"), std::string::npos) << head;
  EXPECT_NE(objects.find(",nan,"), std::string::npos) << objects;
}

// heed headpose's head.csv: microsecond times, and "0" as the confidence of a frame without a
// face.
TEST(DriveFolderWriterTest, HeadPoseRows) {
  const DriveFolderFormat f = DriveFolderFormat::HeadPose();
  std::string out;
  AppendHeadRow({1.0 / 3.0, 10.12345, -2.5, 0.0004, 0.87654}, f, &out);
  AppendHeadRow({2.0 / 3.0, kNaN, kNaN, kNaN, 0.0}, f, &out);
  EXPECT_EQ(out, "0.333333,10.123,-2.500,0.000,0.877\n0.666667,,,,0\n");
}

TEST(DriveFolderWriterTest, FormatValidate_badarg) {
  EXPECT_EQ(DriveFolderFormat::Exact().Validate(), "");
  EXPECT_EQ(DriveFolderFormat::Fixed().Validate(), "");
  EXPECT_EQ(DriveFolderFormat::HeadPose().Validate(), "");
  DriveFolderFormat f = DriveFolderFormat::Fixed();
  f.heading = NumberFormat::Fixed(18);
  EXPECT_EQ(f.Validate(), "heading: 18 digits, expected 0..17");
  f = DriveFolderFormat::Exact();
  f.eye_point = NumberFormat::Significant(0);
  EXPECT_EQ(f.Validate(), "eye_point: 0 digits, expected 1..17");
  ScratchDir dir;
  auto w = DriveFolderWriter::Create(dir.Sub("x"), f);
  ASSERT_FALSE(w);
  EXPECT_NE(w.status().message().find("drive folder format: eye_point"), std::string::npos);
}

}  // namespace
}  // namespace heed::io
