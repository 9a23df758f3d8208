#include "heed/monitor/replay.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>

#include "heed/core/csv.h"
#include "heed/io/drive_folder.h"

namespace heed::monitor {
namespace fs = std::filesystem;

// One CSV file of the drive with its columns and a lookahead row.
struct DriveStream::Source {
  enum Which { kEgo = 0, kObjects = 1, kHead = 2 } which = kHead;
  std::unique_ptr<CsvReader> reader;
  int c[7] = {-1, -1, -1, -1, -1, -1, -1};
  bool have = false;          // a lookahead row is present
  bool done = false;
  double t = kNaN;            // time of the lookahead row
  double prev_t = kNaN;
  size_t rows = 0;
  HeadSample head;
  EgoPose ego;
  Detection det;
};

DriveStream::~DriveStream() = default;

Result<std::unique_ptr<DriveStream>> DriveStream::Open(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) {
    return IoError(fmt::format("{}: not a drive folder (no such directory)", folder));
  }
  std::unique_ptr<DriveStream> s(new DriveStream());
  struct Spec {
    const char* file;
    std::vector<const char*> required, optional;
  };
  const Spec specs[3] = {
      {"ego.csv", {"t", "x_m", "y_m", "heading_rad"}, {"speed_mps"}},
      {"objects.csv", {"t", "class", "x_m", "y_m"}, {"id", "width_m", "length_m"}},
      {"head.csv", {"t", "yaw_deg"}, {"pitch_deg", "roll_deg", "confidence"}},
  };
  // Opened in the order the batch reader reports them: head, objects, ego.
  for (int k : {2, 1, 0}) {
    auto src = std::make_unique<Source>();
    src->which = static_cast<Source::Which>(k);
    auto r = CsvReader::Open((fs::path(folder) / specs[k].file).string());
    if (!r) return r.status();
    src->reader = std::move(*r);
    int i = 0;
    for (const char* name : specs[k].required) {
      auto col = src->reader->RequireColumn(name);
      if (!col) return col.status();
      src->c[i++] = *col;
    }
    for (const char* name : specs[k].optional) src->c[i++] = src->reader->Column(name);
    s->src_[static_cast<size_t>(k)] = std::move(src);
  }
  for (size_t k : {2u, 1u, 0u}) {
    if (!s->Fill(k)) {
      if (!s->status_.ok()) return s->status_;
      if (k != Source::kObjects) {
        return InvalidInput(
            fmt::format("{}: no data rows after the header", s->src_[k]->reader->path()));
      }
    }
  }
  return s;
}

