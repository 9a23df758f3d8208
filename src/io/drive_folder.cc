#include "heed/io/drive_folder.h"

#include <fmt/format.h>
#include <yaml-cpp/depthguard.h>  // YAML::DeepRecursion
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <future>
#include <numeric>
#include <optional>
#include <set>
#include <system_error>

#include "heed/core/config_file.h"
#include "heed/core/csv.h"
#include "heed/core/csv_parts.h"
#include "heed/core/memory.h"

namespace heed::io {
namespace fs = std::filesystem;

namespace {

// Checks the time column of the current row: finite, and increasing relative to `prev`.
Status CheckTime(const CsvReader& r, int col, double t, double prev, bool have_prev,
                 bool strictly) {
  if (!std::isfinite(t)) return r.RowError(col, fmt::format("time is not finite ({})", t));
  if (have_prev) {
    if (t < prev) {
      return r.RowError(col, fmt::format("time goes backwards ({:.6f} after {:.6f}); rows must "
                                         "be sorted by time",
                                         t, prev));
    }
    if (strictly && t == prev) return r.RowError(col, fmt::format("duplicate time {:.6f}", t));
  }
  return Status::Ok();
}

Status CheckFinite(const CsvReader& r, int col, double v) {
  if (!std::isfinite(v)) return r.RowError(col, fmt::format("value is not finite ({})", v));
  return Status::Ok();
}

// Field `col` as a double: the inline fast path, else the full parser (which words the error).
// `empty` (optional) is the value of an empty field.
inline bool GetDouble(const CsvReader& r, int col, double* out, Status* error,
                      const double* empty = nullptr) {
  if (r.TryDouble(col, out)) return true;
  auto v = r.Double(col, empty);
  if (!v) {
    *error = v.status();
    return false;
  }
  *out = *v;
  return true;
}

Status NoRows(const CsvReader& r) {
  return InvalidInput(fmt::format("{}: no data rows after the header", r.path()));
}

// --- Row parsers ---------------------------------------------------------------------------------

struct HeadColumns {
  int t = -1, yaw = -1, pitch = -1, roll = -1, confidence = -1;
};

Result<HeadColumns> HeadColumnsOf(const CsvReader& r) {
  HeadColumns c;
  auto ct = r.RequireColumn("t");
  if (!ct) return ct.status();
  auto cy = r.RequireColumn("yaw_deg");
  if (!cy) return cy.status();
  c.t = *ct;
  c.yaw = *cy;
  c.pitch = r.Column("pitch_deg");
  c.roll = r.Column("roll_deg");
  c.confidence = r.Column("confidence");
  return c;
}

// Parses every row of `r`, calling sink(sample, row_in_part). Rows of plain numbers take the
// one-pass path; any other row (empty field, exponent, nan, a typo) the general one, which also
// words the error.
template <typename Sink>
Status ParseHeadRows(CsvReader& r, const HeadColumns& c, Sink&& sink, CsvPartInfo* info) {
  const double nan = kNaN, one = 1.0;
  const RowPlan plan =
      RowPlan::Doubles(r.header().size(), {c.t, c.yaw, c.pitch, c.roll, c.confidence});
  PlannedRow pr;
  bool fast = false;
  Status err;
  double prev_t = kNaN;
  uint32_t row = 0;
  while (r.NextPlanned(plan, &pr, &fast)) {
    HeadSample h;
    if (fast) {
      h.t = pr.d[0];  // plain decimals are finite; only the order is left to check
      if (row > 0 && !(h.t > prev_t)) return CheckTime(r, c.t, h.t, prev_t, true, true);
      h.yaw_deg = pr.d[1];
      if (c.pitch >= 0) h.pitch_deg = pr.d[2];
      if (c.roll >= 0) h.roll_deg = pr.d[3];
      if (c.confidence >= 0) h.confidence = pr.d[4];
    } else {
      if (!GetDouble(r, c.t, &h.t, &err)) return err;
      if (!std::isfinite(h.t) || (row > 0 && !(h.t > prev_t))) {
        return CheckTime(r, c.t, h.t, prev_t, row > 0, true);
      }
      if (!GetDouble(r, c.yaw, &h.yaw_deg, &err, &nan)) return err;  // empty = no estimate
      if (c.pitch >= 0 && !GetDouble(r, c.pitch, &h.pitch_deg, &err, &nan)) return err;
      if (c.roll >= 0 && !GetDouble(r, c.roll, &h.roll_deg, &err, &nan)) return err;
      if (c.confidence >= 0 && !GetDouble(r, c.confidence, &h.confidence, &err, &one)) return err;
    }
    if (c.confidence >= 0 &&
        (std::isnan(h.confidence) || h.confidence < 0.0 || h.confidence > 1.0)) {
      return r.RowError(c.confidence, fmt::format("confidence {} is outside [0, 1]", h.confidence));
    }
    if (row == 0) info->first_t = h.t;
    prev_t = h.t;
    sink(h, row++);
  }
  info->rows = row;
  info->last_t = prev_t;
  return Status::Ok();
}

struct EgoColumns {
  int t = -1, x = -1, y = -1, heading = -1, speed = -1;
};

Result<EgoColumns> EgoColumnsOf(const CsvReader& r) {
  EgoColumns c;
  int* dst[4] = {&c.t, &c.x, &c.y, &c.heading};
  const char* names[4] = {"t", "x_m", "y_m", "heading_rad"};
  for (int i = 0; i < 4; ++i) {
    auto col = r.RequireColumn(names[i]);
    if (!col) return col.status();
    *dst[i] = *col;
  }
  c.speed = r.Column("speed_mps");
  return c;
}

Status ParseEgoRows(CsvReader& r, const EgoColumns& c, std::vector<EgoPose>* out,
                    CsvPartInfo* info) {
  const double nan = kNaN;
  const RowPlan plan = RowPlan::Doubles(r.header().size(), {c.t, c.x, c.y, c.heading, c.speed});
  PlannedRow pr;
  bool fast = false;
  Status err;
  out->reserve(r.EstimateRemainingRows());  // once: growing would touch twice the memory
  while (r.NextPlanned(plan, &pr, &fast)) {
    EgoPose e;
    if (fast) {
      e.t = pr.d[0];  // plain decimals are finite; only the order is left to check
      if (!out->empty() && !(e.t > out->back().t)) {
        return CheckTime(r, c.t, e.t, out->back().t, true, true);
      }
      e.x_m = pr.d[1];
      e.y_m = pr.d[2];
      e.heading_rad = pr.d[3];
      if (c.speed >= 0) e.speed_mps = pr.d[4];
    } else {
      if (!GetDouble(r, c.t, &e.t, &err)) return err;
      if (!std::isfinite(e.t) || (!out->empty() && !(e.t > out->back().t))) {
        return CheckTime(r, c.t, e.t, out->empty() ? 0 : out->back().t, !out->empty(), true);
      }
      const int cols[3] = {c.x, c.y, c.heading};
      double* dst[3] = {&e.x_m, &e.y_m, &e.heading_rad};
      for (int i = 0; i < 3; ++i) {
        if (!GetDouble(r, cols[i], dst[i], &err)) return err;
        if (!std::isfinite(*dst[i])) return CheckFinite(r, cols[i], *dst[i]);
      }
      if (c.speed >= 0 && !GetDouble(r, c.speed, &e.speed_mps, &err, &nan)) return err;
    }
    out->push_back(e);
  }
  info->rows = out->size();
  if (!out->empty()) {
    info->first_t = out->front().t;
    info->last_t = out->back().t;
  }
  return Status::Ok();
}

struct ObjectColumns {
  int t = -1, cls = -1, x = -1, y = -1, id = -1, width = -1, length = -1;
};

Result<ObjectColumns> ObjectColumnsOf(const CsvReader& r) {
  ObjectColumns c;
  int* dst[4] = {&c.t, &c.cls, &c.x, &c.y};
  const char* names[4] = {"t", "class", "x_m", "y_m"};
  for (int i = 0; i < 4; ++i) {
    auto col = r.RequireColumn(names[i]);
    if (!col) return col.status();
    *dst[i] = *col;
  }
  c.id = r.Column("id");
  c.width = r.Column("width_m");
  c.length = r.Column("length_m");
  return c;
}

// Parses every row of `r`, calling sink(detection, row_in_part); plain rows in one pass.
template <typename Sink>
Status ParseObjectRows(CsvReader& r, const ObjectColumns& c, Sink&& sink, CsvPartInfo* info) {
  const double nan = kNaN;
  const long long no_id = -1;
  RowPlan plan = RowPlan::Doubles(r.header().size(), {c.t, c.x, c.y, c.width, c.length});
  plan.Set(c.id, RowPlan::Kind::kInt, 0);
  plan.Set(c.cls, RowPlan::Kind::kText, 0);
  PlannedRow pr;
  bool fast = false;
  // Class names repeat: remember the last few to skip the lookup.
  struct Seen {
    std::string name;
    ObjectClass cls;
  };
  std::vector<Seen> seen;
  auto class_of = [&](std::string_view name) {
    const auto hit =
        std::find_if(seen.begin(), seen.end(), [&](const Seen& e) { return e.name == name; });
    if (hit != seen.end()) return hit->cls;
    const ObjectClass cls = ParseObjectClass(name);
    if (seen.size() < 16) seen.push_back({std::string(name), cls});
    return cls;
  };
  Status err;
  double prev_t = kNaN;
  uint32_t row = 0;
  while (r.NextPlanned(plan, &pr, &fast)) {
    Detection d;
    if (fast) {
      d.t = pr.d[0];
      if (d.t < prev_t) return CheckTime(r, c.t, d.t, prev_t, true, false);
      d.cls = class_of(pr.s[0]);
      d.x_m = pr.d[1];
      d.y_m = pr.d[2];
      if (c.id >= 0) d.id = pr.i[0];
      if (c.width >= 0) d.width_m = pr.d[3];
      if (c.length >= 0) d.length_m = pr.d[4];
    } else {
      if (!GetDouble(r, c.t, &d.t, &err)) return err;
      if (!std::isfinite(d.t) || d.t < prev_t) {
        return CheckTime(r, c.t, d.t, prev_t, !std::isnan(prev_t), false);
      }
      d.cls = class_of(r.Field(c.cls));
      if (!GetDouble(r, c.x, &d.x_m, &err)) return err;
      if (!std::isfinite(d.x_m)) return CheckFinite(r, c.x, d.x_m);
      if (!GetDouble(r, c.y, &d.y_m, &err)) return err;
      if (!std::isfinite(d.y_m)) return CheckFinite(r, c.y, d.y_m);
      if (c.id >= 0) {
        auto id = r.Int(c.id, &no_id);
        if (!id) return id.status();
        d.id = *id;
      }
      if (c.width >= 0 && !GetDouble(r, c.width, &d.width_m, &err, &nan)) return err;
      if (c.length >= 0 && !GetDouble(r, c.length, &d.length_m, &err, &nan)) return err;
    }
    if (d.cls == ObjectClass::kUnknown) ++info->flagged;
    if (std::isnan(info->first_t)) info->first_t = d.t;
    prev_t = d.t;
    sink(d, row++);
  }
  info->rows = row;
  info->last_t = prev_t;
  return Status::Ok();
}

}  // namespace

Result<StreamSummary> StreamHeadCsv(const std::string& path, size_t parts_wanted,
                                    const HeadSink& sink,
                                    const std::function<void(size_t)>& on_rows_estimate) {
  auto opened = CsvReader::Open(path);
  if (!opened) return opened.status();
  CsvReader& r = **opened;
  auto cols = HeadColumnsOf(r);
  if (!cols) return cols.status();
  if (on_rows_estimate) on_rows_estimate(r.EstimateRemainingRows());
  const std::vector<CsvPart> parts =
      SplitCsvRows(r, parts_wanted == 0 ? DefaultCsvParts() : parts_wanted);
  std::vector<CsvPartInfo> infos;
  HEED_RETURN_IF_ERROR(ParseCsvParts(
      r, parts, &infos, cols->t, true, [&](CsvReader& pr, size_t k, CsvPartInfo* info) {
        return ParseHeadRows(
            pr, *cols, [&](const HeadSample& h, uint32_t row) { sink(k, h, row); }, info);
      }));
  StreamSummary s;
  size_t total = 0;
  for (const CsvPartInfo& info : infos) {
    s.rows_per_part.push_back(info.rows);
    total += info.rows;
  }
  if (total == 0) return NoRows(r);
  return s;
}

Result<std::vector<HeadSample>> ReadHeadCsv(const std::string& path) {
  std::vector<CacheLinePadded<std::vector<HeadSample>>> chunks(DefaultCsvParts());
  auto s = StreamHeadCsv(path, chunks.size(), [&](size_t part, const HeadSample& h, uint32_t) {
    chunks[part].value.push_back(h);
  });
  if (!s) return s.status();
  std::vector<HeadSample> out;
  out.reserve(std::accumulate(s->rows_per_part.begin(), s->rows_per_part.end(), size_t{0}));
  for (const auto& c : chunks) out.insert(out.end(), c.value.begin(), c.value.end());
  return out;
}

Result<StreamSummary> StreamObjectsCsv(const std::string& path, size_t parts_wanted,
                                       const ObjectSink& sink) {
  auto opened = CsvReader::Open(path);
  if (!opened) return opened.status();
  const CsvReader& r = **opened;
  auto cols = ObjectColumnsOf(r);
  if (!cols) return cols.status();
  const std::vector<CsvPart> parts =
      SplitCsvRows(r, parts_wanted == 0 ? DefaultCsvParts() : parts_wanted);
  std::vector<CsvPartInfo> infos;
  HEED_RETURN_IF_ERROR(ParseCsvParts(
      r, parts, &infos, cols->t, false, [&](CsvReader& pr, size_t k, CsvPartInfo* info) {
        return ParseObjectRows(
            pr, *cols, [&](const Detection& d, uint32_t row) { sink(k, d, row); }, info);
      }));
  StreamSummary s;
  for (const CsvPartInfo& info : infos) {
    s.rows_per_part.push_back(info.rows);
    s.unknown_rows += info.flagged;
  }
  return s;
}

Result<std::vector<Detection>> ReadObjectsCsv(const std::string& path, size_t* unknown_rows) {
  std::vector<CacheLinePadded<std::vector<Detection>>> chunks(DefaultCsvParts());
  auto s = StreamObjectsCsv(path, chunks.size(), [&](size_t part, const Detection& d, uint32_t) {
    chunks[part].value.push_back(d);
  });
  if (!s) return s.status();
  std::vector<Detection> out;
  out.reserve(std::accumulate(s->rows_per_part.begin(), s->rows_per_part.end(), size_t{0}));
  for (const auto& c : chunks) out.insert(out.end(), c.value.begin(), c.value.end());
  if (unknown_rows != nullptr) *unknown_rows = s->unknown_rows;
  return out;
}

Result<std::vector<EgoPose>> ReadEgoCsv(const std::string& path) {
  auto opened = CsvReader::Open(path);
  if (!opened) return opened.status();
  const CsvReader& r = **opened;
  auto cols = EgoColumnsOf(r);
  if (!cols) return cols.status();
  // One part: ego.csv is small (10 Hz), and parts would be copied into one vector at the end,
  // touching twice the memory for a millisecond of parsing.
  const std::vector<CsvPart> parts = SplitCsvRows(r, 1);
  std::vector<std::vector<EgoPose>> chunks(parts.size());
  std::vector<CsvPartInfo> infos;
  HEED_RETURN_IF_ERROR(ParseCsvParts(r, parts, &infos, cols->t, true,
                                     [&](CsvReader& pr, size_t k, CsvPartInfo* info) {
                                       return ParseEgoRows(pr, *cols, &chunks[k], info);
                                     }));
  std::vector<EgoPose> out = std::move(chunks[0]);
  for (size_t k = 1; k < chunks.size(); ++k) {
    out.insert(out.end(), chunks[k].begin(), chunks[k].end());
  }
  if (out.empty()) return NoRows(r);
  return out;
}

namespace {

Status YamlError(const std::string& path, const YAML::Node& node, const std::string& key,
                 const std::string& message) {
  const YAML::Mark m = node.Mark();
  if (m.line >= 0) {
    return InvalidInput(fmt::format("{}:{}: key '{}': {}", path, m.line + 1, key, message));
  }
  return InvalidInput(fmt::format("{}: key '{}': {}", path, key, message));
}

template <typename T>
Result<T> YamlScalar(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) return YamlError(path, node, key, "expected a single value");
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    return YamlError(path, node, key, fmt::format("'{}' has the wrong type", node.Scalar()));
  }
}

