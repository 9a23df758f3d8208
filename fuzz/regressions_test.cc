// Every input under fuzz/regressions/TARGET/ (crashes and failed checks the fuzz targets found,
// fixed since) fed to that target's parser in the ordinary test build: each gives a clear
// error naming its file, or a result, never a crash. Under the asan preset this is the same
// check as the fuzz target's.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "heed/headpose/pose.h"
#include "heed/io/boxes.h"
#include "heed/core/csv_parts.h"
#include "heed/io/drive_folder.h"
#include "heed/io/kitti.h"
#include "heed/io/model_json.h"
#include "heed/recording/bag.h"
#include "heed/recording/mcap.h"
#include "heed/ingest/topic_map.h"
#include "heed/tracking/config.h"
#include "src/testing/test_util.h"

namespace heed {
namespace {
namespace fs = std::filesystem;

// Opens and reads every message of a recording: the first error.
Status ReadRecording(Result<std::unique_ptr<recording::Recording>> rec) {
  if (!rec.ok()) return rec.status();
  return (*rec)->Read({}, [](const recording::RawMessage&) { return Status::Ok(); }).status();
}

// The parser of each target on the file at `path` (the regression input): its status.
const std::map<std::string, std::function<Status(const std::string&)>>& Parsers() {
  static const std::map<std::string, std::function<Status(const std::string&)>> kParsers = {
      {"head_csv", [](const std::string& p) { return io::ReadHeadCsv(p).status(); }},
      {"objects_csv",
       [](const std::string& p) {
         size_t unknown = 0;
         return io::ReadObjectsCsv(p, &unknown).status();
       }},
      {"ego_csv", [](const std::string& p) { return io::ReadEgoCsv(p).status(); }},
      {"drive_yaml", [](const std::string& p) { return io::ReadDriveYaml(p, "r").status(); }},
      {"sites_geojson", [](const std::string& p) { return io::ReadSitesGeoJson(p).status(); }},
      {"model_json", [](const std::string& p) { return io::ReadModelJson(p).status(); }},
      {"tracker_yaml",
       [](const std::string& p) { return tracking::LoadTrackerConfig(p).status(); }},
      {"boxes_csv", [](const std::string& p) { return io::ReadBoxesCsv(p).status(); }},
      {"kitti_calib", [](const std::string& p) { return io::ReadKittiCalib(p).status(); }},
      {"kitti_labels", [](const std::string& p) { return io::ReadKittiLabels(p).status(); }},
      {"kitti_velodyne", [](const std::string& p) { return io::ReadKittiVelodyne(p).status(); }},
      {"face_model", [](const std::string& p) { return headpose::LoadFaceModel(p).status(); }},
      {"ros1_bag", [](const std::string& p) { return ReadRecording(recording::OpenRosBag(p)); }},
      {"mcap", [](const std::string& p) { return ReadRecording(recording::OpenMcap(p)); }},
      {"topic_map",
       [](const std::string& p) { return ingest::ReadTopicMap(p).status(); }},
  };
  return kParsers;
}

TEST(FuzzRegressions, EveryFoundInputGivesAClearErrorOrAResult) {
  const fs::path root = fs::path(HEED_SOURCE_DIR) / "fuzz" / "regressions";
  ASSERT_TRUE(fs::is_directory(root)) << root << " is missing";
  size_t inputs = 0;
  for (const auto& target : fs::directory_iterator(root)) {
    const std::string name = target.path().filename().string();
    const auto it = Parsers().find(name);
    ASSERT_NE(it, Parsers().end()) << "no parser for the regressions of " << name;
    for (const auto& f : fs::directory_iterator(target.path())) {
      ++inputs;
      const std::string path = f.path().string();
      const Status st = it->second(path);
      if (!st.ok()) {
        EXPECT_NE(st.message().find(path), std::string::npos) << name << ": " << st.message();
        EXPECT_EQ(st.message().find('\n'), std::string::npos) << name << ": " << st.message();
      }
    }
  }
  EXPECT_GT(inputs, 0u) << "no regression inputs under " << root;
}

// The streaming CSV readers split a file into parts parsed on threads; whatever the split, the
// error is the first in file order. Found by head_csv_fuzz / objects_csv_fuzz: with a later
// part's first row out of time order and a bad number further into that part, the part's own
// error was reported instead of the order error before it.
TEST(FuzzRegressions, StreamingReadersGiveTheFirstErrorWhateverTheParts) {
  const fs::path root = fs::path(HEED_SOURCE_DIR) / "fuzz" / "regressions";
  const size_t saved = csv_internal::min_part_bytes;
  csv_internal::min_part_bytes = 16;  // every input split
  size_t inputs = 0;
  for (const char* name : {"head_csv", "objects_csv"}) {
    ASSERT_TRUE(fs::is_directory(root / name)) << root / name << " is missing";
    for (const auto& f : fs::directory_iterator(root / name)) {
      ++inputs;
      const std::string path = f.path().string();
      std::vector<std::string> messages;
      for (size_t parts : {1, 2, 3, 4}) {
        const Status st =
            std::string(name) == "head_csv"
                ? io::StreamHeadCsv(path, parts, [](size_t, const HeadSample&, uint32_t) {})
                      .status()
                : io::StreamObjectsCsv(path, parts, [](size_t, const Detection&, uint32_t) {})
                      .status();
        messages.push_back(st.message());
      }
      for (size_t i = 1; i < messages.size(); ++i) {
        EXPECT_EQ(messages[i], messages[0]) << path << " read in " << i + 1 << " parts";
      }
    }
  }
  csv_internal::min_part_bytes = saved;
  EXPECT_GE(inputs, 2u);
}

}  // namespace
}  // namespace heed
