// MCAP json messages rewritten as CDR (json_message.cc): the synthesized definition parses as
// ros2msg, the decoded tree holds the message's values, and bad messages are errors.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "heed/recording/message.h"
#include "src/recording/transcode.h"

namespace heed::recording {
namespace {

std::span<const uint8_t> Bytes(const std::string& s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

struct Decoded {
  MessageSchema schema;
  std::vector<uint8_t> cdr;
  Value value;
  std::string json;
};

// Transcodes `message` and decodes it with heed's ros2msg decoder.
Decoded Transcoded(internal::MessageTranscoder& t, const std::string& message) {
  Decoded d;
  auto s = ParseSchema(t.type(), t.definition(), WireFormat::kCdr);
  EXPECT_TRUE(s.ok()) << s.status().message() << "\n" << t.definition();
  if (!s.ok()) return d;
  d.schema = std::move(*s);
  const Status st = t.Transcode(Bytes(message), &d.cdr);
  EXPECT_TRUE(st.ok()) << st.message();
  auto v = Decode(d.schema, d.cdr);
  EXPECT_TRUE(v.ok()) << v.status().message();
  if (!v.ok()) return d;
  d.value = std::move(*v);
  AppendJson(d.value, WireFormat::kCdr, &d.json);
  return d;
}

const char* kPoseSchema = R"({
  "type": "object",
  "properties": {
    "header": {"type": "object", "properties": {
      "stamp": {"type": "object", "properties": {"sec": {"type": "integer"},
                                                 "nanosec": {"type": "integer"}}},
      "frame_id": {"type": "string"}}},
    "pose": {"type": "object", "properties": {
      "position": {"type": "object", "properties": {"x": {"type": "number"},
                                                    "y": {"type": "number"}}},
      "tags": {"type": "array", "items": {"type": "string"}}}},
    "count": {"type": ["integer", "null"]},
    "ok": {"type": "boolean"},
    "blob": {"type": "string", "contentEncoding": "base64"},
    "objects": {"type": "array", "items": {"type": "object", "properties": {
      "id": {"type": "integer"}, "label": {"type": "string"}, "x": {"type": "number"}}}},
    "weird-key": {"type": "number"}
  }
})";

TEST(JsonMessage, JsonSchemaGivesARos2TreeWithHeaderAndTime) {
  auto t = internal::MakeJsonTranscoder("/pose", "geometry_msgs/msg/PoseStamped", "jsonschema",
                                        kPoseSchema, {});
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ((*t)->type(), "geometry_msgs/msg/PoseStamped");
  const Decoded d = Transcoded(**t, R"({"header": {"stamp": {"sec": 12, "nanosec": 500000000},
      "frame_id": "map"}, "pose": {"position": {"x": 1.5, "y": -2}, "tags": ["a", "b"]},
      "count": 7, "ok": true, "blob": "AQID", "objects": [{"id": 3, "label": "car", "x": 4.25},
      {"id": 4, "label": "ped"}], "weird-key": 9, "extra": "ignored"})");
  EXPECT_TRUE(d.schema.root().has_header);
  EXPECT_EQ(d.json,
            R"({"header":{"stamp":{"sec":12,"nanosec":500000000},"frame_id":"map"},)"
            R"("pose":{"position":{"x":1.5,"y":-2},"tags":["a","b"]},"count":7,"ok":true,)"
            R"("blob":[1,2,3],"objects":[{"id":3,"label":"car","x":4.25},)"
            R"({"id":4,"label":"ped","x":null}],"weird_key":9})");
  // The field reader reads it as it reads a ROS 2 message (time as seconds).
  FieldReader::Spec spec;
  spec.paths = {"header.stamp", "pose.position.x"};
  spec.array_path = "objects";
  spec.element_paths = {"id", "label", "x"};
  auto r = FieldReader::Compile(d.schema, spec);
  ASSERT_TRUE(r.ok()) << r.status().message();
  FieldReader::Output out;
  ASSERT_TRUE(r->Read(d.cdr, &out).ok());
  EXPECT_DOUBLE_EQ(out.values[0], 12.5);
  EXPECT_DOUBLE_EQ(out.values[1], 1.5);
  ASSERT_EQ(out.elements, 2u);
  EXPECT_EQ(out.element_strings[1], "car");
  EXPECT_TRUE(std::isnan(out.element_values[5]));  // the missing x
}