bool DriveStream::Fill(size_t k) {
  Source& s = *src_[k];
  CsvReader& r = *s.reader;
  s.have = false;
  if (s.done) return false;
  if (!r.Next()) {
    s.done = true;
    status_ = r.status();
    return false;
  }
  auto number = [&](int col, double* out, const double* empty) {
    if (r.TryDouble(col, out)) return true;
    auto v = r.Double(col, empty);
    if (!v) {
      status_ = v.status();
      return false;
    }
    *out = *v;
    return true;
  };
  const double nan = kNaN, one = 1.0;
  double t = 0.0;
  if (!number(s.c[0], &t, nullptr)) return false;
  const bool strictly = s.which != Source::kObjects;
  if (!std::isfinite(t)) {
    status_ = r.RowError(s.c[0], fmt::format("time is not finite ({})", t));
    return false;
  }
  if (s.rows > 0 && (t < s.prev_t || (strictly && t == s.prev_t))) {
    status_ = t == s.prev_t ? r.RowError(s.c[0], fmt::format("duplicate time {:.6f}", t))
                            : r.RowError(s.c[0], fmt::format("time goes backwards ({:.6f} after "
                                                             "{:.6f}); rows must be sorted by time",
                                                             t, s.prev_t));
    return false;
  }
  auto finite = [&](int col, double* out) {
    if (!number(col, out, nullptr)) return false;
    if (std::isfinite(*out)) return true;
    status_ = r.RowError(col, fmt::format("value is not finite ({})", *out));
    return false;
  };
  switch (s.which) {
    case Source::kHead: {
      HeadSample& h = s.head;
      h = HeadSample{};
      h.t = t;
      if (!number(s.c[1], &h.yaw_deg, &nan)) return false;
      if (s.c[2] >= 0 && !number(s.c[2], &h.pitch_deg, &nan)) return false;
      if (s.c[3] >= 0 && !number(s.c[3], &h.roll_deg, &nan)) return false;
      if (s.c[4] >= 0 && !number(s.c[4], &h.confidence, &one)) return false;
      if (std::isnan(h.confidence) || h.confidence < 0.0 || h.confidence > 1.0) {
        status_ = r.RowError(s.c[4], fmt::format("confidence {} is outside [0, 1]", h.confidence));
        return false;
      }
      break;
    }
    case Source::kObjects: {
      Detection& d = s.det;
      d = Detection{};
      d.t = t;
      d.cls = ParseObjectClass(r.Field(s.c[1]));
      if (d.cls == ObjectClass::kUnknown) ++unknown_rows_;
      if (!finite(s.c[2], &d.x_m) || !finite(s.c[3], &d.y_m)) return false;
      if (s.c[4] >= 0) {
        const long long no_id = -1;
        auto id = r.Int(s.c[4], &no_id);
        if (!id) {
          status_ = id.status();
          return false;
        }
        d.id = *id;
      }
      if (s.c[5] >= 0 && !number(s.c[5], &d.width_m, &nan)) return false;
      if (s.c[6] >= 0 && !number(s.c[6], &d.length_m, &nan)) return false;
      break;
    }
    case Source::kEgo: {
      EgoPose& e = s.ego;
      e = EgoPose{};
      e.t = t;
      if (!finite(s.c[1], &e.x_m) || !finite(s.c[2], &e.y_m) || !finite(s.c[3], &e.heading_rad)) {
        return false;
      }
      if (s.c[4] >= 0 && !number(s.c[4], &e.speed_mps, &nan)) return false;
      break;
    }
  }
  s.t = t;
  s.prev_t = t;
  ++s.rows;
  s.have = true;
  return true;
}

bool DriveStream::Next(StreamItem* item) {
  if (!status_.ok()) return false;
  // The earliest lookahead; ties go ego, objects, head (the order of src_).
  size_t best = src_.size();
  for (size_t k = 0; k < src_.size(); ++k) {
    if (src_[k]->have && (best == src_.size() || src_[k]->t < src_[best]->t)) best = k;
  }
  if (best == src_.size()) return false;
  Source& s = *src_[best];
  item->t = s.t;
  switch (s.which) {
    case Source::kHead:
      item->type = StreamItem::Type::kHead;
      item->head = s.head;
      Fill(best);
      break;
    case Source::kEgo:
      item->type = StreamItem::Type::kEgo;
      item->ego = s.ego;
      Fill(best);
      break;
    case Source::kObjects: {
      item->type = StreamItem::Type::kStep;
      item->step.clear();
      const double t = s.t;
      while (s.have && s.t == t) {
        item->step.push_back(s.det);
        Fill(best);
      }
      break;
    }
  }
  return status_.ok();
}

void LatencyHistogram::Add(double seconds) {
  ++count_;
  if (!(seconds > 1e-9)) {
    ++bins_[0];
    return;
  }
  const double x = std::log10(seconds / 1e-9) * kBinsPerDecade;
  const size_t bin = std::min(bins_.size() - 1, static_cast<size_t>(x) + 1);
  ++bins_[bin];
}

double LatencyHistogram::Quantile(double q) const {
  if (count_ == 0) return 0.0;
  const double rank = std::clamp(q, 0.0, 1.0) * static_cast<double>(count_ - 1);
  uint64_t seen = 0;
  for (size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (static_cast<double>(seen) > rank) {
      if (b == 0) return 1e-9;
      return 1e-9 * std::pow(10.0, (static_cast<double>(b) - 0.5) / kBinsPerDecade);
    }
  }
  return 1e-9 * std::pow(10.0, static_cast<double>(kDecades));
}

