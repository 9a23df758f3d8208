#include "heed/io/drive_folder.h"

#include <gtest/gtest.h>

#include <cmath>

#include <fmt/format.h>

#include "src/testing/test_util.h"

namespace heed::io {
namespace {

using heed::testing::ScratchDir;

constexpr const char* kHead = "t,yaw_deg,confidence\n0.0,1.0,0.9\n0.1,,0\n0.2,3.0,\n";
constexpr const char* kObjects =
    "t,class,x_m,y_m,id,extra\n0.0,Car,5,1,7,a\n0.0,PERSON,6,-1,,b\n0.1,traffic_sign,3,0,2,c\n"
    "0.1,bike,4,0,3,d\n0.1,tram,4,0,3,d\n";
constexpr const char* kEgo = "t,x_m,y_m,heading_rad,speed_mps\n0,0,0,0,1\n1,1,0,0,1\n";

std::string MakeDrive(const ScratchDir& dir, const std::string& name, const std::string& head,
                      const std::string& objects, const std::string& ego,
                      const std::string& yaml = "") {
  dir.Write(name + "/head.csv", head);
  dir.Write(name + "/objects.csv", objects);
  dir.Write(name + "/ego.csv", ego);
  if (!yaml.empty()) dir.Write(name + "/drive.yaml", yaml);
  return dir.Sub(name);
}

// Reads a drive whose files are given and returns the error message ("" when it loads).
std::string ErrorOf(const std::string& head, const std::string& objects, const std::string& ego,
                    const std::string& yaml = "") {
  ScratchDir dir;
  auto d = ReadDriveFolder(MakeDrive(dir, "d", head, objects, ego, yaml));
  if (d) return "";
  // Strip the scratch path so the expectation reads naturally.
  std::string m = d.status().message();
  const auto pos = m.find("/d/");
  return pos == std::string::npos ? m : m.substr(pos + 3);
}

TEST(DriveFolderTest, ReadsAllFilesWithDefaultsAndAliases) {
  ScratchDir dir;
  auto d = ReadDriveFolder(MakeDrive(dir, "lap_run_03", kHead, kObjects, kEgo));
  ASSERT_TRUE(d) << d.status().message();
  EXPECT_EQ(d->meta.drive, "lap_run_03");  // folder name
  EXPECT_EQ(d->meta.driver, "unknown");
  ASSERT_EQ(d->head.size(), 3u);
  EXPECT_TRUE(std::isnan(d->head[1].yaw_deg));  // empty yaw: no estimate
  EXPECT_EQ(d->head[2].confidence, 1.0);        // empty confidence: default 1
  ASSERT_EQ(d->objects.size(), 5u);
  EXPECT_EQ(d->objects[0].cls, ObjectClass::kVehicle);
  EXPECT_EQ(d->objects[0].id, 7);
  EXPECT_EQ(d->objects[1].cls, ObjectClass::kPedestrian);
  EXPECT_EQ(d->objects[1].id, -1);  // empty id: default -1
  EXPECT_EQ(d->objects[2].cls, ObjectClass::kUnknown);
  EXPECT_EQ(d->objects[3].cls, ObjectClass::kCyclist);
  EXPECT_EQ(d->objects[4].cls, ObjectClass::kVehicle);
  EXPECT_EQ(d->unknown_class_rows, 1u);
  EXPECT_TRUE(std::isnan(d->objects[0].width_m));
  ASSERT_EQ(d->ego.size(), 2u);
  EXPECT_EQ(d->ego[1].x_m, 1.0);
}

TEST(DriveFolderTest, ClassAliases) {
  EXPECT_EQ(ParseObjectClass("Van"), ObjectClass::kVehicle);
  EXPECT_EQ(ParseObjectClass("truck"), ObjectClass::kVehicle);
  EXPECT_EQ(ParseObjectClass("BUS"), ObjectClass::kVehicle);
  EXPECT_EQ(ParseObjectClass("person_sitting"), ObjectClass::kPedestrian);
  EXPECT_EQ(ParseObjectClass("Bicycle"), ObjectClass::kCyclist);
  EXPECT_EQ(ParseObjectClass("dog"), ObjectClass::kUnknown);
}

TEST(DriveFolderTest, DriveYaml) {
  ScratchDir dir;
  auto d = ReadDriveFolder(MakeDrive(dir, "x", kHead, kObjects, kEgo,
                                     "drive: run3\ndriver: B\neye_point_m: [0.5, -0.4]\nlaps:\n"
                                     "  - {lap: 2, start: 10, end: 20}\n"
                                     "  - {lap: 1, start: 0, end: 10}\n"));
  ASSERT_TRUE(d) << d.status().message();
  EXPECT_EQ(d->meta.drive, "run3");
  EXPECT_EQ(d->meta.driver, "B");
  EXPECT_EQ(d->meta.eye_point_m.y, -0.4);
  ASSERT_EQ(d->meta.laps.size(), 2u);
  EXPECT_EQ(d->meta.laps[0].lap, 1);  // sorted by start
}

TEST(DriveFolderTest, Badarg) {
  EXPECT_EQ(ErrorOf("t,conf\n0,1\n", kObjects, kEgo), "head.csv:1: missing required column 'yaw_deg'");
  EXPECT_EQ(ErrorOf(kHead, "t,class,x_m\n0,car,1\n", kEgo),
            "objects.csv:1: missing required column 'y_m'");
  EXPECT_EQ(ErrorOf("t,yaw_deg\n0,abc\n", kObjects, kEgo),
            "head.csv:2: column 'yaw_deg': 'abc' is not a number");
  EXPECT_EQ(ErrorOf("t,yaw_deg\n0,1\nnan,2\n", kObjects, kEgo),
            "head.csv:3: column 't': time is not finite (nan)");
  EXPECT_EQ(ErrorOf(kHead, kObjects, "t,x_m,y_m,heading_rad\ninf,0,0,0\n"),
            "ego.csv:2: column 't': time is not finite (inf)");
  EXPECT_EQ(ErrorOf("", kObjects, kEgo), "head.csv: empty file (no header row)");
  EXPECT_EQ(ErrorOf("t,yaw_deg\n", kObjects, kEgo), "head.csv: no data rows after the header");
  EXPECT_EQ(ErrorOf("t,yaw_deg\n0,1\n0.1\n", kObjects, kEgo),
            "head.csv:3: row has 1 fields, header has 2 (truncated row?)");
  EXPECT_EQ(ErrorOf("t,yaw_deg\n1,1\n0.5,2\n", kObjects, kEgo),
            "head.csv:3: column 't': time goes backwards (0.500000 after 1.000000); rows must be "
            "sorted by time");
  EXPECT_EQ(ErrorOf(kHead, kObjects, "t,x_m,y_m,heading_rad\n0,0,0,0\n0,1,0,0\n"),
            "ego.csv:3: column 't': duplicate time 0.000000");
  EXPECT_EQ(ErrorOf(kHead, "t,class,x_m,y_m\n1,car,1,1\n0,car,1,1\n", kEgo),
            "objects.csv:3: column 't': time goes backwards (0.000000 after 1.000000); rows must "
            "be sorted by time");
  EXPECT_EQ(ErrorOf(kHead, "t,class,x_m,y_m\n1,car,nan,1\n", kEgo),
            "objects.csv:2: column 'x_m': value is not finite (nan)");
  EXPECT_EQ(ErrorOf("t,yaw_deg,confidence\n0,1,1.5\n", kObjects, kEgo),
            "head.csv:2: column 'confidence': confidence 1.5 is outside [0, 1]");
  EXPECT_EQ(ErrorOf(kHead, kObjects, kEgo, "laps: [ {lap: 1, start: 0\n"),
            "drive.yaml:2: malformed YAML: end of map flow not found");
  EXPECT_EQ(ErrorOf(kHead, kObjects, kEgo, "laps:\n  - {lap: 1, start: 5, end: 2}\n"),
            "drive.yaml:2: key 'laps[0].end': end must be after start");
  EXPECT_EQ(ErrorOf(kHead, kObjects, kEgo,
                    "laps:\n  - {lap: 1, start: 0, end: 5}\n  - {lap: 2, start: 4, end: 8}\n"),
            "drive.yaml: key 'laps': lap 2 overlaps lap 1");
  EXPECT_EQ(ErrorOf(kHead, kObjects, kEgo, "laps:\n  - {lap: x, start: 0, end: 5}\n"),
            "drive.yaml:2: key 'laps[0].lap': 'x' has the wrong type");
  EXPECT_EQ(ErrorOf(kHead, kObjects, kEgo, "driverr: A\n"),
            "drive.yaml:1: key 'driverr': unknown key (known: drive, driver, eye_point_m, laps)");
}

TEST(DriveFolderTest, MissingFileAndFolder) {
  ScratchDir dir;
  dir.Write("d/head.csv", kHead);
  dir.Write("d/ego.csv", kEgo);
  auto d = ReadDriveFolder(dir.Sub("d"));
  ASSERT_FALSE(d);
  EXPECT_NE(d.status().message().find("objects.csv: cannot open"), std::string::npos);
  auto none = ReadDriveFolder(dir.Sub("nothing"));
  ASSERT_FALSE(none);
  EXPECT_NE(none.status().message().find("not a drive folder"), std::string::npos);
}

}  // namespace
}  // namespace heed::io

