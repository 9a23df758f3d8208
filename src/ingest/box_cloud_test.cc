// Objects from 2D boxes + PointCloud2 + CameraInfo inside a recording (docs/method.md M10): the
// PointCloud2 reader on hand-made layouts, and real KITTI geometry written as a bag and an MCAP
// giving the objects of `heed localise` + `heed track` on the same data as files.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "heed/io/kitti.h"
#include "heed/perception/kitti_lidar.h"
#include "heed/recording/bag_writer.h"
#include "heed/recording/mcap_writer.h"
#include "heed/ingest/point_cloud.h"
#include "heed/recording/ros_encoder.h"
#include "src/testing/test_util.h"

namespace heed::ingest {
namespace {

using namespace heed::recording;  // NOLINT(google-build-using-namespace): messages built with the codec

namespace fs = std::filesystem;
using heed::testing::ReadFile;
using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::ScratchDir;
using recording::internal::Encoder;
using recording::internal::kSep;
using recording::internal::TfMessageDef;

std::string HeaderDef(bool ros2) { return recording::internal::HeaderDef(ros2); }

std::string PointCloud2Def(bool ros2) {
  return "std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n"
         "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n" +
         HeaderDef(ros2) + kSep +
         "MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 FLOAT32=7\nstring name\nuint32 offset\n"
         "uint8 datatype\nuint32 count\n";
}
std::string CameraInfoDef(bool ros2) {
  const char* d = ros2 ? "d" : "D";
  const char* k = ros2 ? "k" : "K";
  const char* r = ros2 ? "r" : "R";
  const char* p = ros2 ? "p" : "P";
  return fmt::format("std_msgs/Header header\nuint32 height\nuint32 width\nstring "
                     "distortion_model\nfloat64[] {}\nfloat64[9] {}\nfloat64[9] {}\nfloat64[12] "
                     "{}\nuint32 binning_x\nuint32 binning_y\nsensor_msgs/RegionOfInterest roi\n",
                     d, k, r, p) +
         HeaderDef(ros2) + kSep +
         "MSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\nuint32 y_offset\nuint32 height\n"
         "uint32 width\nbool do_rectify\n";
}
// A detector's output as a user would publish it: a custom array type.
// `centre`: the box as centre and size (as vision_msgs' BoundingBox2D), in a nested message.
std::string BoxArrayDef(bool ros2, bool centre) {
  if (centre) {
    return "std_msgs/Header header\ndet_msgs/Detection[] detections\n" + HeaderDef(ros2) + kSep +
           "MSG: det_msgs/Detection\nstring label\nfloat32 score\ndet_msgs/Bbox bbox\n" + kSep +
           "MSG: det_msgs/Bbox\nfloat64 cx\nfloat64 cy\nfloat64 size_x\nfloat64 size_y\n";
  }
  return "std_msgs/Header header\ndet_msgs/Box2D[] boxes\n" + HeaderDef(ros2) + kSep +
         "MSG: det_msgs/Box2D\nstring label\nfloat32 score\nfloat64 x1\nfloat64 y1\n"
         "float64 x2\nfloat64 y2\n";
}

struct Field {
  std::string name;
  uint32_t offset;
  uint8_t datatype;
};
// A PointCloud2 with `data` as given.
void PointCloud2(Encoder* e, double t, const std::string& frame, uint32_t height, uint32_t width,
                 const std::vector<Field>& fields, bool big, uint32_t point_step,
                 uint32_t row_step, const std::string& data) {
  e->Reset();
  e->Header(t, 0, frame);
  e->Put<uint32_t>(height);
  e->Put<uint32_t>(width);
  e->Put<uint32_t>(static_cast<uint32_t>(fields.size()));
  for (const Field& f : fields) {
    e->Str(f.name);
    e->Put<uint32_t>(f.offset);
    e->Put<uint8_t>(f.datatype);
    e->Put<uint32_t>(1);
  }
  e->Put<uint8_t>(big ? 1 : 0);
  e->Put<uint32_t>(point_step);
  e->Put<uint32_t>(row_step);
  e->Put<uint32_t>(static_cast<uint32_t>(data.size()));
  e->Bytes(data.data(), data.size());
  e->Put<uint8_t>(1);
}

template <typename T>
void Append(std::string* s, T v, bool big = false) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  s->append(b, sizeof(T));
}

Result<std::vector<Eigen::Vector3d>> DecodeCloud(const Encoder& e, bool ros2) {
  auto schema = ParseSchema(ros2 ? "sensor_msgs/msg/PointCloud2" : "sensor_msgs/PointCloud2",
                            PointCloud2Def(ros2), ros2 ? WireFormat::kCdr : WireFormat::kRos1);
  EXPECT_TRUE(schema.ok());
  if (!schema.ok()) return schema.status();
  auto v = Decode(*schema, e.bytes());
  if (!v) return v.status();
  return PointCloudXyz(*v);
}

// Two rows of two points, padded rows, float64 z before float32 x/y, big and little endian.
TEST(PointCloudXyz, OrganisedCloudWithPaddingEndiannessAndTypes) {
  for (const bool ros2 : {false, true}) {
    for (const bool big : {false, true}) {
      std::string data;
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 2; ++c) {
          Append<double>(&data, 10.0 * r + c + 0.5, big);  // z at 0
          Append<float>(&data, static_cast<float>(r), big);  // x at 8
          Append<float>(&data, static_cast<float>(c == 1 && r == 1 ? NAN : -c), big);  // y at 12
          Append<uint32_t>(&data, 0);                       // padding: point_step 20
        }
        data.append(6, '\0');  // row padding: row_step 46
      }
      Encoder e(ros2);
      PointCloud2(&e, 5.0, "lidar", 2, 2, {{"z", 0, 8}, {"x", 8, 7}, {"y", 12, 7}}, big, 20, 46,
                  data);
      auto pts = DecodeCloud(e, ros2);
      ASSERT_TRUE(pts.ok()) << pts.status().message();
      ASSERT_EQ(pts->size(), 3u);  // the NaN point is left out
      EXPECT_EQ((*pts)[0], Eigen::Vector3d(0, 0, 0.5));
      EXPECT_EQ((*pts)[1], Eigen::Vector3d(0, -1, 1.5));
      EXPECT_EQ((*pts)[2], Eigen::Vector3d(1, 0, 10.5));
    }
  }
}

