#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/io/drive_folder.h"
#include "heed/io/output_dir.h"
#include "heed/ingest/drive_recording.h"
#include "heed/sim/study.h"
#include "heed/sim/worlds.h"

namespace heed::cli {
namespace {
namespace fs = std::filesystem;

// The study written as folders into a hidden staging folder inside OUT, then each drive as a
// recording OUT/drive_X.bag|.mcap with its keys in OUT/drive_X.yaml (M10), the sites and the
// truth moved beside them and OUT/topics.yaml that reads them.
using FolderStudyWriter = std::function<Result<sim::StudySummary>(const std::string& out)>;
Result<sim::StudySummary> WriteStudyAsRecordings(const std::string& out_dir,
                                                 const FolderStudyWriter& write_folders,
                                                 ingest::RecordingFormat format, bool quiet) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", out_dir, ec.message()));
  const fs::path stage = fs::path(out_dir) / fmt::format(".simulate-{}", getpid());
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } cleanup{stage};
  auto s = write_folders(stage.string());
  if (!s) return s.status();
  sim::StudySummary out = *s;
  out.drive_dirs.clear();
  const char* ext = format == ingest::RecordingFormat::kBag ? ".bag" : ".mcap";
  ingest::DriveRecordingOptions ro;
  ro.format = format;
  for (const std::string& dir : s->drive_dirs) {
    auto drive = io::ReadDriveFolder(dir);
    if (!drive) return drive.status();
    const std::string stem = fs::path(dir).filename().string();
    const std::string path = (fs::path(out_dir) / (stem + ext)).string();
    auto w = ingest::WriteDriveRecording(*drive, path, ro);
    if (!w) return w.status();
    fs::copy_file(fs::path(dir) / "drive.yaml", fs::path(out_dir) / (stem + ".yaml"),
                  fs::copy_options::overwrite_existing, ec);
    if (ec) return IoError(fmt::format("{}: cannot write ({})", stem + ".yaml", ec.message()));
    if (!quiet) {
      fmt::print(stderr, "wrote {} ({} messages, {:.1f} MiB)\n", path, w->messages,
                 static_cast<double>(w->bytes) / (1024.0 * 1024.0));
    }
    out.drive_dirs.push_back(path);
  }
  for (const char* f : {"sites.geojson", "truth.csv"}) {
    fs::rename(stage / f, fs::path(out_dir) / f, ec);
    if (ec) return IoError(fmt::format("{}: cannot move into place ({})", f, ec.message()));
  }
  if (fs::exists(stage / "world.txt")) {  // --world: what was drawn
    fs::rename(stage / "world.txt", fs::path(out_dir) / "world.txt", ec);
    if (ec) return IoError(fmt::format("world.txt: cannot move into place ({})", ec.message()));
  }
  out.sites_path = (fs::path(out_dir) / "sites.geojson").string();
  out.truth_path = (fs::path(out_dir) / "truth.csv").string();
  HEED_RETURN_IF_ERROR(io::WriteFileAtomically((fs::path(out_dir) / "topics.yaml").string(),
                                               ingest::DriveRecordingTopicMap()));
  return out;
}

// --world-set NAME=VALUE: replaces drawn parameters of a world (stress variants of a family).
Status SetWorldParams(const std::vector<std::string>& sets, sim::WorldParams* w) {
  const std::map<std::string, double*> fields = {{"head_noise_deg", &w->head_noise_deg},
                                                 {"head_hz", &w->head_hz},
                                                 {"outlier_rate", &w->outlier_rate},
                                                 {"low_confidence_rate", &w->low_confidence_rate},
                                                 {"gap_rate_per_s", &w->gap_rate_per_s},
                                                 {"p_detect", &w->p_detect},
                                                 {"clutter_per_scan", &w->clutter_per_scan},
                                                 {"head_gain", &w->head_gain},
                                                 {"head_lag_s", &w->head_lag_s},
                                                 {"eye_offset_m", &w->eye_offset_m},
                                                 {"position_noise_m", &w->position_noise_m},
                                                 {"perception_hz", &w->perception_hz},
                                                 {"parked_density", &w->parked_density},
                                                 {"traffic_headway_s", &w->traffic_headway_s},
                                                 {"p_lead", &w->p_lead},
                                                 {"v_max_mps", &w->v_max_mps}};
  const std::map<std::string, int*> counts = {{"pedestrians", &w->pedestrians},
                                              {"crossers_max", &w->crossers_max},
                                              {"cyclists_max", &w->cyclists_max}};
  for (const std::string& kv : sets) {
    const size_t eq = kv.find('=');
    const std::string name = kv.substr(0, eq);
    const auto it = fields.find(name);
    const auto ic = counts.find(name);
    char* end = nullptr;
    const double v = eq == std::string::npos ? 0.0 : std::strtod(kv.c_str() + eq + 1, &end);
    if ((it == fields.end() && ic == counts.end()) || end == nullptr || *end != '\0' ||
        end == kv.c_str() + eq + 1 || !std::isfinite(v) || v < 0 ||
        (ic != counts.end() && (v != std::floor(v) || v > 1000))) {
      return InvalidInput(
          fmt::format("--world-set '{}': expected NAME=VALUE (VALUE >= 0, a whole "
                      "number for a count) with a NAME listed in --help",
                      kv));
    }
    if (it != fields.end()) {
      *it->second = v;
    } else {
      *ic->second = static_cast<int>(v);
    }
  }
  return {};
}

}  // namespace

