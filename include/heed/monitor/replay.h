// docs/method.md M11 replay: a drive folder (M2) streamed whole in time order into the monitor --
// head.csv, objects.csv (one perception step per time) and ego.csv merged by time, laps and the
// gaps between them included -- as fast as possible or paced by the data's clock. Memory stays
// flat: the files are read row by row, never whole.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/monitor/monitor.h"

namespace heed {
class CsvReader;
}

namespace heed::monitor {

// One input of the merged stream.
struct StreamItem {
  enum class Type : uint8_t { kEgo = 0, kStep = 1, kHead = 2 } type = Type::kHead;
  double t = 0.0;
  HeadSample head;
  EgoPose ego;
  std::vector<Detection> step;  // every detection of one time (unknown classes included)
};

// A source of inputs in time order (at equal times: ego pose, then the perception step, then
// the head sample, so that a sample sees the step of its own time).
class ItemSource {
 public:
  virtual ~ItemSource() = default;
  // The next item; false at the end or on an error (then status() is not ok).
  virtual bool Next(StreamItem* item) = 0;
  virtual const Status& status() const = 0;
};

// The rows of an in-memory drive (M2 order: head and ego strictly increasing, objects
// non-decreasing in t), merged by time.
class DriveItems : public ItemSource {
 public:
  explicit DriveItems(const Drive& drive) : d_(drive) {}
  bool Next(StreamItem* item) override;
  const Status& status() const override { return status_; }

 private:
  const Drive& d_;
  size_t head_ = 0, objects_ = 0, ego_ = 0;
  Status status_;
};

// Reads a drive folder's three CSV files row by row and yields their rows merged by time.
// Errors name the file, the line and the column.
class DriveStream : public ItemSource {
 public:
  static Result<std::unique_ptr<DriveStream>> Open(const std::string& folder);
  ~DriveStream();
  DriveStream(const DriveStream&) = delete;
  DriveStream& operator=(const DriveStream&) = delete;
  bool Next(StreamItem* item) override;
  const Status& status() const override { return status_; }
  size_t unknown_class_rows() const { return unknown_rows_; }

 private:
  DriveStream() = default;
  struct Source;
  bool Fill(size_t k);  // reads the next row of source k into its lookahead
  std::array<std::unique_ptr<Source>, 3> src_;
  Status status_;
  size_t unknown_rows_ = 0;
};

// Latency of each message from receipt to decision, in log-spaced bins (memory stays flat).
class LatencyHistogram {
 public:
  void Add(double seconds);
  size_t count() const { return count_; }
  // The q-quantile (0..1) in seconds, the geometric middle of its bin; 0 when empty.
  double Quantile(double q) const;

 private:
  static constexpr int kBinsPerDecade = 100;
  static constexpr int kDecades = 10;  // 1 ns .. 10 s
  std::array<uint64_t, kBinsPerDecade * kDecades + 2> bins_{};
  size_t count_ = 0;
};

struct ReplayOptions {
  bool realtime = false;     // paced by the data's clock
  double speed = 1.0;        // with realtime: data seconds per wall second
  std::string Validate() const;
};

struct ReplaySummary {
  size_t messages = 0;       // head samples + perception steps + ego poses
  size_t events = 0;
  double first_t = kNaN, last_t = kNaN;  // data time covered
  double wall_s = 0.0;
  size_t unknown_class_rows = 0;
  LatencyHistogram latency;
};

// Called with each batch of new events (in time order), and after every message with the engine
// (for a live display). Either may be empty.
using EventSink = std::function<Status(const std::vector<MonitorEvent>&)>;
using StateHook = std::function<void(const Monitor&)>;

// Replays the items of `source` into a monitor built from `options`, `sites` and `eye_m`.
Result<ReplaySummary> Replay(ItemSource& source, const MonitorOptions& options,
                             const std::vector<Site>& sites, Vec2 eye_m, const ReplayOptions& replay,
                             const EventSink& sink, const StateHook& hook = {});

// Replays `folder` into a monitor built from `options`, `sites` and the folder's drive.yaml eye
// point. Errors in the data stop the replay and come back as a Status.
Result<ReplaySummary> ReplayDrive(const std::string& folder, const MonitorOptions& options,
                                  const std::vector<Site>& sites, const ReplayOptions& replay,
                                  const EventSink& sink, const StateHook& hook = {});

}  // namespace heed::monitor
