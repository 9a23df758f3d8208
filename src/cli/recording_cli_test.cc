// End-to-end tests of recordings as drives (docs/method.md M10): heed simulate --format bag|mcap,
// heed analyze / ingest / inspect / report on them, the real bags of ../shared/data/rosbags and
// the bad-input contract.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <algorithm>

#include <opencv2/imgcodecs.hpp>

#include "heed/io/drive_folder.h"
#include "heed/recording/bag_writer.h"
#include "heed/recording/ros_encoder.h"
#include "src/testing/test_util.h"

namespace heed::cli {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

const std::string kBags = std::string(HEED_SOURCE_DIR) + "/../shared/data/rosbags";

using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::RunShell;

std::string Recordings(const std::string& dir, const char* ext) {
  std::string s;
  for (const char* d : {"A", "B", "C", "D", "E", "F", "G"}) {
    s += fmt::format(" {}/drive_{}{}", dir, d, ext);
  }
  return s;
}

// The simulated study as folders, as ROS 1 bags and as MCAP files (same seed).
class RecordingCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    for (const char* f : {"folder", "bag", "mcap"}) {
      const RunResult r = RunHeed(fmt::format("simulate --quiet --seed 3 --format {} --out {}", f,
                                              dir_->Sub(f)));
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static ScratchDir* dir_;
};
ScratchDir* RecordingCliTest::dir_ = nullptr;

TEST_F(RecordingCliTest, BagAndMcapStudiesGiveTheFoldersCases) {
  const std::string folders = Recordings(dir_->Sub("folder"), "");
  RunResult r = RunHeed("analyze -q" + folders + " --sites " + dir_->Sub("folder/sites.geojson") +
                        " --out " + dir_->Sub("out_folder"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string cases = ReadFile(dir_->Sub("out_folder/cases.csv"));
  ASSERT_GT(std::count(cases.begin(), cases.end(), '\n'), 20);
  for (const char* f : {"bag", "mcap"}) {
    const std::string ext = std::string(".") + f;
    const std::string out = dir_->Sub(std::string("out_") + f);
    r = RunHeed("analyze -q" + Recordings(dir_->Sub(f), ext.c_str()) + " --topics " +
                dir_->Sub(std::string(f) + "/topics.yaml") + " --sites " +
                dir_->Sub(std::string(f) + "/sites.geojson") + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(ReadFile(out + "/cases.csv"), cases) << f;
    EXPECT_EQ(ReadFile(out + "/drivers.csv"), ReadFile(dir_->Sub("out_folder/drivers.csv"))) << f;
  }
}

TEST_F(RecordingCliTest, IngestThenAnalyzeEqualsAnalyzingTheRecording) {
  const std::string topics = dir_->Sub("mcap/topics.yaml");
  RunResult r = RunHeed("ingest -q" + Recordings(dir_->Sub("mcap"), ".mcap") + " --topics " +
                        topics + " --out " + dir_->Sub("ingested"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir_->Sub("ingested/drive_C/head.csv")));
  std::string folders;
  for (const char* d : {"A", "B", "C", "D", "E", "F", "G"}) {
    folders += " " + dir_->Sub(std::string("ingested/drive_") + d);
  }
  r = RunHeed("analyze -q" + folders + " --out " + dir_->Sub("out_ingested"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunHeed("analyze -q" + Recordings(dir_->Sub("mcap"), ".mcap") + " --topics " + topics +
              " --out " + dir_->Sub("out_direct"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadFile(dir_->Sub("out_ingested/cases.csv")),
            ReadFile(dir_->Sub("out_direct/cases.csv")));
  // The report of an analysis of recordings finds their data through analysis.json.
  r = RunHeed("report -q " + dir_->Sub("out_direct") + " --out " + dir_->Sub("report.html"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(fs::file_size(dir_->Sub("report.html")), 10000u);
}

TEST_F(RecordingCliTest, InspectListsTopicsAndWritesJsonLines) {
  const std::string bag = dir_->Sub("bag/drive_A.bag");
  RunResult r = RunHeed("inspect " + bag);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* s : {"/driver/head_pose", "geometry_msgs/PoseStamped", "/odom",
                        "nav_msgs/Odometry", "heed_msgs/TrackedObjectArray", "duration:"}) {
    EXPECT_NE(r.output.find(s), std::string::npos) << s << "\n" << r.output;
  }
  const std::string jsonl = dir_->Sub("odom.jsonl");
  r = RunHeed("inspect -q " + dir_->Sub("mcap/drive_A.mcap") + " --topic /odom --jsonl " + jsonl);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::istringstream in(ReadFile(jsonl));
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line.rfind("{\"topic\":\"/odom\",\"log_time_ns\":", 0), 0u) << line;
  EXPECT_NE(line.find("\"nanosec\""), std::string::npos) << line;  // ROS 2 times
  EXPECT_NE(line.find("\"child_frame_id\":\"base_link\""), std::string::npos) << line;
  r = RunHeed("inspect " + bag + " --topic /nothere --jsonl " + dir_->Sub("x.jsonl"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(dir_->Sub("x.jsonl")));
}

// One line naming the recording, the topic and the field; exit 2; nothing written.
void ExpectBadInput(const RunResult& r, const std::string& out,
                    std::initializer_list<std::string> parts) {
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  for (const auto& p : parts) EXPECT_NE(r.output.find(p), std::string::npos) << p << ": " << r.output;
  EXPECT_FALSE(fs::exists(out)) << out;
}

TEST_F(RecordingCliTest, BadInputOneLineExit2NothingWritten) {
  const std::string bag = dir_->Sub("bag/drive_A.bag");
  const std::string out = dir_->Sub("bad_out");
  auto map = [&](const std::string& yaml) { return dir_->Write("bad_topics.yaml", yaml); };
  const std::string good_objects =
      "objects: {topic: /perception/tracks, array: objects, fields: {class: label, x: x, y: y}}\n";
  ExpectBadInput(RunHeed("ingest -q " + bag + " --topics " +
                         map("head: {pose: /dms/head}\n" + good_objects) + " --out " + out),
                 out, {bag, "/dms/head", "not in the recording"});
  ExpectBadInput(
      RunHeed("ingest -q " + bag + " --topics " +
              map("objects: {topic: /perception/tracks, array: objects, fields: {class: label, "
                  "x: pose.x, y: y}}\n") +
              " --out " + out),
      out, {bag, "/perception/tracks", "pose.x"});
  ExpectBadInput(RunHeed("ingest -q " + bag + " --topics " + map("ego: {pose: /driver/head_pose, "
                                                                 "parent: map, child: base}\n") +
                         " --out " + out),
                 out, {bag, "/driver/head_pose", "geometry_msgs/PoseStamped", "cannot play"});
  ExpectBadInput(RunHeed("analyze -q " + bag + " --topics " + map(good_objects) + " --out " + out),
                 out, {"names no head ego role"});
  const std::string empty = kBags + "/no-messages.bag";
  ASSERT_TRUE(fs::exists(empty)) << empty << " is missing";
  ExpectBadInput(RunHeed("ingest -q " + empty + " --topics " + map(good_objects) + " --out " + out),
                 out, {empty, "no messages"});
  ExpectBadInput(RunHeed("analyze -q " + bag + " --out " + out), out, {"--topics"});
}

// Real ROS 1 bags.
struct Pose {
  double t, x, y, h;
};
std::vector<Pose> ReadEgo(const std::string& path) {
  auto e = io::ReadEgoCsv(path);
  EXPECT_TRUE(e.ok()) << e.status().message();
  std::vector<Pose> out;
  if (e.ok()) {
    for (const auto& p : *e) out.push_back({p.t, p.x_m, p.y_m, p.heading_rad});
  }
  return out;
}

// --ego-hz: odometry at the issue's 50 Hz in the folder and in the bag (same messages).
TEST(RecordingSimulate, EgoRateOption) {
  ScratchDir dir;
  RunResult r = RunHeed("simulate -q --hours 0.01 --ego-hz 50 --out " + dir.Sub("f"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto ego = io::ReadEgoCsv(dir.Sub("f/drive_L/ego.csv"));
  ASSERT_TRUE(ego.ok()) << ego.status().message();
  ASSERT_GT(ego->size(), 100u);
  const double rate = static_cast<double>(ego->size() - 1) / (ego->back().t - ego->front().t);
  EXPECT_NEAR(rate, 50.0, 0.5);
  r = RunHeed("simulate -q --hours 0.01 --ego-hz 50 --format bag --out " + dir.Sub("b"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunHeed("inspect " + dir.Sub("b/drive_L.bag"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(std::to_string(ego->size())), std::string::npos) << r.output;
  r = RunHeed("simulate -q --ego-hz 500 --out " + dir.Sub("x"));
  EXPECT_NE(r.exit_code, 0);
  r = RunHeed("simulate -q --world junction --ego-hz 50 --out " + dir.Sub("x"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--ego-hz"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("x")));
}

// Circular mean of (fix heading - odometry heading at the fix time) and the RMS about it, degrees.
std::pair<double, double> HeadingOffsetDeg(const std::vector<Pose>& odom,
                                           const std::vector<Pose>& fix) {
  std::vector<double> dh;
  size_t j = 0;
  for (const Pose& f : fix) {
    while (j + 1 < odom.size() && odom[j + 1].t < f.t) ++j;
    if (f.t < odom.front().t || j + 1 >= odom.size()) continue;
    dh.push_back(std::remainder(f.h - odom[j].h, 2 * M_PI));
  }
  double cs = 0, sn = 0;
  for (double d : dh) cs += std::cos(d), sn += std::sin(d);
  const double mean = std::atan2(sn, cs);
  double sq = 0;
  for (double d : dh) sq += std::pow(std::remainder(d - mean, 2 * M_PI), 2);
  return {mean * 180 / M_PI, std::sqrt(sq / static_cast<double>(dh.size())) * 180 / M_PI};
}

// The real IMU is mounted on its side (roll ~90 deg) and yawed: with its mounting in the map the
// fix + IMU heading follows the odometry's (mean offset ~0, spread as without the mounting).
TEST(RecordingRealBags, ImuMountingAlignsTheHeading) {
  const std::string bag = kBags + "/robot_localization_test1.bag";
  ASSERT_TRUE(fs::exists(bag)) << bag << " is missing";
  ScratchDir dir;
  std::vector<Pose> ego[3];
  const char* maps[3] = {"ego: {pose: /husky_velocity_controller/odom}\n",
                         "ego: {fix: /fix, imu: /imu/data}\n",
                         "ego: {fix: /fix, imu: /imu/data, imu_mount_rpy_deg: [90, 0, -72.6]}\n"};
  for (int i = 0; i < 3; ++i) {
    const std::string out = dir.Sub(fmt::format("e{}", i));
    RunResult r = RunHeed("ingest -q " + bag + " --topics " +
                          dir.Write(fmt::format("m{}.yaml", i), maps[i]) + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    ego[i] = ReadEgo(out + "/ego.csv");
  }
  const auto [mean0, rms0] = HeadingOffsetDeg(ego[0], ego[1]);
  const auto [mean1, rms1] = HeadingOffsetDeg(ego[0], ego[2]);
  std::printf("IMU heading - odometry: as mounted %.1f deg (RMS %.1f), with the mounting %.1f deg "
              "(RMS %.1f)\n",
              mean0, rms0, mean1, rms1);
  EXPECT_NEAR(mean0, -72.6, 1.0);
  EXPECT_NEAR(mean1, 0.0, 1.0);
  EXPECT_NEAR(rms1, rms0, 1.0);
}

TEST(RecordingRealBags, OdometryAndFixTracksHaveTheSameShape) {
  const std::string bag = kBags + "/robot_localization_test1.bag";
  ASSERT_TRUE(fs::exists(bag)) << bag << " is missing";
  ScratchDir dir;
  RunResult r = RunHeed("ingest -q " + bag + " --topics " +
                        dir.Write("odom.yaml", "ego: {pose: /husky_velocity_controller/odom}\n") +
                        " --out " + dir.Sub("odom"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunHeed("ingest -q " + bag + " --topics " +
              dir.Write("fix.yaml", "ego: {fix: /fix, imu: /imu/data}\n") + " --out " +
              dir.Sub("fix"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto odom = ReadEgo(dir.Sub("odom/ego.csv"));
  const auto fix = ReadEgo(dir.Sub("fix/ego.csv"));
  ASSERT_GT(odom.size(), 3000u);
  ASSERT_GT(fix.size(), 900u);
  // The odometry at each fix time (linear), then the best rigid 2D fit (rotation + shift) of the
  // fix track onto it: the residual says whether the shapes agree.
  std::vector<std::array<double, 4>> pairs;  // odom x, y, fix x, y
  size_t j = 0;
  for (const Pose& f : fix) {
    while (j + 1 < odom.size() && odom[j + 1].t < f.t) ++j;
    if (f.t < odom.front().t || j + 1 >= odom.size()) continue;
    const double u = (f.t - odom[j].t) / (odom[j + 1].t - odom[j].t);
    pairs.push_back({odom[j].x + u * (odom[j + 1].x - odom[j].x),
                     odom[j].y + u * (odom[j + 1].y - odom[j].y), f.x, f.y});
  }
  ASSERT_GT(pairs.size(), 900u);
  double ma[2] = {0, 0}, mb[2] = {0, 0};
  for (const auto& p : pairs) {
    ma[0] += p[0], ma[1] += p[1], mb[0] += p[2], mb[1] += p[3];
  }
  for (double* m : {ma, mb}) m[0] /= pairs.size(), m[1] /= pairs.size();
  double sxx = 0, sxy = 0, extent = 0;
  for (const auto& p : pairs) {
    const double ax = p[0] - ma[0], ay = p[1] - ma[1], bx = p[2] - mb[0], by = p[3] - mb[1];
    sxx += bx * ax + by * ay;
    sxy += bx * ay - by * ax;
    extent = std::max(extent, std::hypot(ax, ay));
  }
  const double th = std::atan2(sxy, sxx), c = std::cos(th), s = std::sin(th);
  double sq = 0;
  for (const auto& p : pairs) {
    const double bx = p[2] - mb[0], by = p[3] - mb[1];
    sq += std::pow(c * bx - s * by - (p[0] - ma[0]), 2) + std::pow(s * bx + c * by - (p[1] - ma[1]), 2);
  }
  const double rms = std::sqrt(sq / pairs.size());
  // Headings: the IMU yaw minus the odometry heading about their circular mean (a constant
  // offset is the mounting of the IMU and the frames). Printed, not asserted: this bag's IMU is
  // mounted rotated (its quaternion has large roll and pitch), so its yaw is not the heading
  // without the base_link -> imu transform (see the report).
  const auto [mean, rms_h] = HeadingOffsetDeg(odom, fix);
  std::printf("heading: IMU yaw - odometry heading: mean %.1f deg, RMS about it %.1f deg\n", mean,
              rms_h);
  std::printf("odometry vs fix track: %zu pairs, extent %.1f m, rotation %.1f deg, RMS %.2f m\n",
              pairs.size(), extent, th * 180 / M_PI, rms);
  EXPECT_GT(extent, 20.0);  // the drive covers ground
  EXPECT_LT(rms, 0.1 * extent);
}

TEST(RecordingRealBags, TfChainMatchesPython) {
  const std::string bag = kBags + "/evo_tf_example.bag";
  ASSERT_TRUE(fs::exists(bag)) << bag << " is missing";
  ScratchDir dir;
  RunResult r = RunHeed(
      "ingest -q " + bag + " --topics " +
      dir.Write("tf.yaml", "ego: {pose: /tf, parent: odom, child: base_link}\n") + " --out " +
      dir.Sub("tf"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The same chain composed by python3-rosbag + numpy: odom -> base_footprint (/tf) ->
  // base_link (/tf_static), one pose per /tf message.
  const std::string py = dir.Write("chain.py", R"(
import sys, math, rosbag, numpy as np
def mat(tr):
    q = tr.rotation; x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x*x + y*y + z*z + w*w); x, y, z, w = x/n, y/n, z/n, w/n
    m = np.eye(4)
    m[:3, :3] = [[1-2*(y*y+z*z), 2*(x*y-z*w), 2*(x*z+y*w)],
                 [2*(x*y+z*w), 1-2*(x*x+z*z), 2*(y*z-x*w)],
                 [2*(x*z-y*w), 2*(y*z+x*w), 1-2*(x*x+y*y)]]
    m[:3, 3] = [tr.translation.x, tr.translation.y, tr.translation.z]
    return m
b = rosbag.Bag(sys.argv[1])
static = None
for _, m, _ in b.read_messages(topics=['/tf_static']):
    static = mat(m.transforms[0].transform)
for _, m, _ in b.read_messages(topics=['/tf']):
    for tr in m.transforms:
        p = mat(tr.transform) @ static
        t = tr.header.stamp.secs + tr.header.stamp.nsecs * 1e-9
        print('%.9f %.12f %.12f %.12f' % (t, p[0, 3], p[1, 3], math.atan2(p[1, 0], p[0, 0])))
)");
  r = RunShell("/usr/bin/python3 " + py + " " + bag + " > " + dir.Sub("py.txt"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<Pose> expected;
  std::istringstream in(ReadFile(dir.Sub("py.txt")));
  for (Pose p{}; in >> p.t >> p.x >> p.y >> p.h;) expected.push_back(p);
  const auto got = ReadEgo(dir.Sub("tf/ego.csv"));
  ASSERT_EQ(expected.size(), 517u);
  ASSERT_GT(got.size(), 500u);
  size_t matched = 0, k = 0;
  for (const Pose& g : got) {
    while (k < expected.size() && expected[k].t < g.t - 1e-6) ++k;
    if (k == expected.size() || std::fabs(expected[k].t - g.t) > 1e-6) continue;
    ++matched;
    EXPECT_NEAR(g.x, expected[k].x, 1e-9);
    EXPECT_NEAR(g.y, expected[k].y, 1e-9);
    EXPECT_NEAR(std::remainder(g.h - expected[k].h, 2 * M_PI), 0.0, 1e-9);
  }
  EXPECT_EQ(matched, got.size());
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

// head.images: a bag the test writes from ../shared/data/aflw2000_dev images, as jpeg
// CompressedImage and as raw mono8 Image, gives the head.csv of `heed headpose` on the same
// images as a folder (one estimator in frame order: --threads 1).
TEST(RecordingImages, CameraTopicsGiveTheHeadposeOfTheImageFolder) {
  const std::string faces = std::string(HEED_SOURCE_DIR) + "/../shared/data/aflw2000_dev/images";
  ASSERT_TRUE(fs::is_directory(faces)) << faces << " is missing";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(faces)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 6u);
  files.resize(6);
  ScratchDir dir;
  fs::create_directories(dir.Sub("jpeg"));
  fs::create_directories(dir.Sub("mono"));
  auto writer = recording::BagWriter::Create(dir.Sub("cam.bag"));
  ASSERT_TRUE(writer.ok()) << writer.status().message();
  const std::string hdr = recording::internal::HeaderDef(false);
  auto jpeg_id = (*writer)->AddConnection(
      {"/cam/compressed", "sensor_msgs/CompressedImage", "8f7a12909da2c9d3332d540a0977563f",
       "std_msgs/Header header\nstring format\nuint8[] data\n" + hdr, "", false});
  auto mono_id = (*writer)->AddConnection(
      {"/cam/mono", "sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 "
       "is_bigendian\nuint32 step\nuint8[] data\n" + hdr, "", false});
  ASSERT_TRUE(jpeg_id.ok() && mono_id.ok());
  recording::internal::Encoder e(false);
  for (size_t i = 0; i < files.size(); ++i) {
    const double t = static_cast<double>(i) / 30.0;
    const std::string bytes = ReadFile(files[i].string());
    const std::string name = fmt::format("{:03d}", i);
    fs::copy_file(files[i], dir.Sub("jpeg/" + name + ".jpg"));
    e.Reset();
    e.Header(t, 0, "cam");
    e.Str("jpeg");
    e.Str(bytes);  // uint8[]: length + bytes, as a string without the NUL
    ASSERT_TRUE((*writer)->Write(*jpeg_id, static_cast<int64_t>(t * 1e9) + 1, e.bytes()).ok());
    cv::Mat gray = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty());
    cv::imwrite(dir.Sub("mono/" + name + ".png"), gray);
    e.Reset();
    e.Header(t, 0, "cam");
    for (uint32_t v : {static_cast<uint32_t>(gray.rows), static_cast<uint32_t>(gray.cols)}) {
      e.Put<uint32_t>(v);
    }
    e.Str("mono8");
    e.Put<uint8_t>(0);
    e.Put<uint32_t>(static_cast<uint32_t>(gray.cols));
    e.Str(std::string(reinterpret_cast<const char*>(gray.data), gray.total()));
    ASSERT_TRUE((*writer)->Write(*mono_id, static_cast<int64_t>(t * 1e9) + 2, e.bytes()).ok());
  }
  ASSERT_TRUE((*writer)->Close().ok());
  for (const char* kind : {"jpeg", "mono"}) {
    const std::string topic = std::string("/cam/") + (kind == std::string("jpeg") ? "compressed"
                                                                                  : "mono");
    RunResult r = RunHeed(fmt::format("headpose -q --threads 1 --fps 30 {} --out {}",
                                      dir.Sub(kind), dir.Sub(std::string(kind) + ".csv")));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunHeed(fmt::format("ingest -q {} --topics {} --out {}", dir.Sub("cam.bag"),
                            dir.Write(std::string(kind) + ".yaml", "head: {images: " + topic + "}\n"),
                            dir.Sub(std::string(kind) + "_drive")));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    auto want = io::ReadHeadCsv(dir.Sub(std::string(kind) + ".csv"));
    auto got = io::ReadHeadCsv(dir.Sub(std::string(kind) + "_drive/head.csv"));
    ASSERT_TRUE(want.ok() && got.ok());
    ASSERT_EQ(got->size(), want->size()) << kind;
    size_t faces_found = 0;
    for (size_t i = 0; i < want->size(); ++i) {
      const HeadSample &w = (*want)[i], &g = (*got)[i];
      EXPECT_NEAR(g.t, w.t, 1e-6);
      ASSERT_EQ(std::isnan(g.yaw_deg), std::isnan(w.yaw_deg)) << kind << " frame " << i;
      if (std::isnan(w.yaw_deg)) continue;
      ++faces_found;
      // head.csv of `heed headpose` rounds to 3 decimals; ingest keeps every digit.
      EXPECT_NEAR(g.yaw_deg, w.yaw_deg, 5e-4) << kind << " frame " << i;
      EXPECT_NEAR(g.pitch_deg, w.pitch_deg, 5e-4);
      EXPECT_NEAR(g.roll_deg, w.roll_deg, 5e-4);
      EXPECT_NEAR(g.confidence, w.confidence, 5e-4);
    }
    EXPECT_GE(faces_found, 3u) << kind;
  }
}

}  // namespace
}  // namespace heed::cli