Result<double> YamlFinite(const std::string& path, const YAML::Node& node, const std::string& key) {
  auto v = YamlScalar<double>(path, node, key);
  if (!v) return v.status();
  if (!std::isfinite(*v)) return YamlError(path, node, key, "value is not finite");
  return *v;
}

}  // namespace

Result<DriveMeta> ReadDriveYaml(const std::string& path, const std::string& folder_name,
                                DriveYamlKeys* keys) {
  DriveMeta meta;
  meta.drive = folder_name;
  auto text = ReadConfigFile(path, "drive.yaml", ConfigSyntax::kYaml);  // size-capped
  if (!text) return text.status();
  YAML::Node root;
  try {
    root = YAML::Load(*text);
  } catch (const YAML::DeepRecursion& e) {  // yaml-cpp's own guard; its message says "bad file"
    return InvalidInput(fmt::format("{}:{}: malformed YAML: nested too deeply ({} levels)", path,
                                    e.mark.line + 1, e.depth()));
  } catch (const YAML::Exception& e) {
    return InvalidInput(fmt::format("{}:{}: malformed YAML: {}", path, e.mark.line + 1, e.msg));
  }
  if (root.IsNull()) return meta;  // an empty file: all defaults
  if (!root.IsMap()) return InvalidInput(fmt::format("{}: top level must be a mapping", path));
  if (keys != nullptr) {
    *keys = {.drive = root["drive"].IsDefined(),
             .driver = root["driver"].IsDefined(),
             .eye_point_m = root["eye_point_m"].IsDefined(),
             .laps = root["laps"].IsDefined()};
  }
  static const std::set<std::string> kKnown = {"drive", "driver", "eye_point_m", "laps"};
  for (const auto& kv : root) {
    if (!kv.first.IsScalar()) {  // `[a]: 1`, `~: 1`: as<std::string> would throw
      return YamlError(path, kv.first, "?", "a key must be a plain name, not a list or mapping");
    }
    const auto key = kv.first.as<std::string>();
    if (!kKnown.contains(key)) {
      return YamlError(path, kv.first, key,
                       "unknown key (known: drive, driver, eye_point_m, laps)");
    }
  }
  if (root["drive"]) {
    auto v = YamlScalar<std::string>(path, root["drive"], "drive");
    if (!v) return v.status();
    if (v->empty()) return YamlError(path, root["drive"], "drive", "must not be empty");
    meta.drive = *v;
  }
  if (root["driver"]) {
    auto v = YamlScalar<std::string>(path, root["driver"], "driver");
    if (!v) return v.status();
    if (v->empty()) return YamlError(path, root["driver"], "driver", "must not be empty");
    meta.driver = *v;
  }
  if (const YAML::Node e = root["eye_point_m"]) {
    if (!e.IsSequence() || e.size() != 2) {
      return YamlError(path, e, "eye_point_m", "expected a list of two numbers [x, y]");
    }
    auto x = YamlFinite(path, e[0], "eye_point_m[0]");
    if (!x) return x.status();
    auto y = YamlFinite(path, e[1], "eye_point_m[1]");
    if (!y) return y.status();
    meta.eye_point_m = {*x, *y};
  }
  if (const YAML::Node laps = root["laps"]) {
    if (!laps.IsSequence()) return YamlError(path, laps, "laps", "expected a list of laps");
    std::set<int> seen;
    for (size_t i = 0; i < laps.size(); ++i) {
      const YAML::Node l = laps[i];
      const std::string key = fmt::format("laps[{}]", i);
      if (!l.IsMap()) return YamlError(path, l, key, "expected {lap, start, end}");
      for (const char* k : {"lap", "start", "end"}) {
        if (!l[k]) return YamlError(path, l, key, fmt::format("missing '{}'", k));
      }
      auto lap = YamlScalar<int>(path, l["lap"], key + ".lap");
      if (!lap) return lap.status();
      if (*lap < 1) return YamlError(path, l["lap"], key + ".lap", "lap numbers start at 1");
      if (!seen.insert(*lap).second) {
        return YamlError(path, l["lap"], key + ".lap", fmt::format("lap {} listed twice", *lap));
      }
      auto start = YamlFinite(path, l["start"], key + ".start");
      if (!start) return start.status();
      auto end = YamlFinite(path, l["end"], key + ".end");
      if (!end) return end.status();
      if (!(*end > *start)) {
        return YamlError(path, l["end"], key + ".end", "end must be after start");
      }
      meta.laps.push_back({*lap, *start, *end});
    }
    std::sort(meta.laps.begin(), meta.laps.end(),
              [](const LapInterval& a, const LapInterval& b) { return a.start < b.start; });
    for (size_t i = 1; i < meta.laps.size(); ++i) {
      if (meta.laps[i].start < meta.laps[i - 1].end) {
        return InvalidInput(fmt::format("{}: key 'laps': lap {} overlaps lap {}", path,
                                        meta.laps[i].lap, meta.laps[i - 1].lap));
      }
    }
  }
  return meta;
}

