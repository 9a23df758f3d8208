// The pipeline's inputs: the study's topic map and sites, and any input opened as a drive.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>

#include "heed/io/drive_folder.h"
#include "heed/pipeline/pipeline.h"
#include "heed/recording/recording.h"
#include "heed/core/progress.h"

namespace heed::pipeline {

std::string InputOptions::Validate() const {
  if (command.empty()) return "command: empty (progress lines name it)";
  return {};
}

bool IsRecordingInput(const std::string& path) { return recording::IsRecordingPath(path); }

Result<StudyInputs> ReadStudyInputs(const InputOptions& options,
                                    const std::vector<std::string>& inputs) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("input options: " + e);
  }
  StudyInputs study;
  study.options = options;
  if (!options.sites_path.empty()) {
    auto s = io::ReadSitesGeoJson(options.sites_path);
    if (!s) return s.status();
    study.sites = std::move(*s);
  }
  // A study of drive folders leaves the topic map unread.
  if (options.require_topics || std::any_of(inputs.begin(), inputs.end(), IsRecordingInput)) {
    if (options.topics_path.empty()) {
      return InvalidInput(options.command +
                          ": recordings need --topics FILE (the topic map, docs/method.md M10)");
    }
    auto m = ingest::ReadTopicMap(options.topics_path);
    if (!m) return m.status();
    study.topics = std::move(*m);
  }
  return study;
}

Result<ingest::RecordingDrive> ReadRecordingInput(const std::string& path,
                                                     const StudyInputs& study, Roles roles) {
  if (!study.topics) {
    return InvalidInput(fmt::format(
        "{}: a recording needs --topics FILE (the topic map, docs/method.md M10)", path));
  }
  const ingest::TopicMap& map = *study.topics;
  if (roles == Roles::kAll) {
    std::string missing;
    if (!map.head.named()) missing += " head";
    if (!map.ego.named()) missing += " ego";
    if (!map.objects.named()) missing += " objects";
    if (!missing.empty()) {
      return InvalidInput(fmt::format("{}: names no{} role (analyzing {} needs head, ego and "
                                      "objects)",
                                      map.path, missing, path));
    }
  }
  ingest::ToDriveOptions options;
  options.mcap = study.options.mcap;
  options.bag = study.options.bag;
  if (study.options.progress) options.progress = StderrProgress(study.options.command, "messages");
  return ingest::ReadRecordingDrive(path, map, options);
}

Result<OpenedDrive> OpenDrive(const std::string& path, const StudyInputs& study) {
  OpenedDrive out;
  if (IsRecordingInput(path)) {
    auto d = ReadRecordingInput(path, study, Roles::kAll);
    if (!d) return d.status();
    out.drive = std::move(d->drive);
    out.warnings = std::move(d->warnings);
    return out;
  }
  auto d = io::ReadDriveFolder(path);
  if (!d) return d.status();
  out.drive = std::move(*d);
  return out;
}

Result<IngestResult> IngestRecordings(const std::vector<std::string>& recordings,
                                      const StudyInputs& study) {
  IngestResult out;
  std::set<std::string> names;
  for (const std::string& r : recordings) {
    auto d = ReadRecordingInput(r, study, Roles::kNamed);
    if (!d) return d.status();
    if (!names.insert(d->drive.meta.drive).second) {
      return InvalidInput(fmt::format(
          "{}: drive name '{}' is used by another recording (set 'drive' in its STEM.yaml)", r,
          d->drive.meta.drive));
    }
    out.drives.push_back(std::move(*d));
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> IngestFiles(const IngestResult& ingest,
                                                             size_t i) {
  const ingest::RecordingDrive& d = ingest.drives.at(i);
  const std::string sub = ingest.drives.size() == 1 ? "" : d.drive.meta.drive + "/";
  std::vector<std::pair<std::string, std::string>> files = ingest::DriveFolderFiles(d);
  for (auto& f : files) f.first = sub + f.first;
  return files;
}

}  // namespace heed::pipeline
