#include <filesystem>
#include <fstream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/tracking/vo_ma.h"

namespace heed::cli {

void RegisterEval(CLI::App& app, CommandContext& ctx) {
  CLI::App* eval = app.add_subcommand("eval", "Evaluations on reference scenarios and data");
  eval->require_subcommand(1);
  auto args = std::make_shared<tracking::VoMaOptions>();
  auto json_path = std::make_shared<std::string>();
  CLI::App* vo = eval->add_subcommand(
      "vo-ma",
      "The GM-PHD filter on the Vo & Ma (2006) scenario: Monte Carlo runs, mean OSPA (c = 100 m,\n"
      "p = 1), mean absolute cardinality error, filter time per scan.");
  vo->add_option("--runs", args->runs, "Monte Carlo runs")->capture_default_str();
  vo->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  vo->add_option("--json", *json_path, "Write the figures (and per-scan curves) as JSON");
  ctx.runs.emplace_back(vo, [args, json_path]() {
    if (const std::string e = args->Validate(); !e.empty()) {
      return ReportError(InvalidInput("eval vo-ma: " + e));
    }
    const tracking::VoMaSummary s = tracking::RunVoMa(*args);
    fmt::print("Vo-Ma scenario, {} runs: mean OSPA {:.2f} m (c = {:g}, p = {:g}), mean |cardinality "
               "error| {:.3f}, {:.1f} us per scan\n",
               args->runs, s.mean_ospa_m, args->ospa_c, args->ospa_p,
               s.mean_abs_cardinality_error, 1e6 * s.seconds_per_scan);
    if (!json_path->empty()) {
      nlohmann::json j = {{"runs", args->runs},
                          {"seed", args->seed},
                          {"ospa_c_m", args->ospa_c},
                          {"ospa_p", args->ospa_p},
                          {"mean_ospa_m", s.mean_ospa_m},
                          {"mean_abs_cardinality_error", s.mean_abs_cardinality_error},
                          {"seconds_per_scan", s.seconds_per_scan},
                          {"truth_cardinality", s.truth_cardinality},
                          {"mean_cardinality", s.mean_cardinality},
                          {"mean_ospa_per_scan", s.mean_ospa}};
      const std::string tmp = *json_path + ".tmp";
      std::ofstream out(tmp);
      out << j.dump(2) << "\n";
      out.close();
      std::error_code ec;
      if (!out || (std::filesystem::rename(tmp, *json_path, ec), ec)) {
        return ReportError(IoError(*json_path + ": write failed"));
      }
    }
    return 0;
  });
}

}  // namespace heed::cli