namespace heed::io {
namespace {

// Large files are read in parts on several threads: errors must still name the right line.
std::string BigObjects(size_t rows, size_t bad_line, const std::string& bad_row) {
  std::string s = "t,class,x_m,y_m,id\n";
  for (size_t i = 0; i < rows; ++i) {
    const size_t line = i + 2;
    if (line == bad_line) {
      s += bad_row + "\n";
      continue;
    }
    s += std::to_string(1000.0 + static_cast<double>(i) * 0.01) + ",car,12.5,-3.25,17\n";
  }
  return s;
}

TEST(DriveFolderTest, PartsKeepLineNumbers) {
  ScratchDir dir;
  const size_t rows = 40000;  // ~1.3 MB: split into parts
  size_t unknown = 0;
  auto ok = ReadObjectsCsv(dir.Write("ok.csv", BigObjects(rows, 0, "")), &unknown);
  ASSERT_TRUE(ok) << ok.status().message();
  ASSERT_EQ(ok->size(), rows);
  for (size_t i = 1; i < ok->size(); ++i) ASSERT_LT((*ok)[i - 1].t, (*ok)[i].t);
  // A bad number late in the file (in a later part).
  const std::string p1 = dir.Write("bad1.csv", BigObjects(rows, 35001, "1350.0,car,abc,1,2"));
  auto bad = ReadObjectsCsv(p1, &unknown);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().message(), p1 + ":35001: column 'x_m': 'abc' is not a number");
  // Time going backwards anywhere, also right at a part boundary: every line is tried.
  for (size_t line : {2u, 19999u, 20000u, 20001u, 20002u, 20003u, 39999u, 40001u}) {
    const std::string p = dir.Write("back.csv", BigObjects(rows, line, "10.0,car,1,1,2"));
    auto back = ReadObjectsCsv(p, &unknown);
    if (line == 2) {
      EXPECT_TRUE(back) << "a small first time is fine";
      continue;
    }
    ASSERT_FALSE(back) << line;
    EXPECT_NE(back.status().message().find(p + ":" + std::to_string(line) + ": column 't': time "
                                           "goes backwards"),
              std::string::npos)
        << back.status().message();
  }
  // The part boundary falls near the middle of the bytes; find it and break the order there.
  std::vector<size_t> starts;
  const std::string text = BigObjects(rows, 0, "");
  size_t mid_line = 0, line = 1;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      if (i >= text.size() / 2 && mid_line == 0) mid_line = line;
    }
  }
  for (size_t l = mid_line - 2; l <= mid_line + 2; ++l) {
    const std::string p = dir.Write("mid.csv", BigObjects(rows, l, "10.0,car,1,1,2"));
    auto r = ReadObjectsCsv(p, &unknown);
    ASSERT_FALSE(r);
    EXPECT_NE(r.status().message().find(p + ":" + std::to_string(l) + ":"), std::string::npos)
        << r.status().message();
  }
}

