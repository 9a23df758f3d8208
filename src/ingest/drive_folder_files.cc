// DriveFolderFiles (to_drive.h): a recording's drive as drive-folder files (M2) through io's one
// drive-folder writer, every number the shortest text that reads back to the same double.
#include "heed/ingest/to_drive.h"
#include "heed/io/drive_folder_writer.h"

namespace heed::ingest {

std::vector<std::pair<std::string, std::string>> DriveFolderFiles(const RecordingDrive& d) {
  return io::DriveFolderFiles(d.drive, io::DriveFolderFormat::Exact(),
                              {.head = d.has_head, .objects = d.has_objects, .ego = d.has_ego});
}

}  // namespace heed::ingest