TEST(PointCloudXyz, Badarg) {
  std::string data(32, '\0');
  Encoder e(false);
  PointCloud2(&e, 5.0, "lidar", 1, 2, {{"y", 4, 7}, {"z", 8, 7}}, false, 16, 32, data);
  auto r = DecodeCloud(e, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no point field 'x'"), std::string::npos);
  PointCloud2(&e, 5.0, "lidar", 1, 2, {{"x", 0, 7}, {"y", 4, 7}, {"z", 14, 7}}, false, 16, 32,
              data);
  r = DecodeCloud(e, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("field 'z': offset 14 + 4 bytes is past point_step 16"),
            std::string::npos)
      << r.status().message();
  PointCloud2(&e, 5.0, "lidar", 3, 2, {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 7}}, false, 16, 32,
              data);
  r = DecodeCloud(e, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("field 'data': 32 bytes"), std::string::npos)
      << r.status().message();
  PointCloud2(&e, 5.0, "lidar", 1, 2, {{"x", 0, 7}, {"y", 4, 7}, {"z", 8, 9}}, false, 16, 32,
              data);
  r = DecodeCloud(e, false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("datatype 9"), std::string::npos) << r.status().message();
}

// ---- KITTI frames as a recording ----

const std::string kKitti = std::string(HEED_SOURCE_DIR) + "/../shared/data/kitti_tracking";
constexpr double kT0 = 1000.0;
// 30 frames; 15 under the sanitizers, where each test (its own process under ctest: the suite's
// set-up, ray-cast scans + heed localise + heed track, runs per test) took 60-80 s.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr int kFrames = 15;
#else
constexpr int kFrames = 30;
#endif

