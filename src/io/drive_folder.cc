#include "heed/io/drive_folder.h"

#include <fmt/format.h>
#include <yaml-cpp/depthguard.h>  // YAML::DeepRecursion
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

#include "heed/core/config_file.h"
#include "heed/core/csv.h"
#include "heed/core/memory.h"

namespace heed::io {
namespace fs = std::filesystem;

namespace internal {
std::atomic<size_t> min_part_bytes{256 << 10};
}  // namespace internal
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

}  // namespace

namespace {

// --- Reading a CSV in consecutive parts on several threads ------------------------------------

struct Part {
  size_t begin = 0, end = 0;  // byte range of whole rows
};

// What a part saw, for the checks across part boundaries.
struct alignas(64) PartInfo {  // one per thread: not sharing cache lines
  size_t rows = 0;
  size_t unknown = 0;
  double first_t = kNaN, last_t = kNaN;
};

// Splits the data rows after the header into up to `n` parts of about equal size, each
// starting at the beginning of a line. Small files stay one part.
std::vector<Part> SplitRows(const CsvReader& header_reader, size_t n) {
  const size_t begin = header_reader.offset(), end = header_reader.file_size();
  std::vector<Part> parts;
  const size_t min_part = internal::min_part_bytes.load(std::memory_order_relaxed);
  if (n <= 1 || end <= begin || end - begin < 2 * min_part) return {{begin, end}};
  std::FILE* f = std::fopen(header_reader.path().c_str(), "rb");
  if (f == nullptr) return {{begin, end}};
  std::vector<size_t> cuts = {begin};
  std::vector<char> buf(64 << 10);
  for (size_t k = 1; k < n; ++k) {
    size_t pos = begin + (end - begin) * k / n;
    if (pos <= cuts.back()) continue;
    std::fseek(f, static_cast<long>(pos), SEEK_SET);
    size_t found = end;
    while (pos < end) {
      const size_t got = std::fread(buf.data(), 1, buf.size(), f);
      if (got == 0) break;
      const void* nl = std::memchr(buf.data(), '\n', got);
      if (nl != nullptr) {
        found = pos + static_cast<size_t>(static_cast<const char*>(nl) - buf.data()) + 1;
        break;
      }
      pos += got;
    }
    if (found >= end) break;
    cuts.push_back(found);
  }
  std::fclose(f);
  cuts.push_back(end);
  for (size_t k = 0; k + 1 < cuts.size(); ++k) parts.push_back({cuts[k], cuts[k + 1]});
  return parts;
}

// Number of the line that starts at byte `offset` (1-based), counted on demand (error paths).
size_t LineAt(const std::string& path, size_t offset) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return 0;
  std::vector<char> buf(1 << 20);
  size_t line = 1, pos = 0;
  while (pos < offset) {
    const size_t got = std::fread(buf.data(), 1, std::min(buf.size(), offset - pos), f);
    if (got == 0) break;
    line += static_cast<size_t>(std::count(buf.data(), buf.data() + got, '\n'));
    pos += got;
  }
  std::fclose(f);
  return line;
}

// Time order across the boundary between part k-1 and part k.
Status CheckPartOrder(const CsvReader& header_reader, const std::vector<Part>& parts,
                      const std::vector<PartInfo>& infos, int time_col, bool strictly) {
  double last = kNaN;
  for (size_t k = 0; k < infos.size(); ++k) {
    if (infos[k].rows == 0) continue;
    if (!std::isnan(last) && (infos[k].first_t < last || (strictly && infos[k].first_t == last))) {
      // Find the exact line: the first data row of part k.
      size_t line = LineAt(header_reader.path(), parts[k].begin);
      auto r = CsvReader::OpenRange(header_reader.path(), header_reader.header(), parts[k].begin,
                                    parts[k].end, line);
      if (r && (*r)->Next()) line = (*r)->line();
      const std::string col = header_reader.header()[static_cast<size_t>(time_col)];
      if (infos[k].first_t == last) {
        return InvalidInput(fmt::format("{}:{}: column '{}': duplicate time {:.6f}",
                                        header_reader.path(), line, col, last));
      }
      return InvalidInput(
          fmt::format("{}:{}: column '{}': time goes backwards ({:.6f} after "
                      "{:.6f}); rows must be sorted by time",
                      header_reader.path(), line, col, infos[k].first_t, last));
    }
    last = infos[k].last_t;
  }
  return Status::Ok();
}

