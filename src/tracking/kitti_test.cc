#include "heed/tracking/kitti.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "src/testing/test_util.h"

namespace heed::tracking {
namespace {

using heed::testing::ScratchDir;

// A synthetic sequence: one car parked 15 m ahead while the ego stands still, 60 frames.
TEST(KittiTest, ParkedCarIsTrackedWithOneIdentity) {
  ScratchDir dir;
  std::string labels, poses;
  for (int f = 0; f < 60; ++f) {
    labels += std::to_string(f) + " 3 Car 0 0 0 0 0 10 10 1.5 1.8 4.2 -1.0 1.6 15.0 0\n";
    labels += std::to_string(f) + " -1 DontCare -1 -1 -10 1 1 2 2 -1000 -1000 -1000 -10 -1 -1 -1\n";
    poses += "1 0 0 0 0 1 0 0 0 0 1 0\n";
  }
  dir.Write("k/label_02/0099.txt", labels);
  dir.Write("k/poses/0099.txt", poses);
  KittiOptions o;
  o.clutter_mean = 0.5;
  auto r = EvalKittiSequence(dir.Sub("k"), "0099", o);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_EQ(r->overall.frames, 60u);
  EXPECT_EQ(r->overall.truth_objects, 60u);  // DontCare is not truth
  EXPECT_LT(r->overall.mean_ospa_m, 1.0);
  EXPECT_EQ(r->per_class.at("vehicle").id_switches, 0u);
}

// A detector in place of truth + noise: it is asked for the kept objects of each frame, and what
// it reports is what the filters see (an exact detector beats the 0.2 m noise of the protocol;
// one that reports the car 3 m off is scored by OSPA; a failing one stops the evaluation).
TEST(KittiTest, DetectorHookReplacesTheSimulatedDetections) {
  ScratchDir dir;
  std::string labels, poses;
  for (int f = 0; f < 60; ++f) {
    labels += std::to_string(f) + " 3 Car 0 0 0 0 0 10 10 1.5 1.8 4.2 -1.0 1.6 15.0 0\n";
    poses += "1 0 0 0 0 1 0 0 0 0 1 0\n";
  }
  dir.Write("k/label_02/0099.txt", labels);
  dir.Write("k/poses/0099.txt", poses);
  KittiOptions o;
  o.clutter_mean = 1e-9;  // no clutter: the two runs differ only in the detections
  auto simulated = EvalKittiSequence(dir.Sub("k"), "0099", o);
  ASSERT_TRUE(simulated);
  size_t calls = 0;
  double offset = 0.0;
  o.detector = [&](int frame, const std::vector<io::KittiObject>& objects,
                   const std::vector<bool>& kept) -> Result<std::vector<KittiDetection>> {
    ++calls;
    EXPECT_GE(frame, 0);
    EXPECT_EQ(objects.size(), 1u);  // the frame's labels
    EXPECT_EQ(objects.at(0).track, 3);
    EXPECT_EQ(kept, std::vector<bool>{true});
    return std::vector<KittiDetection>{{0, 15.0 + offset, 1.0}, {1, 200.0, 0.0}};  // 2nd: outside
  };
  auto exact = EvalKittiSequence(dir.Sub("k"), "0099", o);
  ASSERT_TRUE(exact) << exact.status().message();
  EXPECT_GT(calls, 40u);  // once per frame with a kept object (p_keep = 0.9)
  EXPECT_LT(exact->overall.mean_ospa_m, simulated->overall.mean_ospa_m);
  EXPECT_EQ(exact->per_class.at("pedestrian").truth_objects, 0u);
  offset = 3.0;
  auto off = EvalKittiSequence(dir.Sub("k"), "0099", o);
  ASSERT_TRUE(off);
  EXPECT_GT(off->overall.mean_ospa_m, 2.0);
  o.detector = [](int, const std::vector<io::KittiObject>&,
                  const std::vector<bool>&) -> Result<std::vector<KittiDetection>> {
    return InvalidInput("scan.bin: truncated");
  };
  auto failed = EvalKittiSequence(dir.Sub("k"), "0099", o);
  ASSERT_FALSE(failed);
  EXPECT_NE(failed.status().message().find("0099 frame"), std::string::npos);
  EXPECT_NE(failed.status().message().find("scan.bin: truncated"), std::string::npos);
}

TEST(KittiTest, Badarg) {
  ScratchDir dir;
  dir.Write("k/label_02/0001.txt", "0 1 Car x\n");
  dir.Write("k/poses/0001.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
  auto r = EvalKittiSequence(dir.Sub("k"), "0001", KittiOptions{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.status().message().find("0001.txt:1: not a KITTI label row"), std::string::npos);
  auto missing = EvalKittiSequence(dir.Sub("k"), "0002", KittiOptions{});
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find("cannot open"), std::string::npos);
}

// Golden check on real KITTI traffic (../shared/data): required, fails when the data is absent.
TEST(KittiTest, RealSequencesMeetTheTarget) {
  const std::string root = std::string(HEED_SOURCE_DIR) + "/../shared/data/kitti_tracking";
  ASSERT_TRUE(std::filesystem::exists(root + "/label_02/0003.txt"))
      << "the KITTI data in ../shared/data/kitti_tracking is missing";
  double sum = 0;
  for (const char* seq : {"0003", "0006", "0012"}) {
    auto r = EvalKittiSequence(root, seq, KittiOptions{});
    ASSERT_TRUE(r) << r.status().message();
    EXPECT_LT(r->overall.mean_ospa_m, 1.5) << seq;
    sum += r->overall.mean_ospa_m;
  }
  EXPECT_LT(sum / 3, 1.2);
}

}  // namespace
}  // namespace heed::tracking