struct KittiFrame {
  double t;
  std::vector<Eigen::Vector3d> cloud;
  std::vector<io::KittiObject> objects;
};

Eigen::Quaterniond Rotation(const Eigen::Matrix4d& m) {
  Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  // Nearest rotation (KITTI's matrices are orthonormal to ~1e-7).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return Eigen::Quaterniond(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()));
}

struct Options {
  bool ros2 = false;
  bool with_camera_info = true;
  bool with_x_field = true;
  double cloud_delay_s = 0.01;  // cloud stamp after the boxes' stamp
  bool centre_boxes = false;    // boxes as centre + size
};

// The messages of one recording, handed to `put(topic, type, definition, t, bytes)`.
class KittiRecording {
 public:
  KittiRecording(const io::KittiCalib& calib, const std::vector<KittiFrame>& frames)
      : calib_(calib), frames_(frames) {}

  template <typename Put>
  void Write(const Options& o, Put put) const {
    Encoder e(o.ros2);
    const std::string pc = o.ros2 ? "sensor_msgs/msg/PointCloud2" : "sensor_msgs/PointCloud2";
    const std::string ci = o.ros2 ? "sensor_msgs/msg/CameraInfo" : "sensor_msgs/CameraInfo";
    const std::string tf = o.ros2 ? "tf2_msgs/msg/TFMessage" : "tf2_msgs/TFMessage";
    const std::string bx = o.ros2 ? "det_msgs/msg/Box2DArray" : "det_msgs/Box2DArray";
    // /tf_static: base_link -> velodyne and base_link -> camera (the lidar-camera transform
    // through their common parent).
    const Eigen::Matrix4d base_from_velo = calib_.VehicleFromVelo();
    const Eigen::Matrix4d base_from_cam = base_from_velo * calib_.cam_from_velo.inverse();
    e.Reset();
    e.Put<uint32_t>(2);
    for (const auto& [child, m] : {std::pair{"velodyne", base_from_velo},
                                   std::pair{"camera", base_from_cam}}) {
      e.Header(kT0 - 1, 0, "base_link");
      e.Str(child);
      const Eigen::Quaterniond q = Rotation(m);
      for (double v : {m(0, 3), m(1, 3), m(2, 3), q.x(), q.y(), q.z(), q.w()}) e.Put<double>(v);
    }
    put("/tf_static", tf, TfMessageDef(o.ros2), kT0 - 1, e);
    for (const KittiFrame& f : frames_) {
      if (o.with_camera_info) {
        e.Reset();
        e.Header(f.t, 0, "camera");
        e.Put<uint32_t>(375);
        e.Put<uint32_t>(1242);
        e.Str("plumb_bob");
        e.Put<uint32_t>(5);
        for (int i = 0; i < 5; ++i) e.Put<double>(0);
        const Eigen::Matrix3d k = calib_.P2.leftCols<3>();
        for (int i = 0; i < 9; ++i) e.Put<double>(k(i / 3, i % 3));
        for (int i = 0; i < 9; ++i) e.Put<double>(calib_.R0(i / 3, i % 3));
        for (int i = 0; i < 12; ++i) e.Put<double>(calib_.P2(i / 4, i % 4));
        for (int i = 0; i < 6; ++i) e.Put<uint32_t>(0);
        e.Put<uint8_t>(0);
        put("/camera/camera_info", ci, CameraInfoDef(o.ros2), f.t, e);
      }
      std::string data;
      for (const Eigen::Vector3d& p : f.cloud) {
        for (double v : {p.x(), p.y(), p.z(), 0.5}) Append<float>(&data, static_cast<float>(v));
      }
      const auto n = static_cast<uint32_t>(f.cloud.size());
      std::vector<Field> fields = {{o.with_x_field ? "x" : "r", 0, 7}, {"y", 4, 7}, {"z", 8, 7},
                                   {"intensity", 12, 7}};
      PointCloud2(&e, f.t + o.cloud_delay_s, "velodyne", 1, n, fields, false, 16, 16 * n, data);
      put("/velodyne_points", pc, PointCloud2Def(o.ros2), f.t + o.cloud_delay_s, e);
      e.Reset();
      e.Header(f.t, 0, "camera");
      e.Put<uint32_t>(static_cast<uint32_t>(f.objects.size()));
      for (const io::KittiObject& b : f.objects) {
        e.Str(b.type);
        e.Put<float>(0.9f);
        if (o.centre_boxes) {
          for (double v : {0.5 * (b.x1 + b.x2), 0.5 * (b.y1 + b.y2), b.x2 - b.x1, b.y2 - b.y1}) {
            e.Put<double>(v);
          }
        } else {
          for (double v : {b.x1, b.y1, b.x2, b.y2}) e.Put<double>(v);
        }
      }
      put("/detections", bx, BoxArrayDef(o.ros2, o.centre_boxes), f.t + 0.02, e);
    }
  }

