// What the live monitor replays (M11): a drive folder streamed, or a recording in memory.
#include <fmt/format.h>

#include <filesystem>

#include "heed/io/drive_folder.h"
#include "heed/pipeline/pipeline.h"

namespace heed::pipeline {

Result<ReplaySource> OpenReplaySource(const std::string& path, const StudyInputs& study) {
  ReplaySource out;
  out.path = path;
  if (IsRecordingInput(path)) {
    auto d = ReadRecordingInput(path, study, Roles::kAll);
    if (!d) return d.status();
    out.eye_point_m = d->drive.meta.eye_point_m;
    out.warnings = std::move(d->warnings);
    out.drive = std::move(d->drive);
    return out;
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) {
    return InvalidInput(fmt::format("{}: no such drive folder", path));
  }
  auto meta = io::ReadDriveMeta(path);
  if (!meta) return meta.status();
  out.eye_point_m = meta->eye_point_m;
  return out;
}

Vec2 LiveEyePoint(const ingest::TopicMap& map) {
  return map.defaults.eye_point_m.value_or(DriveMeta{}.eye_point_m);
}

Result<monitor::ReplaySummary> Replay(const ReplaySource& source,
                                      const monitor::MonitorOptions& options,
                                      const std::vector<Site>& sites,
                                      const monitor::ReplayOptions& replay,
                                      const monitor::EventSink& sink,
                                      const monitor::StateHook& hook) {
  if (!source.drive) return monitor::ReplayDrive(source.path, options, sites, replay, sink, hook);
  monitor::DriveItems items(*source.drive);
  auto s = monitor::Replay(items, options, sites, source.eye_point_m, replay, sink, hook);
  if (!s) return s.status().WithContext(source.path);
  return s;
}

}  // namespace heed::pipeline
