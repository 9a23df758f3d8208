// The one way in (issue #26): every input of a study (a drive folder, a ROS 1 bag, an MCAP file,
// a rosbag2 folder) turned into a drive, and a drive into its cases (docs/method.md M2-M8, M10).
// `heed analyze`, `report`, `monitor` and `ingest` call these and keep only their arguments and
// outputs; the fleet (issue #21) maps AnalyzeInput over workers and runs ClassifyStudy +
// AnalysisFiles on the client, which gives `heed analyze`'s files byte for byte.
//
// `heed analyze`'s AnalysisOptions are the defaults with its flags applied: kmeans.seed = --seed
// (0), keep_detections = --detections, method = --method, gaze.* = --fv-half-deg etc. Give the
// same ones to AnalyzeInput, ClassifyStudy and AnalysisFiles to get its files byte for byte.
//
// Plain values and Result<> only (no CLI, nothing printed except the optional progress lines on
// stderr), so that a Python binding can expose them as they are.
//
// Recordings whose topic map names `head.images` need the image head-pose stage
// (ingest::SetImageHeadFactory, heed/recording/image_head.h). The pipeline does not load it:
// the caller installs it before opening such a recording (the CLI loads the vision plugin,
// cli::InstallImageHeadIfNeeded); without it reading the recording fails with one error line.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "heed/attention/analysis.h"
#include "heed/attention/cascade.h"
#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/monitor/replay.h"
#include "heed/ingest/to_drive.h"
#include "heed/ingest/topic_map.h"
#include "heed/report/tables.h"

