#include "heed/cli/cli.h"

#include <dlfcn.h>
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <climits>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <string>
#include <system_error>

#include "heed/cli/commands.h"
#include "heed/cli/recording.h"
#include "heed/ingest/image_head.h"
#include "heed/core/memory.h"

namespace heed::cli {

void RegisterFleet(CLI::App& app, CommandContext& ctx);  // fleet.cc (issue #21)

namespace {
// libheed_vision.so, loaded once for the life of the process.
Result<void*> OpenVisionPlugin() {
  static void* handle = nullptr;
  if (handle != nullptr) return handle;
  std::string path;
  if (const char* env = std::getenv("HEED_VISION_PLUGIN"); env != nullptr && *env != '\0') {
    path = env;
  } else {
    char exe[PATH_MAX] = {0};
    const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
    const std::filesystem::path dir =
        n > 0 ? std::filesystem::path(std::string(exe, static_cast<size_t>(n))).parent_path()
              : std::filesystem::path(".");
    path = (dir / "libheed_vision.so").string();
  }
  handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* e = dlerror();
    return IoError(
        path + ": cannot load the vision plugin (headpose, detect): " + (e ? e : "unknown error"));
  }
  return handle;
}

Status LoadVisionPlugin(CLI::App& app, CommandContext& ctx) {
  auto h = OpenVisionPlugin();
  if (!h) return h.status();
  void* handle = *h;
  const std::string path = "libheed_vision.so";
  using Register = void (*)(CLI::App*, CommandContext*);
  auto reg = reinterpret_cast<Register>(dlsym(handle, "heed_register_vision"));
  if (reg == nullptr) return IoError(path + ": not a heed vision plugin");
  reg(&app, &ctx);
  return {};  // the plugin stays loaded for the life of the process
}
}  // namespace

Status LoadImageHeadPlugin() {
  auto h = OpenVisionPlugin();
  if (!h) return h.status();
  using Get = ingest::ImageHeadFactory (*)();
  auto get = reinterpret_cast<Get>(dlsym(*h, "heed_image_head_factory"));
  if (get == nullptr) return IoError("libheed_vision.so: has no head-pose stage for images");
  ingest::SetImageHeadFactory(get());
  return {};
}

int RunCli(int argc, char** argv) {
  // A reader that closes a pipe early (`heed inspect R --jsonl - | head -1`) makes a write fail
  // with EPIPE, which ends the command quietly with exit 0, instead of SIGPIPE killing it.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{
      "heed: is the safety driver paying attention to the road users around the car?\n"
      "Fuses the driver's head pose with the vehicle's perception (docs/method.md)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "heed 0.1.0");
  CommandContext ctx;
  RegisterAnalyze(app, ctx);
  RegisterSimulate(app, ctx);
  RegisterDemo(app, ctx);
  RegisterReport(app, ctx);
  RegisterEval(app, ctx);
  RegisterTrack(app, ctx);
  RegisterLocalise(app, ctx);
  RegisterMonitor(app, ctx);
  RegisterInspect(app, ctx);
  RegisterIngest(app, ctx);
  RegisterFleet(app, ctx);
  // The commands that need OpenCV and dlib (headpose, detect) live in a plugin
  // (libheed_vision.so beside the executable) so that their ~250 shared libraries are loaded
  // only for them.
  const std::string first = argc > 1 ? argv[1] : "";
  if (first == "headpose" || first == "detect") {
    const Status st = LoadVisionPlugin(app, ctx);
    if (!st.ok()) return ReportError(st);
  } else {
    app.add_subcommand("headpose",
                       "Head pose from driver-camera images or video into head.csv; `eval`, `fit`\n"
                       "(see heed headpose --help)")
        ->allow_extras()
        ->prefix_command();
    app.add_subcommand("detect",
                       "2D detection boxes on camera images with a YOLO model you supply, into\n"
                       "BOXES.csv for `heed localise` (see heed detect --help)")
        ->allow_extras()
        ->prefix_command();
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are CLI11 "errors" with exit code 0: its own printing.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    // Every command-line mistake (unknown option, missing or non-existent argument, bad value)
    // is bad input: exit 2 (README) with one line, not CLI11's own codes (105, 106, ...).
    return CommandLineError(e.what());
  }
  // The heap set up for bulk data (core/memory.h), before any thread starts, where it was
  // measured to help (docs/benchmarks.md): analyze and demo with huge pages (1 h: 1 425 -> ~200
  // page faults); report with the malloc settings only (10 h: 1.45 -> 1.02 s; huge pages there
  // added 30 % peak memory for no time). Not the head-pose commands: their OpenCV threads ran
  // 15-20 % slower with one shared arena.
  const std::string command = argc > 1 ? argv[1] : "";
  if (command == "analyze" || command == "demo" || command == "report") {
    HeapOptions heap;
    heap.huge_pages = command != "report" && std::getenv("HEED_NO_HUGE_PAGES") == nullptr;
    PrepareHeap(heap);
  }
  for (const auto& run : ctx.runs) {
    if (!run.first->parsed() || !run.first->get_subcommands().empty()) continue;
    try {
      return run.second();
    } catch (const std::bad_alloc&) {
      // Over `ulimit -v` or out of memory: one line, not an abort (outputs are written to
      // temporaries that unwinding removes, so nothing half-written stays), exit 5.
      fmt::print(stderr, "heed: error: out of memory (the input needs more memory than this "
                         "process may use)\n");
      return static_cast<int>(ErrorCode::kResourceExhausted);
    } catch (const std::system_error& e) {
      // A summary printed to a pipe its reader closed: a quiet stop, as for the data.
      if (e.code() == std::errc::broken_pipe) return 0;
      // No thread could be started (the same limits): one line, not an abort.
      fmt::print(stderr, "heed: error: cannot start a thread ({}): the process may use too little "
                         "memory\n", e.what());
      return static_cast<int>(ErrorCode::kResourceExhausted);
    }
  }
  return 1;
}

}  // namespace heed::cli
