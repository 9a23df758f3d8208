// Test helper: reference decodings of the real recordings in ../shared/data/rosbags, written by
// independent decoders (tools/recording/ros1_golden.py: python3-rosbag/genpy;
// tools/mcap/cdr_golden.mjs: @mcap/core + @foxglove/rosmsg2-serialization), and a JSON
// comparison that names the first differing fields.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "src/testing/test_util.h"

namespace heed::recording::testing {

struct GoldenMessage {
  std::string topic;
  std::string type;
  std::string definition;
  nlohmann::ordered_json value;  // the reference decoder's values
  std::string bytes;             // the serialized message as stored
  std::string base;              // path prefix of msg_K.* (e.g. for msg_K.points)
};

inline std::string DataPath(const std::string& rel) {
  return std::string(HEED_SOURCE_DIR) + "/../shared/data/rosbags/" + rel;
}

// Runs `command`; a failure names the command (the test fails, it does not skip).
inline ::testing::AssertionResult RunCommand(const std::string& command) {
  const int rc = std::system((command + " >/dev/null").c_str());
  if (rc != 0) {
    return ::testing::AssertionFailure() << "command failed (" << rc << "): " << command;
  }
  return ::testing::AssertionSuccess();
}

inline ::testing::AssertionResult RequireFile(const std::string& path, const std::string& why) {
  if (std::filesystem::exists(path)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "missing " << path << " (" << why << ")";
}

inline std::vector<GoldenMessage> LoadGolden(const std::string& dir) {
  std::vector<GoldenMessage> out;
  const int count = std::atoi(heed::testing::ReadFile(dir + "/count.txt").c_str());
  for (int k = 0; k < count; ++k) {
    GoldenMessage m;
    m.base = dir + "/msg_" + std::to_string(k);
    const nlohmann::ordered_json j =
        nlohmann::ordered_json::parse(heed::testing::ReadFile(m.base + ".json"));
    m.topic = j.at("topic");
    m.type = j.at("type");
    m.definition = j.at("definition");
    m.value = j.at("value");
    m.bytes = heed::testing::ReadFile(m.base + ".bin");
    out.push_back(std::move(m));
  }
  return out;
}

// ROS 1: the first `max` messages of every topic of `bag` (a path under rosbags/).
inline std::vector<GoldenMessage> DumpRos1(const heed::testing::ScratchDir& scratch,
                                           const std::string& bag, int max, bool points = false) {
  const std::string dir = scratch.Sub("ros1_" + std::filesystem::path(bag).stem().string());
  EXPECT_TRUE(RequireFile("/usr/bin/python3", "Debian's python3 with python3-rosbag"));
  EXPECT_TRUE(RequireFile(DataPath(bag), "the shared test recordings"));
  EXPECT_TRUE(RunCommand("/usr/bin/python3 " + std::string(HEED_SOURCE_DIR) +
                         "/tools/recording/ros1_golden.py " + DataPath(bag) + " " + dir +
                         " --max " + std::to_string(max) + (points ? " --points" : "")));
  return LoadGolden(dir);
}

// ROS 2: the first `max` messages of every channel of an MCAP file under rosbags/.
inline std::vector<GoldenMessage> DumpMcap(const heed::testing::ScratchDir& scratch,
                                           const std::string& file, int max) {
  const std::string dir = scratch.Sub("mcap_" + std::filesystem::path(file).stem().string());
  const std::string tools = std::string(HEED_SOURCE_DIR) + "/tools/mcap";
  EXPECT_TRUE(RequireFile(tools + "/node_modules/@foxglove/rosmsg2-serialization",
                          "the npm reference packages (scripts/setup.sh)"));
  EXPECT_TRUE(RequireFile(DataPath(file), "the shared test recordings"));
  EXPECT_TRUE(RunCommand("cd " + tools + " && node cdr_golden.mjs " + DataPath(file) + " " + dir +
                         " --max " + std::to_string(max)));
  return LoadGolden(dir);
}

// Compares the reference values with heed's JSON. Integers must be equal; other numbers agree
// to 1e-7 relative (float32 values print as floats); a bool equals the number 0/1 (genpy
// decodes bool[] as numbers).
inline void CompareJson(const nlohmann::ordered_json& want, const nlohmann::ordered_json& got,
                        const std::string& path, int* failures) {
  if (*failures > 20) return;
  auto fail = [&](const std::string& why) {
    ++*failures;
    ADD_FAILURE() << path << ": " << why << " (want " << want.dump().substr(0, 200) << ", got "
                  << got.dump().substr(0, 200) << ")";
  };
  const auto as_number = [](const nlohmann::ordered_json& j) {
    return j.is_boolean() ? (j.get<bool>() ? 1.0 : 0.0) : j.get<double>();
  };
  if ((want.is_number() || want.is_boolean()) && (got.is_number() || got.is_boolean())) {
    if (want.is_number_integer() && got.is_number_integer()) {
      const bool equal = want.is_number_unsigned() && got.is_number_unsigned()
                             ? want.get<uint64_t>() == got.get<uint64_t>()
                             : want.get<int64_t>() == got.get<int64_t>();
      if (!equal) fail("integers differ");
      return;
    }
    const double a = as_number(want), b = as_number(got);
    if (std::abs(a - b) > 1e-7 * std::max({1.0, std::abs(a), std::abs(b)})) {
      fail("numbers differ");
    }
    return;
  }
  if (want.type() != got.type()) return fail("types differ");
  if (want.is_array()) {
    if (want.size() != got.size()) return fail("array sizes differ");
    for (size_t i = 0; i < want.size(); ++i) {
      CompareJson(want[i], got[i], path + "[" + std::to_string(i) + "]", failures);
    }
    return;
  }
  if (want.is_object()) {
    if (want.size() != got.size()) return fail("field counts differ");
    auto g = got.begin();
    for (auto w = want.begin(); w != want.end(); ++w, ++g) {
      if (w.key() != g.key()) return fail("field '" + w.key() + "' vs '" + g.key() + "'");
      CompareJson(w.value(), g.value(), path + "." + w.key(), failures);
    }
    return;
  }
  if (want != got) fail("values differ");
}

}  // namespace heed::recording::testing
