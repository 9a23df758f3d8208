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
  return OpenRecording(path, McapReaderOptions{}, BagReaderOptions{});
}

Result<std::unique_ptr<Recording>> OpenRecording(const std::string& path,
                                                 const McapReaderOptions& mcap,
                                                 const BagReaderOptions& bag) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) return IoError(path + ": no such file or folder");
  // A rosbag2 folder or a folder of .mcap files.
  if (fs::is_directory(st)) return OpenMcap(path, mcap);
  char head[16] = {};
  std::ifstream f(path, std::ios::binary);
  if (!f) return IoError(path + ": cannot open");
  f.read(head, sizeof(head));
  const std::string_view magic(head, static_cast<size_t>(f.gcount()));
  // The bag's version is checked by its reader.
  if (magic.starts_with("#ROSBAG V")) return OpenRosBag(path, bag);
  if (magic.starts_with(std::string_view("\x89MCAP0\r\n", 8))) return OpenMcap(path, mcap);
  if (magic.empty()) return InvalidInput(path + ": empty file");
  return InvalidInput(path +
                      ": not a recording (neither a ROS 1 bag \"#ROSBAG V2.0\" nor an MCAP file)");
}

}  // namespace heed::recording
