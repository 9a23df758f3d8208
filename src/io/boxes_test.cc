#include "heed/io/boxes.h"

#include <gtest/gtest.h>

#include <cstring>

#include "heed/io/kitti.h"
#include "src/testing/test_util.h"

namespace heed::io {
namespace {

using testing::ScratchDir;

TEST(ReadBoxesCsv, GroupsRowsByFrame) {
  ScratchDir dir;
  const std::string p = dir.Write("b.csv",
                                  "t,frame,class,x1,y1,x2,y2,score\n"
                                  "0.0,0,Car,10,20,110,80,0.9\n"
                                  "0.0,0,Pedestrian,200,30,230,120,0.4\n"
                                  "0.0,0,traffic_light,5,5,9,9,0.9\n"
                                  "0.1,1,Truck,10,20,300,90,0.8\n"
                                  "0.3,3,cyclist,1,2,3,4,0.7\n");
  auto r = ReadBoxesCsv(p, 0.5);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->frames.size(), 3u);
  EXPECT_EQ(r->rows, 5u);
  EXPECT_EQ(r->unknown_class, 1u);
  EXPECT_EQ(r->below_score, 1u);  // the pedestrian at 0.4
  EXPECT_EQ(r->frames[0].frame, 0);
  ASSERT_EQ(r->frames[0].boxes.size(), 1u);
  EXPECT_EQ(r->frames[0].boxes[0].cls, ObjectClass::kVehicle);
  EXPECT_DOUBLE_EQ(r->frames[0].boxes[0].x2, 110);
  EXPECT_DOUBLE_EQ(r->frames[0].boxes[0].length_m, 0.0);  // a car: the class size
  ASSERT_EQ(r->frames[1].boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(r->frames[1].boxes[0].length_m, 10.0);  // a truck's own size
  EXPECT_DOUBLE_EQ(r->frames[1].t, 0.1);
  EXPECT_EQ(r->frames[2].boxes[0].cls, ObjectClass::kCyclist);
  // Without the score column every known row counts.
  auto n = ReadBoxesCsv(dir.Write("n.csv", "t,frame,class,x1,y1,x2,y2\n1,7,car,0,0,5,5\n"));
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(n->frames[0].frame, 7);
}

TEST(ReadBoxesCsv, badarg) {
  ScratchDir dir;
  const std::string h = "t,frame,class,x1,y1,x2,y2\n";
  auto expect_error = [&](const std::string& name, const std::string& body, const char* what) {
    const std::string p = dir.Write(name, body);
    auto r = ReadBoxesCsv(p);
    ASSERT_FALSE(r.ok()) << name;
    EXPECT_NE(r.status().message().find(p), std::string::npos) << r.status().message();
    EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
  };
  expect_error("missing.csv", "t,frame,class,x1,y1,x2\n0,0,car,1,1,2\n", "y2");
  expect_error("empty.csv", "", "");
  expect_error("header.csv", h, "no boxes");
  expect_error("nan.csv", h + "0,0,car,nan,1,5,5\n", ":2:");
  expect_error("inverted.csv", h + "0,0,car,10,1,5,5\n", "x2 must be greater");
  expect_error("unsorted.csv", h + "0.2,2,car,0,0,5,5\n0.1,1,car,0,0,5,5\n", ":3:");
  expect_error("duplicate_t.csv", h + "0.1,1,car,0,0,5,5\n0.1,2,car,0,0,5,5\n", "sorted by time");
  expect_error("split.csv", h + "0.1,1,car,0,0,5,5\n0.2,2,car,0,0,5,5\n0.1,1,car,0,0,5,5\n", ":4:");
  expect_error("two_times.csv", h + "0.1,1,car,0,0,5,5\n0.15,1,car,0,0,5,5\n", "frame 1 has time");
  expect_error("frame.csv", h + "0.1,-1,car,0,0,5,5\n", "frame must be >= 0");
  EXPECT_FALSE(ReadBoxesCsv(dir.Sub("none.csv")).ok());
}

TEST(ReadKittiVelodyne, ReadsPointsAndRejectsTruncatedFiles) {
  ScratchDir dir;
  const float pts[8] = {1.5f, -2.0f, 0.25f, 0.3f, 10.0f, 0.0f, -1.5f, 0.9f};
  std::string bytes(reinterpret_cast<const char*>(pts), sizeof(pts));
  auto r = ReadKittiVelodyne(dir.Write("000000.bin", bytes));
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0].x(), 1.5);
  EXPECT_DOUBLE_EQ((*r)[0].z(), 0.25);
  EXPECT_DOUBLE_EQ((*r)[1].z(), -1.5);
  const std::string cut = dir.Write("000001.bin", bytes.substr(0, 20));
  auto t = ReadKittiVelodyne(cut);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find(cut), std::string::npos);
  EXPECT_NE(t.status().message().find("truncated"), std::string::npos) << t.status().message();
  auto e = ReadKittiVelodyne(dir.Write("000002.bin", ""));
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.status().message().find("empty"), std::string::npos);
  auto m = ReadKittiVelodyne(dir.Sub("000003.bin"));
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("no such file"), std::string::npos);
}

}  // namespace
}  // namespace heed::io
