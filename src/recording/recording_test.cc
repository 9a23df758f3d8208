#include "heed/recording/recording.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace heed::recording {
namespace {

TEST(IsRecordingPath, FilesByExtensionFoldersByContent) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "heed_is_recording_path";
  fs::remove_all(dir);
  fs::create_directories(dir / "drive");
  fs::create_directories(dir / "ros2");
  fs::create_directories(dir / "empty");
  std::ofstream(dir / "drive" / "head.csv") << "t,yaw_deg\n";
  std::ofstream(dir / "ros2" / "metadata.yaml") << "rosbag2_bagfile_information: {}\n";
  std::ofstream(dir / "a.bag") << "#ROSBAG V2.0\n";
  std::ofstream(dir / "b.mcap") << "x";
  std::ofstream(dir / "c.csv") << "x";
  EXPECT_TRUE(IsRecordingPath((dir / "a.bag").string()));
  EXPECT_TRUE(IsRecordingPath((dir / "b.mcap").string()));
  EXPECT_FALSE(IsRecordingPath((dir / "c.csv").string()));
  EXPECT_TRUE(IsRecordingPath((dir / "ros2").string()));
  EXPECT_FALSE(IsRecordingPath((dir / "drive").string()));
  EXPECT_FALSE(IsRecordingPath((dir / "empty").string()));
  EXPECT_FALSE(IsRecordingPath((dir / "missing").string()));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace heed::recording