Result<DriveMeta> ReadDriveMeta(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    return IoError(fmt::format("{}: not a drive folder (no such directory)", folder));
  }
  const fs::path dir(folder);
  std::string name = dir.filename().string();
  if (name.empty()) name = dir.parent_path().filename().string();
  const fs::path yaml = dir / "drive.yaml";
  if (fs::exists(yaml, ec)) return ReadDriveYaml(yaml.string(), name);
  DriveMeta meta;
  meta.drive = name;
  return meta;
}

Result<Drive> ReadDriveFolder(const std::string& folder, const HeadHook& while_objects_parse) {
  Drive d;
  d.source = folder;
  auto meta = ReadDriveMeta(folder);
  if (!meta) return meta.status();
  d.meta = std::move(*meta);
  const fs::path dir(folder);
  // objects.csv is the largest file: parse it on a second core meanwhile.
  size_t unknown = 0;
  const std::string objects_path = (dir / "objects.csv").string();
  auto objects_future = std::async(std::launch::async, [&objects_path, &unknown] {
    return ReadObjectsCsv(objects_path, &unknown);
  });
  auto head = ReadHeadCsv((dir / "head.csv").string());
  std::optional<Result<std::vector<EgoPose>>> ego;
  if (head) ego = ReadEgoCsv((dir / "ego.csv").string());
  if (head && *ego && while_objects_parse) while_objects_parse(*head);
  auto objects = objects_future.get();
  // Report the first file in reading order that failed.
  if (!head) return head.status();
  if (!objects) return objects.status();
  if (!*ego) return ego->status();
  d.head = std::move(*head);
  d.objects = std::move(*objects);
  d.unknown_class_rows = unknown;
  d.ego = std::move(**ego);
  return d;
}

}  // namespace heed::io
