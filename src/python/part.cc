// The part format: "heed-part" + format version, then every field of the analysis in a fixed
// order (integers as 64 bits, doubles bit for bit, strings and vectors with their length), then
// an FNV-1a hash of everything before it. Written and read on the same kind of machine (x86-64 /
// little-endian doubles); a part from another format version or a damaged one is refused, and
// the fleet recomputes it.
#include "src/python/part.h"

#include <cstdint>
#include <cstring>
#include <optional>
#include <type_traits>

namespace heed::python {
namespace {

constexpr char kMagic[] = "heed-part";  // 9 bytes, then the version
constexpr uint32_t kVersion = 1;

uint64_t Fnv1a(std::string_view s) {
  uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

class Writer {
 public:
  static constexpr bool kReading = false;
  void Bytes(const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }
  void U64(uint64_t v) { Bytes(&v, 8); }
  void I64(int64_t v) { Bytes(&v, 8); }
  void F64(double v) { Bytes(&v, 8); }
  void Str(const std::string& s) {
    U64(s.size());
    Bytes(s.data(), s.size());
  }
  std::string out;
};

class Reader {
 public:
  static constexpr bool kReading = true;
  explicit Reader(std::string_view in) : in_(in) {}
  bool Bytes(void* p, size_t n) {
    if (!ok || in_.size() - pos_ < n) {
      ok = false;
      return false;
    }
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  uint64_t U64() {
    uint64_t v = 0;
    Bytes(&v, 8);
    return v;
  }
  int64_t I64() {
    int64_t v = 0;
    Bytes(&v, 8);
    return v;
  }
  double F64() {
    double v = 0;
    Bytes(&v, 8);
    return v;
  }
  // A length that can still be read: each element takes at least `min_bytes`.
  size_t Count(size_t min_bytes) {
    const uint64_t n = U64();
    if (!ok || n > (in_.size() - pos_) / (min_bytes == 0 ? 1 : min_bytes)) {
      ok = false;
      return 0;
    }
    return static_cast<size_t>(n);
  }
  void Str(std::string& s) {
    const size_t n = Count(1);
    s.assign(n, '\0');
    if (n > 0) Bytes(s.data(), n);
  }
  size_t pos() const { return pos_; }
  bool ok = true;

 private:
  std::string_view in_;
  size_t pos_ = 0;
};

// Every field of a struct, in order (one list serves writing and reading).
template <class A>
void Fields(A& a, attention::Case& v);
template <class A>
void Fields(A& a, attention::ClassCounts& v);
template <class A>
void Fields(A& a, attention::CaseMetrics& v);
template <class A>
void Fields(A& a, attention::ObjectAngles& v);
template <class A>
void Fields(A& a, attention::DetectionGaze& v);
template <class A>
void Fields(A& a, attention::ObjectEvidence& v);
template <class A>
void Fields(A& a, attention::HeadCalibration& v);
template <class A>
void Fields(A& a, attention::ContentEvidence& v);
template <class A>
void Fields(A& a, attention::CaseEvidence& v);
template <class A>
void Fields(A& a, attention::CaseResult& v);
template <class A>
void Fields(A& a, attention::DriveSummary& v);
template <class A>
void Fields(A& a, Part& v);

template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};
template <class T>
struct IsVector : std::false_type {};
template <class T>
struct IsVector<std::vector<T>> : std::true_type {};

template <class A, class T>
void Io(A& a, T& v) {
  if constexpr (std::is_same_v<T, bool>) {
    if constexpr (A::kReading) {
      v = a.U64() != 0;
    } else {
      a.U64(v ? 1 : 0);
    }
  } else if constexpr (std::is_enum_v<T>) {
    if constexpr (A::kReading) {
      v = static_cast<T>(a.I64());
    } else {
      a.I64(static_cast<int64_t>(v));
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if constexpr (A::kReading) {
      v = a.F64();
    } else {
      a.F64(v);
    }
  } else if constexpr (std::is_integral_v<T> && std::is_signed_v<T>) {
    if constexpr (A::kReading) {
      v = static_cast<T>(a.I64());
    } else {
      a.I64(static_cast<int64_t>(v));
    }
  } else if constexpr (std::is_integral_v<T>) {
    if constexpr (A::kReading) {
      v = static_cast<T>(a.U64());
    } else {
      a.U64(static_cast<uint64_t>(v));
    }
  } else if constexpr (std::is_same_v<T, std::string>) {
    a.Str(v);
  } else if constexpr (IsOptional<T>::value) {
    bool has = v.has_value();
    Io(a, has);
    if constexpr (A::kReading) {
      if (has && a.ok) {
        v.emplace();
        Io(a, *v);
      } else {
        v.reset();
      }
    } else {
      if (has) Io(a, *v);
    }
  } else if constexpr (IsVector<T>::value) {
    if constexpr (A::kReading) {
      const size_t n = a.Count(8);
      v.assign(n, typename T::value_type{});
      for (size_t i = 0; i < n && a.ok; ++i) Io(a, v[i]);
    } else {
      a.U64(v.size());
      for (auto& e : v) Io(a, e);
    }
  } else {
    Fields(a, v);
  }
}

template <class A, class... T>
void All(A& a, T&... v) {
  (Io(a, v), ...);
}

template <class A>
void Fields(A& a, attention::Case& v) {
  All(a, v.id, v.drive, v.driver, v.site, v.lap, v.site_index, v.t_start, v.t_end, v.detections,
      v.n_head_samples);
}
template <class A>
void Fields(A& a, attention::ClassCounts& v) {
  All(a, v.n, v.n_nohead, v.n_fv, v.n_pv);
}
template <class A>
void Fields(A& a, attention::CaseMetrics& v) {
  All(a, v.vehicle, v.pedestrian, v.n_detections, v.n_unknown, v.vehicle_share, v.head_coverage);
}
template <class A>
void Fields(A& a, attention::ObjectAngles& v) {
  All(a, v.bearing_rad, v.half_width_rad, v.distance_m);
}
template <class A>
void Fields(A& a, attention::DetectionGaze& v) {
  All(a, v.index, v.t, v.cls, v.id, v.x_m, v.y_m, v.in_roi, v.has_head, v.head_yaw_rad, v.angles,
      v.zone);
}
template <class A>
void Fields(A& a, attention::ObjectEvidence& v) {
  All(a, v.id, v.cls, v.n_detections, v.first_seen_t, v.last_seen_t, v.fv_s, v.pv_s, v.directed_s,
      v.looked_at, v.first_glance_t, v.time_to_first_glance_s, v.unobserved_s, v.pursuit_s,
      v.min_distance_m, v.speed_mps, v.near_path, v.side, v.relevance);
}
template <class A>
void Fields(A& a, attention::HeadCalibration& v) {
  All(a, v.gain, v.lag_s, v.bias_deg, v.support_s);
}
template <class A>
void Fields(A& a, attention::ContentEvidence& v) {
  All(a, v.fixation_s, v.pursuit_share, v.still_user_share, v.ahead_share, v.nothing_share,
      v.unexplained_share, v.down_share, v.users_looked, v.nothing_looks, v.fixations);
  All(a, v.moving_user_share, v.static_user_share, v.look_left_s, v.look_right_s,
      v.demand_left_s, v.demand_right_s);
}
template <class A>
void Fields(A& a, attention::CaseEvidence& v) {
  All(a, v.evidence, v.evidence_left, v.evidence_right, v.evidence_vehicle, v.evidence_pedestrian,
      v.n_objects, v.mean_time_to_first_glance_s, v.pursuit_share, v.head_down_share,
      v.forward_hold_share, v.look_left_share, v.look_right_share, v.side_balance,
      v.attention_score, v.limiting);
  All(a, v.timing_score, v.timing_limiting, v.content_score);
  All(a, v.head_time_s, v.engaged_share, v.roi_engaged_share, v.incidental_share, v.ahead_share,
      v.nothing_share, v.rest_share, v.head_noise_deg, v.available_share, v.glance_rate_per_min,
      v.shift_rate_per_min, v.still_off_share, v.users_glanced, v.users_present,
      v.both_sides_demanded, v.engaged_left_share, v.engaged_right_share, v.present_left_share,
      v.present_right_share, v.saccade_share, v.calibration, v.content, v.objects);
}
// Every field of these structs must be in its Fields() above, or a part silently drops it (and
// the fleet's files differ from `heed analyze`'s): a struct whose size changes stops the build
// here until Fields() and the size below are updated together (x86-64 sizes).
#if defined(__x86_64__) && defined(__GLIBCXX__)
static_assert(sizeof(attention::CaseEvidence) == 536, "CaseEvidence changed: update Fields()");
static_assert(sizeof(attention::ContentEvidence) == 128, "ContentEvidence changed: update Fields()");
static_assert(sizeof(attention::ObjectEvidence) == 136, "ObjectEvidence changed: update Fields()");
static_assert(sizeof(attention::HeadCalibration) == 32, "HeadCalibration changed: update Fields()");
static_assert(sizeof(attention::CaseResult) == 864, "CaseResult changed: update Fields()");
static_assert(sizeof(attention::DriveSummary) == 144, "DriveSummary changed: update Fields()");
#endif
template <class A>
void Fields(A& a, attention::CaseResult& v) {
  All(a, v.c, v.metrics, v.detections, v.evidence);
}
template <class A>
void Fields(A& a, attention::DriveSummary& v) {
  All(a, v.drive, v.driver, v.source, v.n_head_rows, v.n_head_invalid, v.n_head_outliers,
      v.n_object_rows, v.n_unknown_class_rows, v.n_cases);
}
template <class A>
void Fields(A& a, Part& v) {
  All(a, v.path, v.analysis.summary, v.analysis.cases, v.warnings);
}

}  // namespace

std::string PartToBytes(const Part& part) {
  Writer w;
  w.Bytes(kMagic, sizeof(kMagic) - 1);
  const uint32_t version = kVersion;
  w.Bytes(&version, sizeof(version));
  Io(w, const_cast<Part&>(part));  // the writer only reads the fields
  w.U64(Fnv1a(w.out));
  return std::move(w.out);
}

Result<Part> PartFromBytes(std::string_view bytes, const std::string& what) {
  const size_t head = sizeof(kMagic) - 1 + sizeof(uint32_t);
  if (bytes.size() < head + 8 || bytes.substr(0, sizeof(kMagic) - 1) != kMagic) {
    return InvalidInput(what + ": not a heed part");
  }
  uint32_t version = 0;
  std::memcpy(&version, bytes.data() + sizeof(kMagic) - 1, sizeof(version));
  if (version != kVersion) {
    return InvalidInput(what + ": part format " + std::to_string(version) + ", this heed reads " +
                        std::to_string(kVersion));
  }
  uint64_t hash = 0;
  std::memcpy(&hash, bytes.data() + bytes.size() - 8, 8);
  const std::string_view body = bytes.substr(0, bytes.size() - 8);
  if (Fnv1a(body) != hash) return InvalidInput(what + ": damaged part (hash mismatch)");
  Reader r(body.substr(head));
  Part part;
  Io(r, part);
  if (!r.ok || r.pos() != body.size() - head) {
    return InvalidInput(what + ": damaged part (fields do not match its length)");
  }
  return part;
}

}  // namespace heed::python