TEST(DriveFolderTest, HeadInPartsDetectsDuplicatesAcrossTheBoundary) {
  ScratchDir dir;
  std::string s = "t,yaw_deg\n";
  const size_t rows = 60000;
  std::vector<double> t(rows);
  for (size_t i = 0; i < rows; ++i) t[i] = 1000.0 + static_cast<double>(i) * 0.03;
  auto write = [&](const std::vector<double>& ts) {
    std::string out = "t,yaw_deg\n";
    for (double v : ts) out += fmt::format("{:.4f},1.5\n", v);
    return dir.Write("head.csv", out);
  };
  auto ok = ReadHeadCsv(write(t));
  ASSERT_TRUE(ok) << ok.status().message();
  EXPECT_EQ(ok->size(), rows);
  // Duplicate every row pair in turn around the middle: one of them straddles the boundary.
  for (size_t i = rows / 2 - 3; i < rows / 2 + 3; ++i) {
    std::vector<double> d = t;
    d[i + 1] = d[i];
    auto r = ReadHeadCsv(write(d));
    ASSERT_FALSE(r);
    EXPECT_NE(r.status().message().find(":" + std::to_string(i + 3) + ": column 't': duplicate time"),
              std::string::npos)
        << r.status().message();
  }
}

}  // namespace
}  // namespace heed::io