// The time in column `time_col` of the first data row of `part`, when it parses and is finite.
bool FirstRowTime(const CsvReader& header_reader, const Part& part, int time_col, double* t) {
  auto r =
      CsvReader::OpenRange(header_reader.path(), header_reader.header(), part.begin, part.end, 0);
  if (!r || !(*r)->Next()) return false;
  Status ignored;
  return GetDouble(**r, time_col, t, &ignored) && std::isfinite(*t);
}

// Runs `parse(reader, part, info)` over every part, part 0 on the calling thread and the others
// on threads of their own, then checks the time order (column `time_col`) across the part
// boundaries, and returns the first error in file order with correct line numbers (a later part
// that failed is parsed again once its first line number is known; an order error at its first
// row, against the part before it, comes before its own errors).
template <typename ParseFn>
Status RunParts(const CsvReader& header_reader, const std::vector<Part>& parts,
                std::vector<PartInfo>* infos, int time_col, bool strictly, ParseFn&& parse) {
  const size_t n = parts.size();
  infos->assign(n, PartInfo{});
  std::vector<Status> status(n);
  auto run = [&](size_t k, size_t first_line) -> Status {
    auto r = CsvReader::OpenRange(header_reader.path(), header_reader.header(), parts[k].begin,
                                  parts[k].end, first_line);
    if (!r) return r.status();
    (*infos)[k] = PartInfo{};
    HEED_RETURN_IF_ERROR(parse(**r, k, &(*infos)[k]));
    return (*r)->status();
  };
  std::vector<std::thread> threads;
  std::vector<size_t> here;  // parts read on this thread: no thread could be started for them
  for (size_t k = 1; k < n; ++k) {
    try {
      threads.emplace_back([&, k] { status[k] = run(k, 0); });
    } catch (const std::system_error&) {  // e.g. under `ulimit -v`: not an abort
      here.push_back(k);
    }
  }
  status[0] = run(0, header_reader.line() + 1);
  for (size_t k : here) status[k] = run(k, 0);
  for (auto& t : threads) t.join();
  for (size_t k = 0; k < n; ++k) {
    if (status[k].ok()) continue;
    if (k == 0) return status[0];
    // Parts 0..k-1 are whole; part k's first row may still be out of order against them.
    std::vector<PartInfo> upto(infos->begin(), infos->begin() + static_cast<long>(k));
    PartInfo first_row;
    if (FirstRowTime(header_reader, parts[k], time_col, &first_row.first_t)) {
      first_row.rows = 1;
      upto.push_back(first_row);
    }
    HEED_RETURN_IF_ERROR(CheckPartOrder(header_reader, parts, upto, time_col, strictly));
    return run(k, LineAt(header_reader.path(), parts[k].begin));
  }
  return CheckPartOrder(header_reader, parts, *infos, time_col, strictly);
}

