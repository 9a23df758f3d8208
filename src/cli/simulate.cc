#include <memory>

#include <fmt/format.h>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/sim/study.h"
#include "heed/sim/worlds.h"

namespace heed::cli {

void RegisterSimulate(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string out;
    uint64_t seed = 1;
    double hours = 0.0;
    bool hard = false;
    bool quiet = false;
    std::string world;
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
  sub->add_option("--world", args->world,
                  "Instead of the paper's study: a study drawn from a world family (site, traffic,\n"
                  "perception, head-pose noise, driver behaviours): junction, crossroads,\n"
                  "roundabout, crossing, harsh, sparse. Writes world.txt with what was drawn");
  sub->add_flag("-q,--quiet", args->quiet, "No progress on stderr");
  ctx.runs.emplace_back(sub, [args]() {
    sim::StudyOptions o;
    o.seed = args->seed;
    o.hard = args->hard;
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
    Result<sim::StudySummary> s = [&]() -> Result<sim::StudySummary> {
      if (args->world.empty()) return sim::WriteStudy(args->out, o, progress);
      auto w = sim::DrawWorld(args->world, args->seed);
      if (!w) return w.status();
      return sim::WriteWorldStudy(args->out, *w, args->seed, progress);
    }();
    if (!s) return ReportError(s.status());
    if (!quiet) {
      fmt::print("simulated {} drive(s), {} laps, {:.1f} min of driving: {} head rows, {} "
                 "detections\nfiles in {} (sites: {}, truth: {})\n",
                 s->drives, s->laps, s->driven_s / 60.0, s->head_rows, s->object_rows, args->out,
                 s->sites_path, s->truth_path);
    }
    return 0;
  });
}

}  // namespace heed::cli