TEST(JsonMessage, MissingFieldsAreDefaultsAndNumbersNaN) {
  auto t = internal::MakeJsonTranscoder("/pose", "PoseLike", "jsonschema", kPoseSchema, {});
  ASSERT_TRUE(t.ok());
  EXPECT_EQ((*t)->type(), "json/PoseLike");
  const Decoded d = Transcoded(**t, "{}");
  EXPECT_EQ(d.json,
            R"({"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},)"
            R"("pose":{"position":{"x":null,"y":null},"tags":[]},"count":0,"ok":false,)"
            R"("blob":[],"objects":[],"weird_key":null})");
}

TEST(JsonMessage, SchemalessTypesComeFromTheSamples) {
  const std::string a = R"({"stamp": {"sec": 1, "nanosec": 2}, "speed": 3, "tracks": []})";
  const std::string b = R"({"speed": 4.5, "tracks": [{"id": 1, "x": 2}], "name": "x"})";
  auto t = internal::MakeJsonTranscoder("/status", "", "", "", {Bytes(a), Bytes(b)});
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ((*t)->type(), "json/status");
  const Decoded d = Transcoded(**t, b);
  EXPECT_EQ(d.json, R"({"stamp":{"sec":0,"nanosec":0},"speed":4.5,"tracks":[{"id":1,"x":2}],)"
                    R"("name":"x"})");
}

TEST(JsonMessage, BadMessagesAreErrors) {
  auto t = internal::MakeJsonTranscoder("/pose", "P", "jsonschema", kPoseSchema, {});
  ASSERT_TRUE(t.ok());
  std::vector<uint8_t> out;
  EXPECT_NE((*t)->Transcode(Bytes("{not json"), &out).message().find("not valid JSON"),
            std::string::npos);
  EXPECT_NE((*t)->Transcode(Bytes("[1,2]"), &out).message().find("not an object"),
            std::string::npos);
  EXPECT_NE((*t)->Transcode(Bytes(R"({"blob": "#!"})"), &out).message().find("base64"),
            std::string::npos);
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE((*t)->Transcode(Bytes("{\"a\":" + deep + "}"), &out).message().find("deeper"),
            std::string::npos);
  // Bad schemas are errors at construction.
  EXPECT_FALSE(internal::MakeJsonTranscoder("/x", "X", "jsonschema", "{", {}).ok());
  EXPECT_FALSE(
      internal::MakeJsonTranscoder("/x", "X", "jsonschema", R"({"type":"array"})", {}).ok());
  std::string deep_schema;
  for (int i = 0; i < 200; ++i) deep_schema += R"({"type":"object","properties":{"a":)";
  deep_schema += "{}";
  for (int i = 0; i < 200; ++i) deep_schema += "}}";
  EXPECT_FALSE(internal::MakeJsonTranscoder("/x", "X", "jsonschema", deep_schema, {}).ok());
}

TEST(JsonMessage, DefaultsCannotAmplifyWithoutBound) {
  // 2000 float64 fields per element, 200000 empty elements: 3.2 GB of defaults -> an error.
  std::string schema = R"({"type":"object","properties":{"a":{"type":"array","items":)"
                       R"({"type":"object","properties":{)";
  for (int i = 0; i < 2000; ++i) schema += (i ? "," : "") + fmt::format(R"("f{}":{{"type":"number"}})", i);
  schema += "}}}}}";
  auto t = internal::MakeJsonTranscoder("/x", "X", "jsonschema", schema, {});
  ASSERT_TRUE(t.ok()) << t.status().message();
  std::string msg = R"({"a":[)";
  for (int i = 0; i < 200000; ++i) msg += i ? ",{}" : "{}";
  msg += "]}";
  std::vector<uint8_t> out;
  const Status st = (*t)->Transcode(Bytes(msg), &out);
  EXPECT_NE(st.message().find("64 MiB or twice its size"), std::string::npos) << st.message();
  EXPECT_LT(out.capacity(), 200u << 20);
}

}  // namespace
}  // namespace heed::recording