 private:
  const io::KittiCalib& calib_;
  const std::vector<KittiFrame>& frames_;
};

void WriteBag(const std::string& path, const KittiRecording& rec, const Options& o) {
  auto w = BagWriter::Create(path);
  ASSERT_TRUE(w.ok());
  std::map<std::string, uint32_t> conn;
  std::vector<std::tuple<int64_t, uint32_t, std::vector<uint8_t>>> msgs;
  rec.Write(o, [&](const std::string& topic, const std::string& type, const std::string& def,
                   double t, const Encoder& e) {
    if (!conn.contains(topic)) {
      auto c = (*w)->AddConnection({topic, type, "*", def, "", false});
      ASSERT_TRUE(c.ok());
      conn[topic] = *c;
    }
    const auto b = e.bytes();
    ASSERT_TRUE((*w)->Write(conn[topic], static_cast<int64_t>(std::llround(t * 1e9)), b).ok());
  });
  ASSERT_TRUE((*w)->Close().ok());
}

void WriteMcap(const std::string& path, const KittiRecording& rec, Options o) {
  o.ros2 = true;
  auto w = McapWriter::Create(path);
  ASSERT_TRUE(w.ok());
  std::map<std::string, uint16_t> chan;
  rec.Write(o, [&](const std::string& topic, const std::string& type, const std::string& def,
                   double t, const Encoder& e) {
    if (!chan.contains(topic)) {
      auto s = (*w)->AddSchema(type, def);
      ASSERT_TRUE(s.ok());
      auto c = (*w)->AddChannel(topic, *s);
      ASSERT_TRUE(c.ok());
      chan[topic] = *c;
    }
    ASSERT_TRUE(
        (*w)->Write(chan[topic], static_cast<int64_t>(std::llround(t * 1e9)), e.bytes()).ok());
  });
  ASSERT_TRUE((*w)->Close().ok());
}

