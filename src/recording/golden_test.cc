// Golden tests: heed's run-time decoder against independent reference decoders on the real
// recordings (see golden_test_util.h).
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cstring>
#include <map>
#include <set>
#include <string>

#include "golden_test_util.h"
#include "heed/recording/message.h"

namespace heed::recording {
namespace {

using testing::GoldenMessage;

std::span<const uint8_t> Bytes(const GoldenMessage& m) {
  return {reinterpret_cast<const uint8_t*>(m.bytes.data()), m.bytes.size()};
}

// Decodes every message with the definition it came with and compares all fields.
void ExpectSameAsReference(const std::vector<GoldenMessage>& golden, WireFormat format,
                           std::set<std::string>* types = nullptr) {
  ASSERT_FALSE(golden.empty());
  std::map<std::string, MessageSchema> schemas;
  for (const GoldenMessage& m : golden) {
    SCOPED_TRACE(m.topic + " (" + m.type + ")");
    auto it = schemas.find(m.topic);
    if (it == schemas.end()) {
      auto s = ParseSchema(m.type, m.definition, format);
      ASSERT_TRUE(s.ok()) << s.status().message();
      it = schemas.emplace(m.topic, std::move(*s)).first;
    }
    auto v = Decode(it->second, Bytes(m));
    ASSERT_TRUE(v.ok()) << v.status().message();
    std::string json;
    AppendJson(*v, format, &json);
    const auto got = nlohmann::ordered_json::parse(json, nullptr, /*allow_exceptions=*/false);
    ASSERT_FALSE(got.is_discarded()) << "not JSON: " << json.substr(0, 300);
    int failures = 0;
    testing::CompareJson(m.value, got, m.type, &failures);
    ASSERT_EQ(failures, 0);
    if (types != nullptr) types->insert(m.type);
  }
}

TEST(GoldenRos1, EmbagArraysEveryPrimitiveArray) {
  heed::testing::ScratchDir scratch;
  const auto golden = testing::DumpRos1(scratch, "embag_array_test.bag", 100);
  ASSERT_EQ(golden.size(), 20u);
  EXPECT_EQ(golden[0].type, "basic_msgs/Arrays");
  ExpectSameAsReference(golden, WireFormat::kRos1);
  // A spot check independent of the JSON path: message 7's static uint64 array.
  auto s = ParseSchema(golden[7].type, golden[7].definition, WireFormat::kRos1);
  ASSERT_TRUE(s.ok());
  auto v = Decode(*s, Bytes(golden[7]));
  ASSERT_TRUE(v.ok());
  const Value* a = v->Field("index_multiples_as_static_uint64_array");
  ASSERT_NE(a, nullptr);
  ASSERT_EQ(a->kind, Value::Kind::kPrimitiveArray);
  const auto& want = golden[7].value["index_multiples_as_static_uint64_array"];
  ASSERT_EQ(a->count, want.size());
  for (size_t i = 0; i < a->count; ++i) {
    EXPECT_EQ(a->ArrayElement(i), want[i].get<double>()) << i;
  }
}

TEST(GoldenRos1, EmbagPointCloud2Points) {
  heed::testing::ScratchDir scratch;
  const auto golden = testing::DumpRos1(scratch, "embag_test.bag", 5, /*points=*/true);
  std::set<std::string> types;
  ExpectSameAsReference(golden, WireFormat::kRos1, &types);
  EXPECT_EQ(types, (std::set<std::string>{"sensor_msgs/PointCloud2", "sensor_msgs/LaserScan",
                                          "nav_msgs/Odometry"}));
  int clouds = 0;
  for (const GoldenMessage& m : golden) {
    if (m.type != "sensor_msgs/PointCloud2") continue;
    ++clouds;
    auto s = ParseSchema(m.type, m.definition, WireFormat::kRos1);
    ASSERT_TRUE(s.ok());
    auto v = Decode(*s, Bytes(m));
    ASSERT_TRUE(v.ok()) << v.status().message();
    const Value* data = v->Field("data");
    ASSERT_EQ(data->kind, Value::Kind::kPrimitiveArray);
    // The point data is a view into the message bytes, not a copy.
    EXPECT_EQ(data->bytes.data(), Bytes(m).data() + (Bytes(m).size() - data->count - 1));
    const size_t step = static_cast<size_t>(*v->Field("point_step")->AsDouble());
    const size_t n =
        static_cast<size_t>(*v->Find("width")->AsDouble() * *v->Find("height")->AsDouble());
    std::map<std::string, size_t> offset;
    for (const Value& f : v->Field("fields")->items) {
      offset[std::string(f.Field("name")->str)] =
          static_cast<size_t>(*f.Field("offset")->AsDouble());
    }
    const std::string points = heed::testing::ReadFile(m.base + ".points");
    ASSERT_EQ(points.size(), n * 4 * sizeof(double));
    EXPECT_GT(n, 35000u);
    size_t mismatches = 0;
    for (size_t i = 0; i < n; ++i) {
      const char* names[] = {"x", "y", "z", "intensity"};
      for (size_t c = 0; c < 4; ++c) {
        float got;
        std::memcpy(&got, data->bytes.data() + i * step + offset[names[c]], 4);
        double want;
        std::memcpy(&want, points.data() + (i * 4 + c) * sizeof(double), sizeof(double));
        const bool same = (std::isnan(want) && std::isnan(got)) || want == double{got};
        mismatches += same ? 0 : 1;
      }
    }
    EXPECT_EQ(mismatches, 0u);
  }
  EXPECT_EQ(clouds, 5);
}

TEST(GoldenRos1, OtherBags) {
  heed::testing::ScratchDir scratch;
  std::set<std::string> types;
  for (const char* bag :
       {"example.bag", "robot_localization_test1.bag", "evo_tf_example.bag", "embag_test_2.bag"}) {
    SCOPED_TRACE(bag);
    ExpectSameAsReference(testing::DumpRos1(scratch, bag, 15), WireFormat::kRos1, &types);
  }
  for (const char* t :
       {"tf/tfMessage", "rosgraph_msgs/Log", "geometry_msgs/Twist", "sensor_msgs/Imu",
        "sensor_msgs/NavSatFix", "nav_msgs/Odometry", "tf2_msgs/TFMessage", "std_msgs/String"}) {
    EXPECT_TRUE(types.count(t)) << "no " << t << " among the golden messages";
  }
}

TEST(GoldenRos2, CdrTestArraysAndBasicTypes) {
  heed::testing::ScratchDir scratch;
  const auto golden = testing::DumpMcap(scratch, "ros2/cdr_test/cdr_test_0.mcap", 100);
  ASSERT_EQ(golden.size(), 7u);
  std::set<std::string> types;
  ExpectSameAsReference(golden, WireFormat::kCdr, &types);
  EXPECT_EQ(types, (std::set<std::string>{"test_msgs/msg/Arrays", "test_msgs/msg/BasicTypes"}));
}

TEST(GoldenRos2, OtherRecordings) {
  heed::testing::ScratchDir scratch;
  std::set<std::string> types;
  for (const char* f : {"ros2/talker/talker.mcap", "ros2/convert_a/rewriter_a_0.mcap",
                        "ros2/only_topics.mcap", "ros2/test_bag_for_seek/test_bag_for_seek_0.mcap",
                        "ros2/bag_with_topics_and_service_events/"
                        "bag_with_topics_and_service_events.mcap"}) {
    SCOPED_TRACE(f);
    ExpectSameAsReference(testing::DumpMcap(scratch, f, 20), WireFormat::kCdr, &types);
  }
  for (const char* t : {"rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent",
                        "std_msgs/msg/String", "test_msgs/msg/Empty", "test_msgs/msg/Strings"}) {
    EXPECT_TRUE(types.count(t)) << "no " << t << " among the golden messages";
  }
}

// rosbag2 stores a service's text (request --- response) as the schema of its event channels:
// not a message definition; the error names the line.
TEST(GoldenRos2, ServiceEventSchemaIsAClearError_badarg) {
  const std::string def = "bool b\nstring s\n---\nbool b\nstring s\n";
  auto s = ParseSchema("test_msgs/srv/BasicTypes_Event", def, WireFormat::kCdr);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().message(),
            "definition of 'test_msgs/srv/BasicTypes_Event', line 3: '---' separates a service "
            "or action definition, not a message");
}

// The comparison itself catches differences (so the golden tests above can fail).
TEST(GoldenCompare, DetectsDifferences) {
  const auto want = nlohmann::ordered_json::parse(R"({"a":1,"b":[1.5,true],"c":{"s":"x"}})");
  int failures = 0;
  testing::CompareJson(want, nlohmann::ordered_json::parse(R"({"a":1,"b":[1.5,1],"c":{"s":"x"}})"),
                       "m", &failures);
  EXPECT_EQ(failures, 0);
  for (const char* bad :
       {R"({"a":2,"b":[1.5,true],"c":{"s":"x"}})", R"({"a":1,"b":[1.5001,true],"c":{"s":"x"}})",
        R"({"a":1,"b":[1.5],"c":{"s":"x"}})", R"({"a":1,"b":[1.5,true],"c":{"s":"y"}})",
        R"({"b":[1.5,true],"a":1,"c":{"s":"x"}})"}) {
    const auto got = nlohmann::ordered_json::parse(bad);
    EXPECT_NONFATAL_FAILURE(
        {
          int f = 0;
          testing::CompareJson(want, got, "m", &f);
        },
        "m");
  }
}

}  // namespace
}  // namespace heed::recording
