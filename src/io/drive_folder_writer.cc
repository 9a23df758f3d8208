#include "heed/io/drive_folder_writer.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

namespace heed::io {
namespace fs = std::filesystem;

namespace {

void AppendNumber(double v, NumberFormat f, std::string* out) {
  auto it = std::back_inserter(*out);
  switch (f.style) {
    case NumberFormat::Style::kShortest:
      fmt::format_to(it, "{}", v);
      return;
    case NumberFormat::Style::kFixed:
      fmt::format_to(it, "{:.{}f}", v, f.digits);
      return;
    case NumberFormat::Style::kSignificant:
      fmt::format_to(it, "{:.{}g}", v, f.digits);
      return;
  }
}

std::string Number(double v, NumberFormat f) {
  std::string s;
  AppendNumber(v, f, &s);
  return s;
}

// An optional value: empty when not finite under NonFinite::kEmpty.
void AppendOptional(double v, NumberFormat f, const DriveFolderFormat& format, std::string* out) {
  if (format.non_finite == DriveFolderFormat::NonFinite::kEmpty && !std::isfinite(v)) return;
  AppendNumber(v, f, out);
}

std::string CheckDigits(const char* name, NumberFormat f) {
  const int lo = f.style == NumberFormat::Style::kSignificant ? 1 : 0;
  if (f.style != NumberFormat::Style::kShortest && (f.digits < lo || f.digits > 17)) {
    return fmt::format("{}: {} digits, expected {}..17", name, f.digits, lo);
  }
  return {};
}

}  // namespace

DriveFolderFormat DriveFolderFormat::Exact() { return {}; }

DriveFolderFormat DriveFolderFormat::Fixed() {
  DriveFolderFormat f;
  f.time = NumberFormat::Fixed(4);
  f.angle = NumberFormat::Fixed(3);
  f.confidence = NumberFormat::Fixed(3);
  f.confidence_without_yaw = NumberFormat::Fixed(3);
  f.position = NumberFormat::Fixed(3);
  f.size = NumberFormat::Fixed(2);
  f.heading = NumberFormat::Fixed(5);
  f.speed = NumberFormat::Fixed(3);
  f.eye_point = NumberFormat::Significant(17);  // as yaml-cpp writes a double
  f.non_finite = NonFinite::kNoYawOnly;
  return f;
}

DriveFolderFormat DriveFolderFormat::HeadPose() {
  DriveFolderFormat f = Fixed();
  f.time = NumberFormat::Fixed(6);
  f.confidence_without_yaw = NumberFormat::Shortest();
  return f;
}

std::string DriveFolderFormat::Validate() const {
  const std::pair<const char*, NumberFormat> columns[] = {
      {"time", time},
      {"angle", angle},
      {"confidence", confidence},
      {"confidence_without_yaw", confidence_without_yaw},
      {"position", position},
      {"size", size},
      {"heading", heading},
      {"speed", speed},
      {"eye_point", eye_point}};
  for (const auto& [name, f] : columns) {
    if (std::string e = CheckDigits(name, f); !e.empty()) return e;
  }
  return {};
}

void AppendHeadRow(const HeadSample& h, const DriveFolderFormat& f, std::string* out) {
  AppendNumber(h.t, f.time, out);
  out->push_back(',');
  const bool yaw = std::isfinite(h.yaw_deg);
  if (yaw || f.non_finite == DriveFolderFormat::NonFinite::kEmpty) {
    AppendOptional(h.yaw_deg, f.angle, f, out);
    out->push_back(',');
    AppendOptional(h.pitch_deg, f.angle, f, out);
    out->push_back(',');
    AppendOptional(h.roll_deg, f.angle, f, out);
    out->push_back(',');
  } else {
    out->append(",,,");
  }
  AppendNumber(h.confidence, yaw ? f.confidence : f.confidence_without_yaw, out);
  out->push_back('\n');
}

void AppendObjectRow(const Detection& d, std::string_view class_name, const DriveFolderFormat& f,
                     std::string* out) {
  AppendNumber(d.t, f.time, out);
  fmt::format_to(std::back_inserter(*out), ",{},{},", d.id, class_name);
  AppendNumber(d.x_m, f.position, out);
  out->push_back(',');
  AppendNumber(d.y_m, f.position, out);
  out->push_back(',');
  AppendOptional(d.width_m, f.size, f, out);
  out->push_back(',');
  AppendOptional(d.length_m, f.size, f, out);
  out->push_back('\n');
}

void AppendEgoRow(const EgoPose& e, const DriveFolderFormat& f, std::string* out) {
  AppendNumber(e.t, f.time, out);
  out->push_back(',');
  AppendNumber(e.x_m, f.position, out);
  out->push_back(',');
  AppendNumber(e.y_m, f.position, out);
  out->push_back(',');
  AppendNumber(e.heading_rad, f.heading, out);
  out->push_back(',');
  AppendOptional(e.speed_mps, f.speed, f, out);
  out->push_back('\n');
}

std::string DriveYamlText(const DriveMeta& meta, const DriveFolderFormat& f) {
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << meta.drive << YAML::Key << "driver"
    << YAML::Value << meta.driver << YAML::Key << "eye_point_m" << YAML::Value << YAML::Flow
    << YAML::BeginSeq << Number(meta.eye_point_m.x, f.eye_point)
    << Number(meta.eye_point_m.y, f.eye_point) << YAML::EndSeq;
  if (!meta.laps.empty()) {
    y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
    for (const auto& l : meta.laps) {
      y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
        << "start" << YAML::Value << Number(l.start, f.time) << YAML::Key << "end" << YAML::Value
        << Number(l.end, f.time) << YAML::EndMap;
    }
    y << YAML::EndSeq;
  }
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

std::vector<std::pair<std::string, std::string>> DriveFolderFiles(const Drive& drive,
                                                                  const DriveFolderFormat& format,
                                                                  const DriveFolderRoles& roles) {
  std::vector<std::pair<std::string, std::string>> files;
  if (roles.head) {
    std::string s(kHeadCsvHeader);
    s.reserve(s.size() + drive.head.size() * 64);
    for (const HeadSample& h : drive.head) AppendHeadRow(h, format, &s);
    files.emplace_back("head.csv", std::move(s));
  }
  if (roles.objects) {
    std::string s(kObjectsCsvHeader);
    s.reserve(s.size() + drive.objects.size() * 64);
    for (const Detection& o : drive.objects) {
      AppendObjectRow(o, ObjectClassName(o.cls), format, &s);
    }
    files.emplace_back("objects.csv", std::move(s));
  }
  if (roles.ego) {
    std::string s(kEgoCsvHeader);
    s.reserve(s.size() + drive.ego.size() * 64);
    for (const EgoPose& e : drive.ego) AppendEgoRow(e, format, &s);
    files.emplace_back("ego.csv", std::move(s));
  }
  files.emplace_back("drive.yaml", DriveYamlText(drive.meta, format));
  return files;
}

Result<DriveFolderWriter> DriveFolderWriter::Create(const std::string& folder,
                                                    const DriveFolderFormat& format) {
  if (std::string e = format.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: drive folder format: {}", folder, e));
  }
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", folder, ec.message()));
  DriveFolderWriter w;
  w.folder_ = folder;
  w.format_ = format;
  w.head_ = std::fopen((fs::path(folder) / "head.csv").c_str(), "wb");
  w.objects_ = std::fopen((fs::path(folder) / "objects.csv").c_str(), "wb");
  w.ego_ = std::fopen((fs::path(folder) / "ego.csv").c_str(), "wb");
  if (w.head_ == nullptr || w.objects_ == nullptr || w.ego_ == nullptr) {
    return IoError(fmt::format("{}: cannot create CSV files", folder));
  }
  std::fwrite(kHeadCsvHeader.data(), 1, kHeadCsvHeader.size(), w.head_);
  std::fwrite(kObjectsCsvHeader.data(), 1, kObjectsCsvHeader.size(), w.objects_);
  std::fwrite(kEgoCsvHeader.data(), 1, kEgoCsvHeader.size(), w.ego_);
  return w;
}

DriveFolderWriter::DriveFolderWriter(DriveFolderWriter&& o) noexcept
    : folder_(std::move(o.folder_)),
      format_(o.format_),
      line_(std::move(o.line_)),
      head_(o.head_),
      objects_(o.objects_),
      ego_(o.ego_) {
  o.head_ = o.objects_ = o.ego_ = nullptr;
}

DriveFolderWriter::~DriveFolderWriter() {
  for (std::FILE* f : {head_, objects_, ego_}) {
    if (f != nullptr) std::fclose(f);
  }
}

void DriveFolderWriter::Put(std::FILE* f) {
  std::fwrite(line_.data(), 1, line_.size(), f);
  line_.clear();
}

void DriveFolderWriter::Write(const HeadSample& h) {
  AppendHeadRow(h, format_, &line_);
  Put(head_);
}

void DriveFolderWriter::Write(const Detection& d, const char* class_name) {
  AppendObjectRow(d, class_name, format_, &line_);
  Put(objects_);
}

void DriveFolderWriter::Write(const EgoPose& e) {
  AppendEgoRow(e, format_, &line_);
  Put(ego_);
}

Status DriveFolderWriter::Finish(const DriveMeta& meta) {
  bool ok = true;
  for (std::FILE** f : {&head_, &objects_, &ego_}) {
    if (*f != nullptr) {
      ok = (std::fclose(*f) == 0) && ok;
      *f = nullptr;
    }
  }
  std::ofstream out(fs::path(folder_) / "drive.yaml");
  out << DriveYamlText(meta, format_);
  ok = ok && static_cast<bool>(out);
  if (!ok) return IoError(fmt::format("{}: write failed", folder_));
  return Status::Ok();
}

}  // namespace heed::io