std::string ReplayOptions::Validate() const {
  if (!(speed > 0.0) || !std::isfinite(speed)) return "speed must be > 0";
  return {};
}

bool DriveItems::Next(StreamItem* item) {
  const double inf = std::numeric_limits<double>::infinity();
  const double te = ego_ < d_.ego.size() ? d_.ego[ego_].t : inf;
  const double to = objects_ < d_.objects.size() ? d_.objects[objects_].t : inf;
  const double th = head_ < d_.head.size() ? d_.head[head_].t : inf;
  if (te == inf && to == inf && th == inf) return false;
  if (te <= to && te <= th) {
    item->type = StreamItem::Type::kEgo;
    item->t = te;
    item->ego = d_.ego[ego_++];
  } else if (to <= th) {
    item->type = StreamItem::Type::kStep;
    item->t = to;
    item->step.clear();
    while (objects_ < d_.objects.size() && d_.objects[objects_].t == to) {
      item->step.push_back(d_.objects[objects_++]);
    }
  } else {
    item->type = StreamItem::Type::kHead;
    item->t = th;
    item->head = d_.head[head_++];
  }
  return true;
}

Result<ReplaySummary> Replay(ItemSource& source, const MonitorOptions& options,
                             const std::vector<Site>& sites, Vec2 eye_m, const ReplayOptions& replay,
                             const EventSink& sink, const StateHook& hook) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("monitor options: " + e);
  }
  if (const std::string e = replay.Validate(); !e.empty()) return InvalidInput("replay: " + e);
  Monitor monitor(options, sites, eye_m);
  ReplaySummary summary;
  using Clock = std::chrono::steady_clock;
  const Clock::time_point wall0 = Clock::now();
  StreamItem item;
  while (source.Next(&item)) {
    if (replay.realtime) {
      if (std::isnan(summary.first_t)) summary.first_t = item.t;
      const auto due = wall0 + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>((item.t - summary.first_t) /
                                                                 replay.speed));
      std::this_thread::sleep_until(due);
    }
    const Clock::time_point received = Clock::now();
    Status st;
    switch (item.type) {
      case StreamItem::Type::kHead:
        st = monitor.OnHead(item.head);
        break;
      case StreamItem::Type::kStep:
        st = monitor.OnPerception(item.t, item.step);
        break;
      case StreamItem::Type::kEgo:
        st = monitor.OnEgo(item.ego);
        break;
    }
    if (!st.ok()) return st.WithContext(fmt::format("input {}", summary.messages + 1));
    std::vector<MonitorEvent> events = monitor.TakeEvents();
    summary.latency.Add(std::chrono::duration<double>(Clock::now() - received).count());
    ++summary.messages;
    if (std::isnan(summary.first_t)) summary.first_t = item.t;
    summary.last_t = item.t;
    if (!events.empty()) {
      summary.events += events.size();
      if (sink) HEED_RETURN_IF_ERROR(sink(events));
    }
    if (hook) hook(monitor);
  }
  if (!source.status().ok()) return source.status();
  summary.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  return summary;
}

Result<ReplaySummary> ReplayDrive(const std::string& folder, const MonitorOptions& options,
                                  const std::vector<Site>& sites, const ReplayOptions& replay,
                                  const EventSink& sink, const StateHook& hook) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("monitor options: " + e);
  }
  auto meta = io::ReadDriveMeta(folder);
  if (!meta) return meta.status();
  auto stream = DriveStream::Open(folder);
  if (!stream) return stream.status();
  auto summary = Replay(**stream, options, sites, meta->eye_point_m, replay, sink, hook);
  if (!summary) return summary.status();
  summary->unknown_class_rows = (*stream)->unknown_class_rows();
  return summary;
}

}  // namespace heed::monitor
