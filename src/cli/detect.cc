// heed detect: a YOLO model the user supplies, on a folder of camera images -> BOXES.csv for
// `heed localise`. Lives in the vision plugin (OpenCV).
#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "heed/cli/commands.h"
#include "heed/core/drive.h"
#include "heed/io/output_dir.h"
#include "heed/perception/yolo.h"

namespace heed::cli {
namespace {

namespace fs = std::filesystem;

struct Image {
  std::string path;
  long long frame = 0;
};

// The images of `dir`, sorted by name; frame = the file name's number when every name is one
// (KITTI: 000042.png), else the position in that order.
Result<std::vector<Image>> ListImages(const std::string& dir) {
  if (!fs::is_directory(dir)) return IoError(dir + ": no such folder");
  static const std::set<std::string> kExt = {".png", ".jpg", ".jpeg", ".bmp", ".ppm", ".pgm"};
  std::vector<Image> images;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (e.is_regular_file() && kExt.contains(ext)) images.push_back({e.path().string(), 0});
  }
  if (images.empty()) return InvalidInput(dir + ": no images (.png, .jpg, .jpeg, .bmp, .ppm)");
  std::sort(images.begin(), images.end(),
            [](const Image& a, const Image& b) { return a.path < b.path; });
  bool numbered = true;
  for (Image& im : images) {
    const std::string stem = fs::path(im.path).stem().string();
    const auto [p, ec] = std::from_chars(stem.data(), stem.data() + stem.size(), im.frame);
    if (ec != std::errc() || p != stem.data() + stem.size() || im.frame < 0) numbered = false;
  }
  if (!numbered) {
    for (size_t i = 0; i < images.size(); ++i) images[i].frame = static_cast<long long>(i);
  } else {
    std::sort(images.begin(), images.end(),
              [](const Image& a, const Image& b) { return a.frame < b.frame; });
    for (size_t i = 1; i < images.size(); ++i) {
      if (images[i].frame == images[i - 1].frame) {
        return InvalidInput(fmt::format("{} and {}: both are frame {}", images[i - 1].path,
                                        images[i].path, images[i].frame));
      }
    }
  }
  return images;
}

// Class names by id: a Darknet-style .names file (one per line), or COCO's for the classes heed
// tracks (the rest are skipped).
Result<std::vector<std::string>> ClassNames(const std::string& path) {
  std::vector<std::string> names;
  if (path.empty()) {
    names.assign(8, "");
    names[0] = "person";
    names[1] = "bicycle";
    names[2] = "car";
    names[3] = "motorcycle";
    names[5] = "bus";
    names[7] = "truck";
    return names;
  }
  std::ifstream in(path);
  if (!in) return IoError(path + ": cannot open");
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    names.push_back(line);
  }
  if (names.empty()) return InvalidInput(path + ": no class names");
  return names;
}

}  // namespace

void RegisterDetect(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string images, out, names, layout = "v8";
    perception::YoloOptions yolo;
    double fps = 10.0;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "detect",
      "2D detection boxes on camera images with a YOLO model you supply (OpenCV DNN: a Darknet\n"
      ".cfg + .weights such as YOLOv4-tiny, or an ONNX export; heed ships no weights). Writes\n"
      "BOXES.csv (t,frame,class,x1,y1,x2,y2,score) for `heed localise`.");
  sub->add_option("images", args->images,
                  "Folder of images; frame = the file name's number (KITTI: 000042.png), else the "
                  "sorted order")
      ->required();
  sub->add_option("--out", args->out, "BOXES.csv to write (- : stdout)")->required();
  sub->add_option("--yolo-cfg", args->yolo.cfg_path, "Darknet .cfg (with --yolo-weights)");
  sub->add_option("--yolo-weights", args->yolo.weights_path, "Darknet .weights");
  sub->add_option("--yolo-onnx", args->yolo.onnx_path, "An ONNX export instead");
  sub->add_option("--yolo-layout", args->layout,
                  "ONNX output: v5 ([1, N, 5 + C]) or v8 ([1, 4 + C, N])")
      ->check(CLI::IsMember({"v5", "v8"}))
      ->capture_default_str();
  sub->add_option("--input-size", args->yolo.input_size, "Square network input, pixels")
      ->capture_default_str();
  sub->add_option("--score", args->yolo.score_threshold, "Keep boxes scoring at least this")
      ->capture_default_str();
  sub->add_option("--nms-iou", args->yolo.nms_iou, "Non-maximum suppression overlap")
      ->capture_default_str();
  sub->add_option("--names", args->names,
                  "Class names, one per line in class-id order (Darknet .names); default: COCO, "
                  "keeping person, bicycle, car, motorcycle, bus, truck");
  sub->add_option("--fps", args->fps, "Frame rate: t = frame / fps")->capture_default_str();
  sub->add_flag("-q,--quiet", args->quiet, "No progress or summary");
  ctx.runs.emplace_back(sub, [args]() {
    if (!(args->fps > 0) || !std::isfinite(args->fps)) {
      return ReportError(InvalidInput("--fps must be a positive number"));
    }
    args->yolo.onnx_layout =
        args->layout == "v5" ? perception::YoloLayout::kV5 : perception::YoloLayout::kV8;
    auto detector = perception::YoloDetector::Create(args->yolo);
    if (!detector) return ReportError(detector.status());
    auto names = ClassNames(args->names);
    if (!names) return ReportError(names.status());
    auto images = ListImages(args->images);
    if (!images) return ReportError(images.status());
    io::InputFiles inputs;
    for (const std::string* in : {&args->names, &args->yolo.cfg_path, &args->yolo.weights_path,
                                  &args->yolo.onnx_path}) {
      inputs.Add(*in);
    }
    for (const Image& im : *images) inputs.Add(im.path);
    if (const Status st = inputs.CheckOutput(args->out, "--out"); !st.ok()) return ReportError(st);
    auto progress = ProgressPrinter(args->quiet, "detect", "images");
    std::string out = "t,frame,class,x1,y1,x2,y2,score\n";
    size_t boxes = 0, skipped = 0;
    for (size_t i = 0; i < images->size(); ++i) {
      const Image& im = (*images)[i];
      const cv::Mat image = cv::imread(im.path, cv::IMREAD_COLOR);
      if (image.empty()) return ReportError(InvalidInput(im.path + ": cannot read the image"));
      for (const perception::Detection2D& d : (*detector)->Detect(image)) {
        const size_t id = static_cast<size_t>(d.class_id);
        if (!args->names.empty() && id >= names->size()) {
          return ReportError(
              InvalidInput(fmt::format("{}: class id {} but {} has {} names", im.path, d.class_id,
                                       args->names, names->size())));
        }
        if (id >= names->size() || (*names)[id].empty()) {
          ++skipped;
          continue;
        }
        out += fmt::format("{:.6f},{},{},{:.1f},{:.1f},{:.1f},{:.1f},{:.3f}\n",
                           static_cast<double>(im.frame) / args->fps, im.frame, (*names)[id], d.x1,
                           d.y1, d.x2, d.y2, d.score);
        ++boxes;
      }
      if (progress) progress(i + 1, images->size());
    }
    if (const Status st = io::WriteOutput(args->out, out); !st.ok()) return ReportError(st);
    if (!args->quiet) {
      std::FILE* const summary = SummaryStream({args->out});
      fmt::print(summary, "{} images -> {} boxes in {}", images->size(), boxes, args->out);
      if (skipped > 0) {
        fmt::print(summary, " ({} of classes heed does not track skipped)", skipped);
      }
      fmt::print(summary, "\n");
    }
    return 0;
  });
}

}  // namespace heed::cli
