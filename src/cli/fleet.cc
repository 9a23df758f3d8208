// `heed fleet run|worker` (issue #21): the fleet driver is Python on Dask distributed
// (python/heed/fleet.py); this command runs it with Debian's /usr/bin/python3 and heed's package
// on PYTHONPATH: BUILD/python beside the heed binary (the module _heed and the package heed), or
// $HEED_PYTHONPATH. $HEED_PYTHON names another interpreter (one the module was built for).
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "heed/cli/commands.h"

namespace heed::cli {
namespace {

std::filesystem::path ExecutableDir() {
  char exe[PATH_MAX] = {0};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  if (n <= 0) return ".";
  return std::filesystem::path(std::string(exe, static_cast<size_t>(n))).parent_path();
}

int RunFleet(const std::vector<std::string>& args) {
  namespace fs = std::filesystem;
  const char* env_path = std::getenv("HEED_PYTHONPATH");
  const fs::path package_dir =
      env_path != nullptr && *env_path != '\0' ? fs::path(env_path) : ExecutableDir() / "python";
  std::error_code ec;
  if (!fs::exists(package_dir / "heed" / "fleet.py", ec)) {
    return ReportError(IoError(
        fmt::format("{}: heed's Python package is not there (build the _heed target, which needs "
                    "pybind11-dev and python3-dev, or set HEED_PYTHONPATH)",
                    (package_dir / "heed").string())));
  }
  const char* env_python = std::getenv("HEED_PYTHON");
  const std::string python =
      env_python != nullptr && *env_python != '\0' ? env_python : "/usr/bin/python3";
  if (access(python.c_str(), X_OK) != 0) {
    return ReportError(IoError(
        fmt::format("{}: no Python interpreter there (heed fleet needs Debian's python3 with "
                    "python3-distributed)",
                    python)));
  }
  std::string pythonpath = package_dir.string();
  if (const char* old = std::getenv("PYTHONPATH"); old != nullptr && *old != '\0') {
    pythonpath += std::string(":") + old;
  }
  setenv("PYTHONPATH", pythonpath.c_str(), 1);
  std::vector<std::string> argv_s = {python, "-m", "heed.fleet"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  execv(python.c_str(), argv.data());
  return ReportError(IoError(fmt::format("{}: cannot run it ({})", python, std::strerror(errno))));
}

}  // namespace

void RegisterFleet(CLI::App& app, CommandContext& ctx) {
  CLI::App* sub = app.add_subcommand(
      "fleet",
      "Many recordings on a Dask cluster (python3-distributed): `heed fleet run MANIFEST --out "
      "DIR\n[--scheduler tcp://HOST:PORT | --workers N] ...`, `heed fleet worker "
      "tcp://HOST:PORT` (see heed fleet --help)");
  sub->set_help_flag();  // --help goes to the Python driver
  sub->allow_extras()->prefix_command();
  ctx.runs.emplace_back(sub, [sub]() { return RunFleet(sub->remaining()); });
}

}  // namespace heed::cli