void RegisterSimulate(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string out;
    uint64_t seed = 1;
    double hours = 0.0;
    bool hard = false;
    bool quiet = false;
    std::string world;
    std::string format = "folder";
    double ego_hz = 10.0;
    std::vector<std::string> world_set;  // NAME=VALUE overrides of the drawn world
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Simulate the paper's study as drive folders: 7 drivers (A-G), 25 laps through a T-junction\n"
      "site, head pose at 30 Hz and perception at 10 Hz, with the truth per lap in truth.csv.");
  sub->add_option("--out", args->out, "Output folder (drive_<driver>/, sites.geojson, truth.csv)")
      ->required();
  sub->add_option("--seed", args->seed, "Random seed (the output is deterministic per seed)")
      ->capture_default_str();
  sub->add_option("--hours", args->hours,
                  "Instead of the study: one driver ('L') driving laps for this many hours")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--hard", args->hard,
                "Low laps draw hard behaviours: daydreaming forward, phone glances, one-side "
                "checks, looking away");
  sub->add_option(
      "--world", args->world,
      "Instead of the paper's study: a study drawn from a world family (site, traffic,\n"
      "perception, head-pose noise, driver behaviours): junction, crossroads,\n"
      "roundabout, crossing, harsh, sparse, arterial. Writes world.txt with what was\n"
      "drawn");
  sub->add_option(
         "--format", args->format,
         "folder: drive folders; bag / mcap: each drive as a ROS 1 bag / ROS 2 MCAP "
         "recording (drive_X.bag + drive_X.yaml) with OUT/topics.yaml (docs/method.md M10)")
      ->check(CLI::IsMember({"folder", "bag", "mcap"}))
      ->capture_default_str();
  CLI::Option* ego_hz =
      sub->add_option(
             "--ego-hz", args->ego_hz,
             "Odometry rate (ego.csv rows, /odom messages), Hz: at most 100 (the simulation "
             "step); not with --world")
          ->check(CLI::Range(0.01, 100.0))
          ->capture_default_str();
  CLI::Option* world_set = sub->add_option(
      "--world-set", args->world_set,
      "With --world: NAME=VALUE replaces one drawn parameter (repeatable), to stress a\n"
      "family: head_noise_deg, head_hz, outlier_rate, low_confidence_rate,\n"
      "gap_rate_per_s, p_detect, clutter_per_scan, head_gain, head_lag_s, eye_offset_m,\n"
      "position_noise_m, perception_hz; traffic (changes the road users drawn):\n"
      "parked_density, traffic_headway_s, p_lead, v_max_mps, pedestrians, crossers_max,\n"
      "cyclists_max");
  sub->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  ctx.runs.emplace_back(sub, [args, ego_hz, world_set]() {
    sim::StudyOptions o;
    o.seed = args->seed;
    o.hard = args->hard;
    o.ego_rate_hz = args->ego_hz;
    if (!args->world.empty() && ego_hz->count() > 0) {
      return ReportError(InvalidInput("--ego-hz applies to the study and --hours, not --world"));
    }
    if (args->world.empty() && world_set->count() > 0) {
      return ReportError(InvalidInput("--world-set applies to --world only"));
    }
    if (args->hours > 0) {
      o.drivers = sim::LongDrivePlan(args->hours, args->seed);
      o.max_drive_s = args->hours * 3600.0;
    }
    const bool quiet = args->quiet;
    auto progress = [quiet](size_t done, size_t total) {
      if (!quiet && (done == total || done % 5 == 0)) {
        fmt::print(stderr, "simulated {}/{} laps\n", done, total);
      }
    };
    const FolderStudyWriter write_folders =
        [&](const std::string& out) -> Result<sim::StudySummary> {
      if (args->world.empty()) return sim::WriteStudy(out, o, progress);
      auto w = sim::DrawWorld(args->world, args->seed);
      if (!w) return w.status();
      if (Status st = SetWorldParams(args->world_set, &*w); !st.ok()) return st;
      return sim::WriteWorldStudy(out, *w, args->seed, progress);
    };
    auto s = args->format == "folder"
                 ? write_folders(args->out)
                 : WriteStudyAsRecordings(args->out, write_folders,
                                          args->format == "bag" ? ingest::RecordingFormat::kBag
                                                                : ingest::RecordingFormat::kMcap,
                                          quiet);
    if (!s) return ReportError(s.status());
    if (!quiet) {
      fmt::print(
          "simulated {} drive(s), {} laps, {:.1f} min of driving: {} head rows, {} "
          "detections\nfiles in {} (sites: {}, truth: {})\n",
          s->drives, s->laps, s->driven_s / 60.0, s->head_rows, s->object_rows, args->out,
          s->sites_path, s->truth_path);
    }
    return 0;
  });
}

}  // namespace heed::cli
