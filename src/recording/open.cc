// OpenRecording (recording.h): dispatches by content to the ROS 1 bag or the MCAP reader.
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>

#include "heed/recording/bag.h"
#include "heed/recording/mcap.h"
#include "heed/recording/recording.h"

namespace heed::recording {

Result<std::unique_ptr<Recording>> OpenRecording(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return IoError(path + ": no such file or folder");
  if (fs::is_directory(st)) return OpenMcap(path);  // a rosbag2 folder or a folder of .mcap
  char head[16] = {};
  std::ifstream f(path, std::ios::binary);
  if (!f) return IoError(path + ": cannot open");
  f.read(head, sizeof(head));
  const std::string_view magic(head, static_cast<size_t>(f.gcount()));
  if (magic.starts_with("#ROSBAG V")) return OpenRosBag(path);  // the version is checked there
  if (magic.starts_with(std::string_view("\x89MCAP0\r\n", 8))) return OpenMcap(path);
  if (magic.empty()) return InvalidInput(path + ": empty file");
  return InvalidInput(path +
                      ": not a recording (neither a ROS 1 bag \"#ROSBAG V2.0\" nor an MCAP file)");
}

}  // namespace heed::recording
