// ROS 1 bag readers compared in one run: heed's OpenRosBag against Debian's rosbag_storage (the
// official C++ reader, librosbag-storage-dev), each reading every message of the same bags
// (the raw bytes of each message copied out once, a checksum over them so nothing is skipped).
//
//   heed_bag_bench --make DIR [--mb 200]   write DIR/big_none.bag and DIR/big_lz4.bag (once)
//                                          from the messages of robot_localization_test1.bag,
//                                          repeated with shifted times
//   heed_bag_bench BAG...                  best of 3 reads (by CPU time) with each reader, and
//                                          the ratio of their CPU times
//   heed_bag_bench --heed-decode BAG       one heed read + Decode() of every message with the
//                                          schema parsed from the bag's definitions:
//                                          "seconds messages" (for bag_vs_python.sh)
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <ros/serialization.h>

#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "heed/recording/bag.h"
#include "heed/recording/bag_writer.h"
#include "heed/recording/message.h"

namespace {

using heed::recording::RawMessage;

struct Run {
  double seconds = 0;      // wall clock
  double cpu_seconds = 0;  // this process's CPU time (robust when the 2 cores are shared)
  uint64_t messages = 0;
  uint64_t bytes = 0;
  uint64_t checksum = 0;
};

uint64_t Mix(uint64_t h, const uint8_t* p, size_t n) {
  // Touch every byte (FNV-1a on 8-byte words) so a reader cannot skip the data.
  for (size_t i = 0; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ w) * 1099511628211ull;
  }
  return h ^ n;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
double Cpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// decode = false: copies each message's bytes out once (what the rosbag_storage run does);
// decode = true: decodes every message into a Value tree (what `heed inspect --jsonl` does
// before writing JSON), as python3-rosbag's read_messages deserializes every message with genpy.
Run HeedRead(const std::string& path, bool decode) {
  Run r;
  const double t0 = Now(), c0 = Cpu();
  auto die = [](const std::string& what) {
    std::fprintf(stderr, "%s\n", what.c_str());
    std::exit(1);
  };
  auto rec = heed::recording::OpenRosBag(path);
  if (!rec.ok()) die(rec.status().message());
  std::vector<heed::recording::MessageSchema> schemas;
  for (const auto& t : (*rec)->topics()) {
    if (!decode) break;
    auto s = heed::recording::ParseSchema(t.type, t.definition, t.format);
    if (!s.ok()) die(t.name + ": " + s.status().message());
    schemas.push_back(std::move(*s));
  }
  std::vector<uint8_t> copy;
  auto s = (*rec)->Read({}, [&](const RawMessage& m) {
    if (decode) {
      auto v = heed::recording::Decode(schemas[m.topic], m.data);
      if (!v.ok()) return v.status();
      r.checksum += v->items.size();
    } else {
      copy.assign(m.data.begin(), m.data.end());
      r.checksum = Mix(r.checksum, copy.data(), copy.size());
    }
    ++r.messages;
    r.bytes += m.data.size();
    return heed::Status::Ok();
  });
  if (!s.ok()) die(s.status().message());
  r.seconds = Now() - t0;
  r.cpu_seconds = Cpu() - c0;
  return r;
}

Run RosbagStorageRead(const std::string& path) {
  Run r;
  const double t0 = Now(), c0 = Cpu();
  rosbag::Bag bag;
  bag.open(path, rosbag::bagmode::Read);
  rosbag::View view(bag);
  std::vector<uint8_t> copy;
  for (const rosbag::MessageInstance& m : view) {
    copy.resize(m.size());
    ros::serialization::OStream out(copy.data(), static_cast<uint32_t>(copy.size()));
    m.write(out);
    r.checksum = Mix(r.checksum, copy.data(), copy.size());
    ++r.messages;
    r.bytes += copy.size();
  }
  bag.close();
  r.seconds = Now() - t0;
  r.cpu_seconds = Cpu() - c0;
  return r;
}

Run Best(const std::function<Run()>& f) {
  Run best = f();
  for (int i = 0; i < 2; ++i) {
    Run r = f();
    if (r.cpu_seconds < best.cpu_seconds) best = r;
  }
  return best;
}

// Writes the big bags from robot_localization_test1.bag's messages, lap after lap.
int Make(const std::string& dir, double mb) {
  const std::string src = std::string(HEED_SOURCE_DIR) +
                          "/../shared/data/rosbags/robot_localization_test1.bag";
  auto rec = heed::recording::OpenRosBag(src);
  if (!rec.ok()) {
    std::fprintf(stderr, "%s\n", rec.status().message().c_str());
    return 1;
  }
  std::filesystem::create_directories(dir);
  for (const std::string compression : {"none", "lz4"}) {
    const std::string out = dir + "/big_" + compression + ".bag";
    if (std::filesystem::exists(out)) continue;
    heed::recording::BagWriterOptions o;
    o.compression = compression;
    auto w = heed::recording::BagWriter::Create(out, o);
    if (!w.ok()) return std::fprintf(stderr, "%s\n", w.status().message().c_str()), 1;
    std::vector<uint32_t> conn;
    for (const auto& t : (*rec)->topics()) {
      conn.push_back(*(*w)->AddConnection({t.name, t.type, t.md5sum, t.definition, "", false}));
    }
    const auto& topics = (*rec)->topics();
    int64_t first = INT64_MAX, last = 0;
    for (const auto& t : topics) {
      first = std::min(first, t.first_log_time_ns);
      last = std::max(last, t.last_log_time_ns);
    }
    uint64_t raw = 0;
    for (int lap = 0; raw < mb * 1e6; ++lap) {
      const int64_t shift = lap * (last - first + 1000000000);
      auto s = (*rec)->Read({}, [&](const RawMessage& m) {
        raw += m.data.size();
        return (*w)->Write(conn[m.topic], m.log_time_ns + shift, m.data);
      });
      if (!s.ok()) return std::fprintf(stderr, "%s\n", s.status().message().c_str()), 1;
    }
    auto sum = (*w)->Close();
    if (!sum.ok()) return std::fprintf(stderr, "%s\n", sum.status().message().c_str()), 1;
    std::printf("%s: %llu messages, %.1f MB of messages, %.1f MB file, %u chunks\n",
                out.c_str(), static_cast<unsigned long long>(sum->messages), raw / 1e6,
                sum->bytes / 1e6, sum->chunks);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() >= 2 && args[0] == "--make") {
    const double mb = args.size() >= 4 && args[2] == "--mb" ? std::stod(args[3]) : 200.0;
    return Make(args[1], mb);
  }
  if (args.size() == 2 && args[0] == "--heed-decode") {
    const Run r = HeedRead(args[1], true);
    std::printf("%.6f %.6f %llu\n", r.seconds, r.cpu_seconds,
                static_cast<unsigned long long>(r.messages));
    return 0;
  }
  if (args.empty()) {
    std::fprintf(stderr, "usage: heed_bag_bench --make DIR [--mb N] | BAG... | --heed-decode BAG\n");
    return 2;
  }
  std::printf("%-30s %8s %7s %13s %13s %11s %11s %7s\n", "bag", "messages", "MB",
              "heed wall/cpu", "rosbag w/cpu", "heed msg/s", "rosbag m/s", "ratio");
  for (const std::string& path : args) {
    const Run h = Best([&] { return HeedRead(path, false); });
    const Run r = Best([&] { return RosbagStorageRead(path); });
    if (h.messages != r.messages || h.bytes != r.bytes) {
      std::fprintf(stderr, "%s: the readers disagree: %llu vs %llu messages\n", path.c_str(),
                   static_cast<unsigned long long>(h.messages),
                   static_cast<unsigned long long>(r.messages));
      return 1;
    }
    // msg/s and the ratio from CPU time (best of 3 each).
    std::printf("%-30s %8llu %7.1f %6.3f/%6.3f %6.3f/%6.3f %11.0f %11.0f %6.2fx\n",
                std::filesystem::path(path).filename().c_str(),
                static_cast<unsigned long long>(h.messages), h.bytes / 1e6, h.seconds,
                h.cpu_seconds, r.seconds, r.cpu_seconds, h.messages / h.cpu_seconds,
                r.messages / r.cpu_seconds, r.cpu_seconds / h.cpu_seconds);
  }
  return 0;
}