struct ObjectRow {
  double t;
  long long id;
  std::string cls;
  double x, y;
};
std::vector<ObjectRow> ReadObjects(const std::string& path) {
  std::vector<ObjectRow> rows;
  std::istringstream ss(ReadFile(path));
  std::string line;
  std::getline(ss, line);
  while (std::getline(ss, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    if (f.size() < 5) continue;
    rows.push_back({std::stod(f[0]), std::stoll(f[1]), f[2], std::stod(f[3]), std::stod(f[4])});
  }
  return rows;
}

class BoxCloudKitti : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ASSERT_TRUE(fs::is_directory(kKitti)) << "../shared/data/kitti_tracking is missing";
    dir_ = new ScratchDir;
    calib_path_ = kKitti + "/calib/0013.txt";
    auto calib = io::ReadKittiCalib(calib_path_);
    ASSERT_TRUE(calib.ok());
    calib_ = *calib;
    auto labels = io::ReadKittiLabels(kKitti + "/label_02/0013.txt");
    ASSERT_TRUE(labels.ok());
    std::string boxes = "t,frame,class,x1,y1,x2,y2,score\n";
    for (int f = 0; f < kFrames; ++f) {
      KittiFrame fr;
      fr.t = kT0 + 0.1 * f;
      for (const io::KittiObject& o : *labels) {
        if (o.frame == f) fr.objects.push_back(o);
      }
      fr.cloud = perception::SynthesiseScan(fr.objects, calib_, 1.65, {}, 11 + f);
      // As the bag carries them: float32.
      std::string bin;
      for (Eigen::Vector3d& p : fr.cloud) {
        p = p.cast<float>().cast<double>();
        for (double v : {p.x(), p.y(), p.z(), 0.5}) Append<float>(&bin, static_cast<float>(v));
      }
      dir_->Write(fmt::format("velodyne/{:06d}.bin", f), bin);
      for (const io::KittiObject& o : fr.objects) {
        boxes += fmt::format("{:.6f},{},{},{},{},{},{},0.9\n", fr.t, f, o.type, o.x1, o.y1, o.x2,
                             o.y2);
      }
      frames_.push_back(std::move(fr));
    }
    dir_->Write("boxes.csv", boxes);
    // The reference: heed localise + heed track on the files.
    RunResult r = RunHeed("localise -q " + dir_->Sub("boxes.csv") + " --calib " + calib_path_ +
                          " --clouds " + dir_->Sub("velodyne") + " --out " +
                          dir_->Sub("detections.csv") + " --ground-z -1.65");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunHeed("track -q " + dir_->Sub("detections.csv") + " --out " + dir_->Sub("objects.csv"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
    frames_.clear();
  }

  static std::string Matrix(const Eigen::Matrix4d& m) {
    std::string s = "[";
    for (int i = 0; i < 16; ++i) s += fmt::format("{}{:.17g}", i ? ", " : "", m(i / 4, i % 4));
    return s + "]";
  }
  // The topic map: transforms from /tf_static, or the calibration's matrices.
  static std::string Map(bool matrices, const std::string& extra = "") {
    std::string m =
        "objects:\n  boxes: /detections\n  array: boxes\n"
        "  fields: {class: label, score: score, x_min: x1, y_min: y1, x_max: x2, y_max: y2}\n"
        "  cloud: /velodyne_points\n  camera_info: /camera/camera_info\n" + extra;
    if (matrices) {
      m += "  lidar_to_camera: " + Matrix(calib_.cam_from_velo) + "\n";
      m += "  lidar_to_vehicle: " + Matrix(calib_.VehicleFromVelo()) + "\n";
    }
    return m;
  }

  // heed ingest REC: its objects.csv against the reference within `tol_m`.
  static void ExpectSameObjects(const std::string& rec, const std::string& map, double tol_m,
                                size_t max_unmatched = 0) {
    const std::string topics = dir_->Write(fs::path(rec).stem().string() + "_topics.yaml", map);
    const std::string out = rec + ".drive";
    RunResult r = RunHeed("ingest -q " + rec + " --topics " + topics + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const auto want = ReadObjects(dir_->Sub("objects.csv"));
    const auto got = ReadObjects(out + "/objects.csv");
    ASSERT_GT(want.size(), static_cast<size_t>(kFrames));  // 59 states in 30 frames, 20 in 15
    size_t unmatched = 0;
    double worst = 0.0;
    for (const ObjectRow& w : want) {
      bool found = false;
      for (const ObjectRow& g : got) {
        if (std::fabs(g.t - w.t) < 1e-6 && g.id == w.id && g.cls == w.cls &&
            std::fabs(g.x - w.x) <= tol_m && std::fabs(g.y - w.y) <= tol_m) {
          found = true;
          worst = std::max({worst, std::fabs(g.x - w.x), std::fabs(g.y - w.y)});
          break;
        }
      }
      unmatched += found ? 0 : 1;
    }
    std::printf("%s: %zu tracked states, %zu not matched, largest difference %.4f m\n",
                fs::path(rec).filename().c_str(), want.size(), unmatched, worst);
    EXPECT_LE(unmatched, max_unmatched) << "of " << want.size();
    EXPECT_NEAR(static_cast<double>(got.size()), static_cast<double>(want.size()),
                static_cast<double>(max_unmatched));
  }

  static ScratchDir* dir_;
  static std::string calib_path_;
  static io::KittiCalib calib_;
  static std::vector<KittiFrame> frames_;
};
ScratchDir* BoxCloudKitti::dir_ = nullptr;
std::string BoxCloudKitti::calib_path_;
io::KittiCalib BoxCloudKitti::calib_;
std::vector<KittiFrame> BoxCloudKitti::frames_;

// The calibration as matrices in the topic map: the same computation as heed localise, so the
// objects equal the reference's up to its detections CSV's millimetre rounding (0.002 m).
TEST_F(BoxCloudKitti, BagWithMatricesEqualsLocaliseAndTrack) {
  const KittiRecording rec(calib_, frames_);
  const std::string bag = dir_->Sub("kitti.bag");
  WriteBag(bag, rec, {});
  ExpectSameObjects(bag, Map(true), 0.002);
}

// Transforms from /tf_static (base_link -> velodyne, base_link -> camera, as quaternions).
TEST_F(BoxCloudKitti, McapWithTfStaticEqualsLocaliseAndTrack) {
  const KittiRecording rec(calib_, frames_);
  const std::string mcap = dir_->Sub("kitti.mcap");
  WriteMcap(mcap, rec, {});
  ExpectSameObjects(mcap, Map(false), 0.002);
}

// Boxes as centre + size in a nested message (the shape of vision_msgs' bbox).
TEST_F(BoxCloudKitti, CentreSizeBoxes) {
  const KittiRecording rec(calib_, frames_);
  const std::string bag = dir_->Sub("centre.bag");
  Options o;
  o.centre_boxes = true;
  WriteBag(bag, rec, o);
  std::string map = Map(true);
  map.replace(map.find("array: boxes"), 12, "array: detections");
  const size_t f = map.find("  fields:");
  map.replace(f, map.find('\n', f) - f,
              "  fields: {class: label, score: score, x_center: bbox.cx, y_center: bbox.cy, "
              "width: bbox.size_x, height: bbox.size_y}");
  ExpectSameObjects(bag, map, 0.002);
}

TEST_F(BoxCloudKitti, Badarg) {
  const KittiRecording rec(calib_, frames_);
  auto expect = [&](const std::string& name, const Options& o, const std::string& map,
                    const std::vector<std::string>& parts) {
    const std::string bag = dir_->Sub(name + ".bag");
    WriteBag(bag, rec, o);
    const std::string out = dir_->Sub(name + ".out");
    RunResult r = RunHeed("ingest -q " + bag + " --topics " + dir_->Write(name + "_topics.yaml", map) +
                          " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    for (const auto& p : parts) EXPECT_NE(r.output.find(p), std::string::npos) << p << r.output;
    EXPECT_FALSE(fs::exists(out));
  };
  Options no_info;
  no_info.with_camera_info = false;
  expect("no_info", no_info, Map(true), {"no_info.bag", "/camera/camera_info",
                                         "objects.camera_info", "not in the recording"});
  Options no_x;
  no_x.with_x_field = false;
  expect("no_x", no_x, Map(true), {"no_x.bag", "/velodyne_points", "objects.cloud",
                                   "no point field 'x'"});
  Options late;
  late.cloud_delay_s = 0.08;
  expect("late", late, Map(true), {"late.bag", "/detections", "message 0", "/velodyne_points",
                                   "max_cloud_offset_s = 0.05"});
  // The cloud topic missing (misnamed in the map).
  std::string map = Map(true);
  map.replace(map.find("/velodyne_points"), 16, "/points");
  expect("no_cloud", {}, map, {"no_cloud.bag", "/points", "objects.cloud", "not in the recording"});
  // Transforms from /tf_static naming a frame that is not there.
  expect("no_tf", {}, Map(false, "  vehicle_frame: chassis\n"),
         {"no_tf.bag", "/detections", "no transform chassis <- velodyne", "lidar_to_vehicle"});
}

}  // namespace
}  // namespace heed::ingest