size_t DefaultParts() {
  const unsigned hc = std::thread::hardware_concurrency();
  return hc == 0 ? 1 : std::min<size_t>(hc, 8);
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

// Parses every row of `r`, calling sink(sample, row_in_part).
// Parses every row of `r`, calling sink(sample, row_in_part). Rows of plain numbers take the
// one-pass path; any other row (empty field, exponent, nan, a typo) the general one, which also
// words the error.
template <typename Sink>
Status ParseHeadRows(CsvReader& r, const HeadColumns& c, Sink&& sink, PartInfo* info) {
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

Status ParseEgoRows(CsvReader& r, const EgoColumns& c, std::vector<EgoPose>* out, PartInfo* info) {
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
Status ParseObjectRows(CsvReader& r, const ObjectColumns& c, Sink&& sink, PartInfo* info) {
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
    if (d.cls == ObjectClass::kUnknown) ++info->unknown;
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
  const std::vector<Part> parts = SplitRows(r, parts_wanted == 0 ? DefaultParts() : parts_wanted);
  std::vector<PartInfo> infos;
  HEED_RETURN_IF_ERROR(
      RunParts(r, parts, &infos, cols->t, true, [&](CsvReader& pr, size_t k, PartInfo* info) {
        return ParseHeadRows(
            pr, *cols, [&](const HeadSample& h, uint32_t row) { sink(k, h, row); }, info);
      }));
  StreamSummary s;
  size_t total = 0;
  for (const PartInfo& info : infos) {
    s.rows_per_part.push_back(info.rows);
    total += info.rows;
  }
  if (total == 0) return NoRows(r);
  return s;
}

Result<std::vector<HeadSample>> ReadHeadCsv(const std::string& path) {
  std::vector<CacheLinePadded<std::vector<HeadSample>>> chunks(DefaultParts());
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
  const std::vector<Part> parts = SplitRows(r, parts_wanted == 0 ? DefaultParts() : parts_wanted);
  std::vector<PartInfo> infos;
  HEED_RETURN_IF_ERROR(
      RunParts(r, parts, &infos, cols->t, false, [&](CsvReader& pr, size_t k, PartInfo* info) {
        return ParseObjectRows(
            pr, *cols, [&](const Detection& d, uint32_t row) { sink(k, d, row); }, info);
      }));
  StreamSummary s;
  for (const PartInfo& info : infos) {
    s.rows_per_part.push_back(info.rows);
    s.unknown_rows += info.unknown;
  }
  return s;
}

Result<std::vector<Detection>> ReadObjectsCsv(const std::string& path, size_t* unknown_rows) {
  std::vector<CacheLinePadded<std::vector<Detection>>> chunks(DefaultParts());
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
  const std::vector<Part> parts = SplitRows(r, 1);
  std::vector<std::vector<EgoPose>> chunks(parts.size());
  std::vector<PartInfo> infos;
  HEED_RETURN_IF_ERROR(
      RunParts(r, parts, &infos, cols->t, true, [&](CsvReader& pr, size_t k, PartInfo* info) {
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

Result<DriveMeta> ReadDriveYaml(const std::string& path, const std::string& folder_name) {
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

namespace {

// Line number of byte offset `pos` in `text` (1-based).
size_t LineOf(const std::string& text, size_t pos) {
  pos = std::min(pos, text.size());
  return 1 +
         static_cast<size_t>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// The values under every "coordinates" key of a GeoJSON file, kept compactly while parsing (a
// byte per token, 8 per number: ~20 B per [x, y] vertex instead of nlohmann's ~100 B tree).
struct CoordTokens {
  enum Kind : uint8_t { kBegin, kEnd, kNumber, kOther };
  std::vector<uint8_t> kinds;
  std::vector<double> numbers;  // one per kNumber, in order
};

// Reads one CoordTokens value with a cursor.
class CoordCursor {
 public:
  explicit CoordCursor(const CoordTokens& t) : t_(t) {}
  bool done() const { return k_ >= t_.kinds.size(); }
  CoordTokens::Kind peek() const {
    return done() ? CoordTokens::kEnd : static_cast<CoordTokens::Kind>(t_.kinds[k_]);
  }
  void Next() {
    if (peek() == CoordTokens::kNumber) ++n_;
    ++k_;
  }
  double Number() {
    const double v = t_.numbers[n_];
    Next();
    return v;
  }
  // Skips one value (an array with what it holds).
  void Skip() {
    size_t depth = 0;
    do {
      const auto kind = peek();
      if (kind == CoordTokens::kBegin) ++depth;
      if (kind == CoordTokens::kEnd && depth > 0) --depth;
      Next();
    } while (depth > 0 && !done());
  }

 private:
  const CoordTokens& t_;
  size_t k_ = 0, n_ = 0;
};

// nlohmann's DOM builder for everything but "coordinates": those go into CoordTokens (the
// DOM holds the index of their CoordTokens instead), so a 10^6-vertex polygon stays small.
class SitesSax {
 public:
  using json = nlohmann::json;
  SitesSax(json* root, uint64_t max_numbers) : dom_(*root, false), max_numbers_(max_numbers) {}

  bool null() {
    return Value(CoordTokens::kOther, [&] { return dom_.null(); });
  }
  bool boolean(bool v) {
    return Value(CoordTokens::kOther, [&] { return dom_.boolean(v); });
  }
  bool number_integer(json::number_integer_t v) {
    return Number(static_cast<double>(v), [&] { return dom_.number_integer(v); });
  }
  bool number_unsigned(json::number_unsigned_t v) {
    return Number(static_cast<double>(v), [&] { return dom_.number_unsigned(v); });
  }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return Number(v, [&] { return dom_.number_float(v, s); });
  }
  bool string(json::string_t& v) {
    return Value(CoordTokens::kOther, [&] { return dom_.string(v); });
  }
  bool binary(json::binary_t& v) {
    return Value(CoordTokens::kOther, [&] { return dom_.binary(v); });
  }
  bool start_object(size_t n) {
    if (in_coords_ || next_is_coords_) {
      Begin();
      ++skip_objects_;
      if (skip_objects_ == 1) Token(CoordTokens::kOther);
      return true;
    }
    return dom_.start_object(n);
  }
  bool key(json::string_t& k) {
    if (in_coords_) return true;
    next_is_coords_ = k == "coordinates";
    return dom_.key(k);
  }
  bool end_object() {
    if (!in_coords_) return dom_.end_object();
    --skip_objects_;
    return MaybeEnd();
  }
  bool start_array(size_t n) {
    if (!in_coords_ && !next_is_coords_) return dom_.start_array(n);
    Begin();
    if (skip_objects_ == 0) {
      Token(CoordTokens::kBegin);
      ++depth_;
    }
    return true;
  }
  bool end_array() {
    if (!in_coords_) return dom_.end_array();
    if (skip_objects_ == 0) {
      Token(CoordTokens::kEnd);
      --depth_;
    }
    return MaybeEnd();
  }
  template <class Exception>
  bool parse_error(size_t byte, const std::string&, const Exception& e) {
    error_byte = byte;
    error = e.what();
    return false;
  }

  std::vector<CoordTokens> coords;
  std::string error;  // a parse error of nlohmann, or too many coordinates
  size_t error_byte = 0;
  bool too_many = false;

 private:
  void Begin() {
    if (in_coords_) return;
    in_coords_ = true;
    next_is_coords_ = false;
    coords.emplace_back();
  }
  void Token(CoordTokens::Kind k) { coords.back().kinds.push_back(k); }
  // The end of the "coordinates" value: its index into `coords` goes into the DOM.
  bool MaybeEnd() {
    if (depth_ > 0 || skip_objects_ > 0) return true;
    in_coords_ = false;
    return dom_.number_unsigned(coords.size() - 1);
  }
  template <class F>
  bool Value(CoordTokens::Kind k, F&& dom_value) {
    if (!in_coords_ && !next_is_coords_) return dom_value();
    Begin();
    if (skip_objects_ == 0) Token(k);
    return MaybeEnd();
  }
  template <class F>
  bool Number(double v, F&& dom_value) {
    if (!in_coords_ && !next_is_coords_) return dom_value();
    Begin();
    if (skip_objects_ == 0) {
      if (++numbers_ > max_numbers_) {
        too_many = true;
        return false;
      }
      Token(CoordTokens::kNumber);
      coords.back().numbers.push_back(v);
    }
    return MaybeEnd();
  }

  nlohmann::detail::json_sax_dom_parser<json> dom_;
  uint64_t max_numbers_;
  uint64_t numbers_ = 0;
  bool next_is_coords_ = false, in_coords_ = false;
  size_t depth_ = 0, skip_objects_ = 0;
};

Result<Polygon> ParseRing(CoordCursor& c, const std::string& where) {
  if (c.peek() != CoordTokens::kBegin) {
    return InvalidInput(where + ": a ring must be an array of [x, y]");
  }
  c.Next();
  Polygon p;
  for (size_t i = 0; c.peek() != CoordTokens::kEnd; ++i) {
    if (c.peek() != CoordTokens::kBegin) {
      return InvalidInput(fmt::format("{}: point {} is not [x, y]", where, i));
    }
    c.Next();
    Vec2 v;
    for (double* xy : {&v.x, &v.y}) {
      if (c.peek() != CoordTokens::kNumber) {
        return InvalidInput(fmt::format("{}: point {} is not [x, y]", where, i));
      }
      *xy = c.Number();
    }
    while (c.peek() != CoordTokens::kEnd) c.Skip();  // a third coordinate, ...
    c.Next();
    if (!std::isfinite(v.x) || !std::isfinite(v.y)) {
      return InvalidInput(fmt::format("{}: point {} is not finite", where, i));
    }
    p.vertices.push_back(v);
  }
  c.Next();
  // GeoJSON closes rings by repeating the first point; drop it.
  if (p.vertices.size() >= 2 && p.vertices.front().x == p.vertices.back().x &&
      p.vertices.front().y == p.vertices.back().y) {
    p.vertices.pop_back();
  }
  if (p.vertices.size() < 3) {
    return InvalidInput(fmt::format("{}: polygon has {} distinct points, needs at least 3", where,
                                    p.vertices.size()));
  }
  p.vertices.shrink_to_fit();
  return p;
}

// The rings of a Polygon's or MultiPolygon's coordinates.
Status ParseRings(const CoordTokens& t, bool multi, const std::string& where,
                  std::vector<Polygon>* rings) {
  CoordCursor c(t);
  c.Next();  // the coordinates' '['
  size_t k = 0;
  auto ring_list = [&]() -> Status {
    while (c.peek() != CoordTokens::kEnd) {
      auto ring = ParseRing(c, fmt::format("{} ring {}", where, k++));
      if (!ring) return ring.status();
      rings->push_back(std::move(*ring));
    }
    c.Next();
    return Status::Ok();
  };
  if (!multi) return ring_list();
  while (c.peek() != CoordTokens::kEnd) {
    if (c.peek() != CoordTokens::kBegin) {
      return InvalidInput(where + ": MultiPolygon member is not an array");
    }
    c.Next();
    HEED_RETURN_IF_ERROR(ring_list());
  }
  return Status::Ok();
}

}  // namespace

std::string SitesOptions::Validate() const {
  if (max_vertices == 0) return "max_vertices must be > 0";
  return {};
}

namespace {
Result<std::vector<Site>> ParseSitesGeoJsonUnguarded(const std::string& text,
                                                     const std::string& path,
                                                     const SitesOptions& options) {
  nlohmann::json j;
  SitesSax sax(&j, 2 * options.max_vertices);
  if (!nlohmann::json::sax_parse(text, &sax)) {
    if (sax.too_many) {
      return InvalidInput(fmt::format(
          "{}: more than {} vertices ({} coordinate numbers) in the site polygons: too large "
          "(SitesOptions::max_vertices)",
          path, options.max_vertices, 2 * options.max_vertices));
    }
    std::string what = sax.error;
    const auto p = what.find("syntax error");
    if (p != std::string::npos) what = what.substr(p);
    return InvalidInput(
        fmt::format("{}:{}: malformed GeoJSON: {}", path, LineOf(text, sax.error_byte), what));
  }
  if (!j.is_object() || j.value("type", "") != "FeatureCollection" || !j.contains("features") ||
      !j["features"].is_array()) {
    return InvalidInput(
        fmt::format("{}: expected a GeoJSON FeatureCollection with 'features'", path));
  }
  std::vector<Site> sites;
  std::set<std::string> names;
  const auto& features = j["features"];
  for (size_t i = 0; i < features.size(); ++i) {
    const auto& f = features[i];
    const std::string where0 = fmt::format("{}: features[{}]", path, i);
    if (!f.is_object()) return InvalidInput(where0 + ": not an object");
    if (!f.contains("properties") || !f["properties"].is_object() ||
        !f["properties"].contains("name") || !f["properties"]["name"].is_string()) {
      return InvalidInput(where0 + ": missing properties.name");
    }
    Site s;
    s.name = f["properties"]["name"].get<std::string>();
    if (s.name.empty() || s.name.find_first_of("/,\n\"") != std::string::npos) {
      return InvalidInput(where0 +
                          ": properties.name must be non-empty and free of / , \" and newlines");
    }
    const std::string where = fmt::format("{} ('{}')", where0, s.name);
    if (!names.insert(s.name).second) return InvalidInput(where + ": site name used twice");
    if (!f.contains("geometry") || !f["geometry"].is_object()) {
      return InvalidInput(where + ": missing geometry");
    }
    const auto& g = f["geometry"];
    const std::string type = g.value("type", "");
    // "coordinates" holds the index of its tokens (SitesSax).
    const CoordTokens* coords = nullptr;
    if (g.contains("coordinates") && g["coordinates"].is_number_unsigned()) {
      coords = &sax.coords[g["coordinates"].get<size_t>()];
    }
    if (coords == nullptr || coords->kinds.empty() || coords->kinds[0] != CoordTokens::kBegin) {
      return InvalidInput(where + ": geometry has no coordinates");
    }
    if (type != "Polygon" && type != "MultiPolygon") {
      return InvalidInput(fmt::format("{}: geometry type '{}' is not Polygon", where, type));
    }
    HEED_RETURN_IF_ERROR(ParseRings(*coords, type == "MultiPolygon", where, &s.rings));
    if (s.rings.empty()) return InvalidInput(where + ": polygon has no rings");
    s.bounds = BoundingBox(s.rings[0]);
    for (const auto& r : s.rings) {
      const Box2 b = BoundingBox(r);
      s.bounds.min_x = std::min(s.bounds.min_x, b.min_x);
      s.bounds.min_y = std::min(s.bounds.min_y, b.min_y);
      s.bounds.max_x = std::max(s.bounds.max_x, b.max_x);
      s.bounds.max_y = std::max(s.bounds.max_y, b.max_y);
    }
    sites.push_back(std::move(s));
  }
  if (sites.empty())
    return InvalidInput(fmt::format("{}: the FeatureCollection has no features", path));
  return sites;
}

}  // namespace

Result<std::vector<Site>> ParseSitesGeoJson(const std::string& text, const std::string& path,
                                            const SitesOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: sites options: {}", path, e));
  }
  // A value of the wrong type where a key is read (`"version": "x"`, `"type": 3`) throws
  // nlohmann::json::type_error: bad input, not a crash. Out of memory (a limit below what
  // the file needs) is an error too, not an abort.
  try {
    return ParseSitesGeoJsonUnguarded(text, path, options);
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(fmt::format("{}: malformed GeoJSON: {}", path, e.what()));
  } catch (const std::bad_alloc&) {
    return InvalidInput(fmt::format("{}: too large to parse in the memory available ({} bytes)",
                                    path, text.size()));
  }
}

Result<std::vector<Site>> ReadSitesGeoJson(const std::string& path, const SitesOptions& options) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {  // a pipe, say: read as a stream (size-capped)
    auto text = ReadConfigFile(path, "sites GeoJSON", ConfigSyntax::kGeoJson);
    if (!text) return text.status();
    return ParseSitesGeoJson(*text, path, options);
  }
  const uintmax_t size = fs::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (!in || ec) return IoError(fmt::format("{}: cannot open", path));
  HEED_RETURN_IF_ERROR(CheckConfigSize(path, "sites GeoJSON", size, ConfigSyntax::kGeoJson));
  std::string text;
  try {
    text.resize(static_cast<size_t>(size));  // read in place: no second copy of the file
  } catch (const std::exception&) {
    return InvalidInput(
        fmt::format("{}: too large to read in the memory available ({} bytes)", path, size));
  }
  if (!in.read(text.data(), static_cast<std::streamsize>(size))) {
    return IoError(fmt::format("{}: cannot read", path));
  }
  return ParseSitesGeoJson(text, path, options);
}

Result<DriveFolderWriter> DriveFolderWriter::Create(const std::string& folder) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) return IoError(fmt::format("{}: cannot create folder ({})", folder, ec.message()));
  DriveFolderWriter w;
  w.folder_ = folder;
  w.head_ = std::fopen((fs::path(folder) / "head.csv").c_str(), "wb");
  w.objects_ = std::fopen((fs::path(folder) / "objects.csv").c_str(), "wb");
  w.ego_ = std::fopen((fs::path(folder) / "ego.csv").c_str(), "wb");
  if (w.head_ == nullptr || w.objects_ == nullptr || w.ego_ == nullptr) {
    return IoError(fmt::format("{}: cannot create CSV files", folder));
  }
  fmt::print(w.head_, "t,yaw_deg,pitch_deg,roll_deg,confidence\n");
  fmt::print(w.objects_, "t,id,class,x_m,y_m,width_m,length_m\n");
  fmt::print(w.ego_, "t,x_m,y_m,heading_rad,speed_mps\n");
  return w;
}

DriveFolderWriter::DriveFolderWriter(DriveFolderWriter&& o) noexcept
    : folder_(std::move(o.folder_)), head_(o.head_), objects_(o.objects_), ego_(o.ego_) {
  o.head_ = o.objects_ = o.ego_ = nullptr;
}

DriveFolderWriter::~DriveFolderWriter() {
  for (std::FILE* f : {head_, objects_, ego_}) {
    if (f != nullptr) std::fclose(f);
  }
}

void DriveFolderWriter::Write(const HeadSample& h) {
  if (std::isfinite(h.yaw_deg)) {
    fmt::print(head_, "{:.4f},{:.3f},{:.3f},{:.3f},{:.3f}\n", h.t, h.yaw_deg, h.pitch_deg,
               h.roll_deg, h.confidence);
  } else {
    fmt::print(head_, "{:.4f},,,,{:.3f}\n", h.t, h.confidence);
  }
}

void DriveFolderWriter::Write(const Detection& d, const char* class_name) {
  fmt::print(objects_, "{:.4f},{},{},{:.3f},{:.3f},{:.2f},{:.2f}\n", d.t, d.id, class_name, d.x_m,
             d.y_m, d.width_m, d.length_m);
}

void DriveFolderWriter::Write(const EgoPose& e) {
  fmt::print(ego_, "{:.4f},{:.3f},{:.3f},{:.5f},{:.3f}\n", e.t, e.x_m, e.y_m, e.heading_rad,
             e.speed_mps);
}

Status DriveFolderWriter::Finish(const DriveMeta& meta) {
  bool ok = true;
  for (std::FILE** f : {&head_, &objects_, &ego_}) {
    if (*f != nullptr) {
      ok = (std::fclose(*f) == 0) && ok;
      *f = nullptr;
    }
  }
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "drive" << YAML::Value << meta.drive << YAML::Key << "driver"
    << YAML::Value << meta.driver << YAML::Key << "eye_point_m" << YAML::Value << YAML::Flow
    << YAML::BeginSeq << meta.eye_point_m.x << meta.eye_point_m.y << YAML::EndSeq;
  if (!meta.laps.empty()) {
    y << YAML::Key << "laps" << YAML::Value << YAML::BeginSeq;
    for (const auto& l : meta.laps) {
      y << YAML::Flow << YAML::BeginMap << YAML::Key << "lap" << YAML::Value << l.lap << YAML::Key
        << "start" << YAML::Value << fmt::format("{:.4f}", l.start) << YAML::Key << "end"
        << YAML::Value << fmt::format("{:.4f}", l.end) << YAML::EndMap;
    }
    y << YAML::EndSeq;
  }
  y << YAML::EndMap;
  std::ofstream out(fs::path(folder_) / "drive.yaml");
  out << y.c_str() << "\n";
  ok = ok && static_cast<bool>(out);
  if (!ok) return IoError(fmt::format("{}: write failed", folder_));
  return Status::Ok();
}

Status WriteSitesGeoJson(const std::string& path, const std::vector<Site>& sites) {
  nlohmann::json fc = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
  for (const Site& s : sites) {
    nlohmann::json rings = nlohmann::json::array();
    for (const Polygon& r : s.rings) {
      nlohmann::json ring = nlohmann::json::array();
      for (const Vec2& v : r.vertices) ring.push_back({v.x, v.y});
      if (!r.vertices.empty()) ring.push_back({r.vertices[0].x, r.vertices[0].y});
      rings.push_back(ring);
    }
    fc["features"].push_back({{"type", "Feature"},
                              {"properties", {{"name", s.name}}},
                              {"geometry", {{"type", "Polygon"}, {"coordinates", rings}}}});
  }
  std::ofstream out(path);
  out << fc.dump(1) << "\n";
  if (!out) return IoError(fmt::format("{}: write failed", path));
  return Status::Ok();
}

}  // namespace heed::io