namespace heed::pipeline {

// What every input of a study shares.
struct InputOptions {
  std::string topics_path;  // topic map YAML (M10); required when any input is a recording
  // Read the topic map even when no input looks like a recording (ingest; a live ROS source
  // with no inputs); otherwise a study of drive folders leaves topics_path unread.
  bool require_topics = false;
  std::string sites_path;   // sites GeoJSON (map frame); empty: each lap one case at site 'all'
  bool progress = false;    // progress lines on stderr ("[i/n] reading ..." and messages read)
  std::string command = "analyze";  // progress lines read "heed COMMAND: ..."
  // The recording readers' limits (--max-chunk-mib, --max-record-mib).
  recording::McapReaderOptions mcap;
  recording::BagReaderOptions bag;
  std::string Validate() const;
};

// The files an InputOptions names, read once for the whole study.
struct StudyInputs {
  InputOptions options;
  std::optional<ingest::TopicMap> topics;  // read when topics_path is given
  std::vector<Site> sites;                    // empty: site 'all'
};

// True when `path` is a recording (.bag, .mcap, rosbag2 folder) rather than a drive folder.
bool IsRecordingInput(const std::string& path);

// Reads the sites, and the topic map when a recording is among `inputs` (or require_topics).
// Needed but no topics_path: "COMMAND: recordings need --topics FILE (the topic map, ...)".
Result<StudyInputs> ReadStudyInputs(const InputOptions& options,
                                    const std::vector<std::string>& inputs);

// Which roles a recording must have.
enum class Roles {
  kAll,    // head, ego and objects (analysis, monitor, report)
  kNamed,  // those the topic map names (ingest)
};

// A recording read into memory with the study's topic map (progress as options.progress).
// kAll and a role missing: "TOPICS: names no head role (analyzing PATH needs head, ego and
// objects)".
Result<ingest::RecordingDrive> ReadRecordingInput(const std::string& path,
                                                     const StudyInputs& study,
                                                     Roles roles = Roles::kAll);

// Any input -> its drive in memory (a drive folder read whole, a recording with the topic map).
struct OpenedDrive {
  Drive drive;
  std::vector<std::string> warnings;  // the recording's own, prefixed with its path
};
Result<OpenedDrive> OpenDrive(const std::string& path, const StudyInputs& study);

// Any input -> its cases and metrics (M3-M7): a drive folder streamed (head.csv and
// objects.csv never held whole, on all cores), a recording read into memory.
struct AnalyzedInput {
  std::string path;  // the input as given (for messages)
  attention::DriveAnalysis analysis;
  std::vector<std::string> warnings;  // the recording's own, prefixed with its path
};
Result<AnalyzedInput> AnalyzeInput(const std::string& path, const StudyInputs& study,
                                   const attention::AnalysisOptions& options);

// What `heed analyze` computes for a study.
struct StudyResult {
  std::vector<attention::DriveSummary> drives;  // in input order
  std::vector<attention::CaseResult> cases;     // drive after drive, in input order
  attention::StudyClassification classification;
  report::DriverTable drivers;
  std::vector<std::string> warnings;  // per input (recording warnings, unknown classes), sites
};

// The analysed inputs (in input order) -> the study (M8): drive names unique ("PATH: drive name
// 'X' is used by another drive folder ..."), every site matching some case, the cascade fitted
// (or `model` applied when not null) and the drivers' table.
Result<StudyResult> ClassifyStudy(std::vector<AnalyzedInput> inputs, const StudyInputs& study,
                                  const attention::AnalysisOptions& options,
                                  const attention::CascadeModel* model);

// AnalyzeInput on each input in order, then ClassifyStudy: the first error stops it (as
// `heed analyze`, a duplicate drive name before the next input is read). The caller installs
// the image head-pose stage first when study.topics names head.images.
Result<StudyResult> AnalyzeStudy(const std::vector<std::string>& inputs, const StudyInputs& study,
                                 const attention::AnalysisOptions& options,
                                 const attention::CascadeModel* model);
// The same, reading the study's inputs first (ReadStudyInputs).
Result<StudyResult> AnalyzeStudy(const std::vector<std::string>& inputs,
                                 const InputOptions& input_options,
                                 const attention::AnalysisOptions& options,
                                 const attention::CascadeModel* model);

// The files `heed analyze` writes into OUT_DIR, as {name, content}: cases.csv, drivers.csv,
// model.json, detections.csv (options.keep_detections), cases_evidence.csv and
// objects_attention.csv (Method::kHeed), analysis.json (the inputs as absolute paths, so that
// `heed report` finds them again; `model_path` as given, "" when the model was fitted).
std::vector<std::pair<std::string, std::string>> AnalysisFiles(
    const StudyResult& result, const std::vector<std::string>& inputs,
    const InputOptions& input_options, const attention::AnalysisOptions& options,
    const std::string& model_path);

// `heed ingest`: each recording read with the roles its topic map names, drive names unique
// ("PATH: drive name 'X' is used by another recording ...").
struct IngestResult {
  std::vector<ingest::RecordingDrive> drives;  // in input order
};
Result<IngestResult> IngestRecordings(const std::vector<std::string>& recordings,
                                      const StudyInputs& study);
// The drive folder (M2) of drive `i` as {relative path, content}: the folder itself when there
// is one drive, under "<drive>/" when there are several (made one drive at a time, as each is
// written, so that the text of all drives is never held at once).
std::vector<std::pair<std::string, std::string>> IngestFiles(const IngestResult& ingest, size_t i);

// What `heed monitor` replays (M11): a drive folder (streamed from disk) or a recording (read
// into memory), with the eye point its drive keys give.
struct ReplaySource {
  std::string path;
  std::optional<Drive> drive;  // a recording's drive; empty: the folder `path`, streamed
  Vec2 eye_point_m;
  std::vector<std::string> warnings;
};
// "PATH: no such drive folder" when `path` is neither a recording nor a folder.
Result<ReplaySource> OpenReplaySource(const std::string& path, const StudyInputs& study);
// The eye point of a live drive: the topic map's default, else DriveMeta's.
Vec2 LiveEyePoint(const ingest::TopicMap& map);
// Replays the source in time order into a monitor (monitor::Replay / ReplayDrive).
Result<monitor::ReplaySummary> Replay(const ReplaySource& source,
                                      const monitor::MonitorOptions& options,
                                      const std::vector<Site>& sites,
                                      const monitor::ReplayOptions& replay,
                                      const monitor::EventSink& sink,
                                      const monitor::StateHook& hook = {});

// HEED_TIMING=1 in the environment: "timing: MS ms  WHAT" on stderr, MS since the process
// started (the stages of `heed analyze`, for benchmarks); nothing otherwise.
void TimingStage(const char* what);

}  // namespace heed::pipeline
