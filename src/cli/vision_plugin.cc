// Entry point of libheed_vision.so: the commands that need OpenCV and dlib (heed headpose,
// heed detect).
#include "heed/cli/commands.h"

extern "C" __attribute__((visibility("default"))) void heed_register_vision(
    CLI::App* app, heed::cli::CommandContext* ctx) {
  heed::cli::RegisterHeadpose(*app, *ctx);
  heed::cli::RegisterDetect(*app, *ctx);
}
