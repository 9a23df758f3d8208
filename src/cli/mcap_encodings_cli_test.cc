// MCAP json and protobuf recordings end to end (issue #25): the simulated study written by
// `heed simulate --format mcap` (ROS 2 cdr) is rewritten by real writers independent of heed
// (tools/mcap/reencode.mjs: @mcap/core, protobufjs, JSON.stringify) as json with a JSON Schema,
// schemaless json and protobuf; `heed analyze`, `ingest` and `inspect --jsonl` must give what
// they give on the ROS 2 recording.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "src/testing/test_util.h"

namespace heed::cli {
namespace {

using heed::testing::ReadFile;
using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::RunShell;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

const char* kDrives[] = {"A", "B", "C", "D", "E", "F", "G"};

class McapEncodingsTest : public ::testing::Test {
 protected:
  // ctest runs each test in its own process: the suite simulates the study once per process,
  // and each test re-encodes only the drives it reads (Encode), not all 7 in every encoding.
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    const RunResult r =
        RunHeed("simulate --quiet --seed 3 --format mcap --out " + dir_->Sub("ros2"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // The drives `drives` of the ros2 recording written as `mode` under dir_/mode.
  static void Encode(const char* mode, const std::vector<const char*>& drives) {
    const std::string tools = std::string(HEED_SOURCE_DIR) + "/tools/mcap";
    ASSERT_TRUE(fs::exists(tools + "/node_modules/protobufjs"))
        << "the npm packages of tools/mcap (scripts/setup.sh) are missing";
    const std::string out = dir_->Sub(mode);
    fs::create_directories(out);
    std::string args;
    for (const char* d : drives) {
      if (fs::exists(fmt::format("{}/drive_{}.mcap", out, d))) continue;
      args += fmt::format(" {}/drive_{}.mcap {}/drive_{}.mcap", dir_->Sub("ros2"), d, out, d);
      fs::copy_file(fmt::format("{}/drive_{}.yaml", dir_->Sub("ros2"), d),
                    fmt::format("{}/drive_{}.yaml", out, d));
    }
    for (const char* f : {"topics.yaml", "sites.geojson"}) {
      if (!fs::exists(out + "/" + f)) {
        fs::copy_file(dir_->Sub(std::string("ros2/") + f), out + "/" + f);
      }
    }
    if (args.empty()) return;
    const RunResult n = RunShell("cd " + tools + " && node reencode.mjs " + mode + args);
    ASSERT_EQ(n.exit_code, 0) << n.output;
  }
  static std::vector<const char*> AllDrives() { return {std::begin(kDrives), std::end(kDrives)}; }
  static std::string Recordings(const std::string& sub) {
    std::string s;
    for (const char* d : kDrives) s += fmt::format(" {}/drive_{}.mcap", dir_->Sub(sub), d);
    return s;
  }
  static RunResult Analyze(const std::string& sub, const std::string& out) {
    return RunHeed("analyze -q" + Recordings(sub) + " --topics " + dir_->Sub(sub + "/topics.yaml") +
                   " --sites " + dir_->Sub(sub + "/sites.geojson") + " --out " + out);
  }
  static ScratchDir* dir_;
};
ScratchDir* McapEncodingsTest::dir_ = nullptr;

TEST_F(McapEncodingsTest, InspectShowsTheRealEncodings) {
  for (const char* mode : {"jsonschema", "json", "protobuf"}) {
    ASSERT_NO_FATAL_FAILURE(Encode(mode, {"A"}));
  }
  RunResult r = RunHeed("inspect " + dir_->Sub("protobuf/drive_A.mcap"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("geometry_msgs/PoseStamped"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("protobuf  protobuf"), std::string::npos) << r.output;
  r = RunHeed("inspect " + dir_->Sub("jsonschema/drive_A.mcap"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("json      jsonschema"), std::string::npos) << r.output;
  r = RunHeed("inspect " + dir_->Sub("json/drive_A.mcap"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("json      -"), std::string::npos) << r.output;
  r = RunHeed("inspect " + dir_->Sub("ros2/drive_A.mcap"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("cdr       ros2msg"), std::string::npos) << r.output;
}

TEST_F(McapEncodingsTest, AnalyzeGivesTheCasesOfTheRos2Recording) {
  RunResult r = Analyze("ros2", dir_->Sub("out_ros2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string cases = ReadFile(dir_->Sub("out_ros2/cases.csv"));
  ASSERT_GT(std::count(cases.begin(), cases.end(), '\n'), 20);
  for (const char* mode : {"jsonschema", "protobuf"}) {
    SCOPED_TRACE(mode);
    ASSERT_NO_FATAL_FAILURE(Encode(mode, AllDrives()));
    const std::string out = dir_->Sub(std::string("out_") + mode);
    r = Analyze(mode, out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_EQ(ReadFile(out + "/cases.csv"), cases);
    EXPECT_EQ(ReadFile(out + "/drivers.csv"), ReadFile(dir_->Sub("out_ros2/drivers.csv")));
  }
}

TEST_F(McapEncodingsTest, IngestGivesTheFoldersOfTheRos2Recording) {
  // Schemaless json has no type name, so it cannot play head or ego (they check the type).
  for (const char* mode : {"ros2", "jsonschema", "protobuf"}) {
    SCOPED_TRACE(mode);
    if (std::string(mode) != "ros2") {
      ASSERT_NO_FATAL_FAILURE(Encode(mode, {"C"}));
    }
    const RunResult r = RunHeed(fmt::format("ingest -q {}/drive_C.mcap --topics {}/topics.yaml "
                                            "--out {}",
                                            dir_->Sub(mode), dir_->Sub(mode),
                                            dir_->Sub(std::string("ingest_") + mode)));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  for (const char* f : {"head.csv", "ego.csv", "objects.csv"}) {
    // One recording: the output folder is its drive folder.
    const std::string want = ReadFile(dir_->Sub(std::string("ingest_ros2/") + f));
    ASSERT_FALSE(want.empty()) << f;
    for (const char* mode : {"jsonschema", "protobuf"}) {
      EXPECT_EQ(ReadFile(dir_->Sub(fmt::format("ingest_{}/{}", mode, f))), want)
          << mode << " " << f;
    }
  }
}

// Numbers equal to 1e-9 relative (float32 values are float64 in JSON); everything else equal.
void ExpectSameJson(const nlohmann::json& a, const nlohmann::json& b, const std::string& path,
                    int* failures) {
  if (*failures > 10) return;
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    if (std::abs(x - y) > 1e-9 * std::max({1.0, std::abs(x), std::abs(y)})) {
      ++*failures;
      ADD_FAILURE() << path << ": " << a << " vs " << b;
    }
    return;
  }
  if (a.type() != b.type() || a.size() != b.size()) {
    ++*failures;
    ADD_FAILURE() << path << ": " << a.dump().substr(0, 200) << " vs " << b.dump().substr(0, 200);
    return;
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) {
        ++*failures;
        ADD_FAILURE() << path << ": no field " << it.key();
        continue;
      }
      ExpectSameJson(it.value(), b.at(it.key()), path + "." + it.key(), failures);
    }
  } else if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i) {
      ExpectSameJson(a[i], b[i], path + "[" + std::to_string(i) + "]", failures);
    }
  } else if (a != b) {
    ++*failures;
    ADD_FAILURE() << path << ": " << a << " vs " << b;
  }
}

TEST_F(McapEncodingsTest, InspectJsonlGivesTheMessagesOfTheRos2Recording) {
  std::vector<std::string> want;
  for (const char* mode : {"ros2", "jsonschema", "json", "protobuf"}) {
    SCOPED_TRACE(mode);
    if (std::string(mode) != "ros2") {
      ASSERT_NO_FATAL_FAILURE(Encode(mode, {"A"}));
    }
    const std::string out = dir_->Sub(std::string("A_") + mode + ".jsonl");
    const RunResult r = RunHeed(fmt::format("inspect -q {}/drive_A.mcap --jsonl {}",
                                            dir_->Sub(mode), out));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    std::istringstream in(ReadFile(out));
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    if (want.empty()) {
      want = lines;
      ASSERT_GT(want.size(), 1000u);
      continue;
    }
    ASSERT_EQ(lines.size(), want.size());
    int failures = 0;
    for (size_t i = 0; i < lines.size() && failures == 0; ++i) {
      ExpectSameJson(nlohmann::json::parse(want[i]), nlohmann::json::parse(lines[i]),
                     fmt::format("line {}", i + 1), &failures);
    }
    EXPECT_EQ(failures, 0);
  }
}

}  // namespace
}  // namespace heed::cli
