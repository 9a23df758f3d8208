// Recording -> drive (to_drive.h): the roles' readers (head_reader, ego_reader,
// objects_reader) over one pass of the recording, and the drive keys beside it.
#include "heed/ingest/to_drive.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "heed/ingest/transform.h"
#include "heed/io/drive_folder.h"
#include "src/ingest/ego_reader.h"
#include "src/ingest/head_reader.h"
#include "src/ingest/objects_reader.h"
#include "src/ingest/sources.h"

namespace heed::ingest {
namespace fs = std::filesystem;

std::string ToDriveOptions::Validate() const {
  for (const auto& c : tracker.classes) {
    if (std::string e = c.Validate(); !e.empty()) return "tracker: " + e;
  }
  return {};
}

Result<RecordingDrive> ToDrive(recording::Recording& rec, const TopicMap& map,
                               const ToDriveOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("recording options: " + e);
  }
  RecordingDrive result;
  result.drive.source = rec.path();
  for (const auto& w : rec.warnings()) result.warnings.push_back(rec.path() + ": " + w);
  uint64_t total_messages = 0;
  for (const auto& t : rec.topics()) total_messages += t.message_count;
  if (total_messages == 0) {
    return InvalidInput(fmt::format("{}: the recording has no messages", rec.path()));
  }
  // The roles' readers register their topics in `sources`, in the order head, ego, objects;
  // the transforms of /tf and /tf_static are shared by the ego and the objects' lidar.
  internal::Sources sources(rec);
  TransformBuffer tf;
  internal::HeadReader head(map, &sources, &result.drive.head);
  internal::EgoReader ego(map, &sources, &tf, &result.drive.ego);
  internal::ObjectsReader objects(map, options.tracker, &sources, &tf);
  result.has_head = map.head.named();
  result.has_ego = map.ego.named();
  result.has_objects = map.objects.named();
  if (result.has_head) HEED_RETURN_IF_ERROR(head.Open());
  if (result.has_ego) HEED_RETURN_IF_ERROR(ego.Open());
  if (result.has_objects) HEED_RETURN_IF_ERROR(objects.Open());

  auto read = sources.ReadAll(map.path, options.progress);
  if (!read) return read.status();
  result.messages = *read;
  for (const auto& w : rec.warnings()) {
    const std::string line = rec.path() + ": " + w;
    if (std::find(result.warnings.begin(), result.warnings.end(), line) == result.warnings.end()) {
      result.warnings.push_back(line);
    }
  }
  for (const auto& s : sources.all()) {
    if (s->index == 0 && s->role != "ego.pose static" && s->role != "objects static") {
      return InvalidInput(
          fmt::format("{}: topic {} ({}) has no messages", rec.path(), s->topic_name, s->role));
    }
  }
  if (result.has_head) HEED_RETURN_IF_ERROR(head.Finish());
  if (result.has_ego) HEED_RETURN_IF_ERROR(ego.Finish());
  if (result.has_objects) HEED_RETURN_IF_ERROR(objects.Finish(&result.drive));
  return result;
}

Result<DriveMeta> ReadRecordingMeta(const std::string& path, const DriveDefaults& defaults) {
  std::error_code ec;
  fs::path p(path);
  while (p.has_filename() == false && p.has_parent_path() && p != p.root_path()) {
    p = p.parent_path();  // "run/" -> "run"
  }
  const bool folder = fs::is_directory(p, ec);
  const std::string stem = folder ? p.filename().string() : p.stem().string();
  const fs::path yaml = folder ? p / "drive.yaml" : p.parent_path() / (stem + ".yaml");
  DriveMeta meta;
  meta.drive = defaults.drive.value_or(stem);
  meta.driver = defaults.driver.value_or(meta.driver);
  if (defaults.eye_point_m) meta.eye_point_m = *defaults.eye_point_m;
  if (defaults.laps) meta.laps = *defaults.laps;
  if (!fs::exists(yaml, ec)) return meta;
  // Read once: the file's own keys replace the map's defaults, the others stay.
  io::DriveYamlKeys keys;
  auto own = io::ReadDriveYaml(yaml.string(), stem, &keys);
  if (!own) return own.status();
  if (keys.drive) meta.drive = own->drive;
  if (keys.driver) meta.driver = own->driver;
  if (keys.eye_point_m) meta.eye_point_m = own->eye_point_m;
  if (keys.laps) meta.laps = own->laps;
  return meta;
}

Result<RecordingDrive> ReadRecordingDrive(const std::string& path, const TopicMap& map,
                                          const ToDriveOptions& options) {
  auto meta = ReadRecordingMeta(path, map.defaults);
  if (!meta) return meta.status();
  auto rec = recording::OpenRecording(path, options.mcap, options.bag);
  if (!rec) return rec.status();
  auto d = ToDrive(**rec, map, options);
  if (!d) return d.status();
  d->drive.meta = std::move(*meta);
  return d;
}

}  // namespace heed::ingest
