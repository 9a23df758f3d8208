#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "heed/recording/message.h"
#include "src/testing/bounded.h"

namespace heed::recording {
namespace {

const FieldDef* FindField(const MessageDef& def, const std::string& name) {
  for (const FieldDef& f : def.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

constexpr char kPointCloud2Ros1[] = R"(# A comment line
Header header
uint32 height
uint32 width
PointField[] fields
bool    is_bigendian # Is this data bigendian?
uint8[] data         # Actual point data
float64[9] k
================================================================================
MSG: std_msgs/Header
uint32 seq
time stamp
string frame_id

================================================================================
MSG: sensor_msgs/PointField
uint8 INT8    = 1
uint8 FLOAT32 = 7
string name      # Name of field
uint32 offset
uint8  datatype
uint32 count
)";

TEST(ParseSchema, Ros1PointCloud2) {
  auto s = ParseSchema("sensor_msgs/PointCloud2", kPointCloud2Ros1, WireFormat::kRos1);
  ASSERT_TRUE(s.ok()) << s.status().message();
  ASSERT_EQ(s->types.size(), 3u);
  const MessageDef& root = s->root();
  EXPECT_EQ(root.name, "sensor_msgs/PointCloud2");
  EXPECT_TRUE(root.has_header);
  ASSERT_EQ(root.fields.size(), 7u);
  EXPECT_EQ(root.fields[0].type, FieldType::kMessage);
  EXPECT_EQ(s->types[static_cast<size_t>(root.fields[0].message)].name, "std_msgs/Header");
  EXPECT_EQ(root.fields[1].line, 3);
  const FieldDef* fields = FindField(root, "fields");
  ASSERT_NE(fields, nullptr);
  EXPECT_EQ(fields->array, ArrayKind::kDynamic);
  const MessageDef& pf = s->types[static_cast<size_t>(fields->message)];
  EXPECT_EQ(pf.name, "sensor_msgs/PointField");
  ASSERT_EQ(pf.constants.size(), 2u);
  EXPECT_EQ(pf.constants[1].name, "FLOAT32");
  EXPECT_EQ(pf.constants[1].type, FieldType::kUInt8);
  EXPECT_EQ(pf.constants[1].value, "7");
  EXPECT_EQ(pf.fields.size(), 4u);
  EXPECT_EQ(FindField(root, "is_bigendian")->type, FieldType::kBool);
  EXPECT_EQ(FindField(root, "data")->type, FieldType::kUInt8);
  EXPECT_EQ(FindField(root, "k")->array, ArrayKind::kFixed);
  EXPECT_EQ(FindField(root, "k")->array_size, 9u);
  const MessageDef& header = s->types[static_cast<size_t>(root.fields[0].message)];
  EXPECT_EQ(FindField(header, "stamp")->type, FieldType::kTime);
  EXPECT_EQ(FindField(header, "frame_id")->type, FieldType::kString);
}

TEST(ParseSchema, Ros1ConstantsAliasesAndBuiltins) {
  const char* def =
      "int32 FOO=3\n"
      "int32 BAR = -4   # a comment\n"
      "string S=hello # kept: strings take the rest of the line\n"
      "char c\n"
      "byte b\n"
      "duration d\n"
      "time[] stamps\n";
  auto s = ParseSchema("pkg/Msg", def, WireFormat::kRos1);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const MessageDef& m = s->root();
  ASSERT_EQ(m.constants.size(), 3u);
  EXPECT_EQ(m.constants[0].value, "3");
  EXPECT_EQ(m.constants[1].value, "-4");
  EXPECT_EQ(m.constants[2].value, "hello # kept: strings take the rest of the line");
  ASSERT_EQ(m.fields.size(), 4u);
  EXPECT_EQ(m.fields[0].type, FieldType::kUInt8);  // char
  EXPECT_EQ(m.fields[1].type, FieldType::kInt8);   // byte
  EXPECT_EQ(m.fields[2].type, FieldType::kDuration);
  EXPECT_EQ(m.fields[3].type, FieldType::kTime);
  EXPECT_EQ(m.fields[3].array, ArrayKind::kDynamic);
  EXPECT_FALSE(m.has_header);
}

TEST(ParseSchema, Ros2BoundsDefaultsAndAliases) {
  const char* def =
      "int32 x 5\n"
      "int32[<=5] bounded\n"
      "string<=10 short_text \"abc\"\n"
      "string<=4[<=3] words\n"
      "byte b\n"
      "char c\n"
      "wstring w\n"
      "float64[3] v [1.0, 2.0, 3.0]\n"
      "string S=\"a # b\"  # comment\n"
      "builtin_interfaces/Time stamp\n";
  auto s = ParseSchema("pkg/msg/Msg", def, WireFormat::kCdr);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const MessageDef& m = s->root();
  ASSERT_EQ(m.fields.size(), 9u);
  EXPECT_EQ(m.fields[0].name, "x");
  EXPECT_EQ(m.fields[1].array, ArrayKind::kBounded);
  EXPECT_EQ(m.fields[1].array_size, 5u);
  EXPECT_EQ(m.fields[2].string_bound, 10u);
  EXPECT_EQ(m.fields[3].string_bound, 4u);
  EXPECT_EQ(m.fields[3].array, ArrayKind::kBounded);
  EXPECT_EQ(m.fields[3].array_size, 3u);
  EXPECT_EQ(m.fields[4].type, FieldType::kUInt8);  // ROS 2 byte is an octet
  EXPECT_EQ(m.fields[5].type, FieldType::kUInt8);
  EXPECT_EQ(m.fields[6].type, FieldType::kWString);
  EXPECT_EQ(m.fields[7].array_size, 3u);
  ASSERT_EQ(m.constants.size(), 1u);
  EXPECT_EQ(m.constants[0].value, "a # b");
  // builtin_interfaces/Time without a MSG section: the standard layout.
  const MessageDef& t = s->types[static_cast<size_t>(m.fields[8].message)];
  EXPECT_EQ(t.name, "builtin_interfaces/Time");
  ASSERT_EQ(t.fields.size(), 2u);
  EXPECT_EQ(t.fields[0].type, FieldType::kInt32);
  EXPECT_EQ(t.fields[1].name, "nanosec");
  EXPECT_EQ(t.fields[1].type, FieldType::kUInt32);
}

TEST(ParseSchema, Ros2NameResolution) {
  const char* def =
      "std_msgs/msg/Header header\n"
      "Detection[] detections\n"
      "other_pkg/Thing thing\n"
      "================================================================================\n"
      "MSG: std_msgs/Header\n"
      "builtin_interfaces/Time stamp\n"
      "string frame_id\n"
      "================================================================================\n"
      "MSG: builtin_interfaces/Time\n"
      "int32 sec\n"
      "uint32 nanosec\n"
      "================================================================================\n"
      "MSG: vision/Detection\n"
      "float32 score\n"
      "================================================================================\n"
      "MSG: vision/Detection\n"
      "float32 score\n"
      "================================================================================\n"
      "MSG: other_pkg/msg/Thing\n"
      "Part part\n"
      "================================================================================\n"
      "MSG: other_pkg/Part\n"
      "uint8 p\n";
  auto s = ParseSchema("vision/msg/Detections", def, WireFormat::kCdr);
  ASSERT_TRUE(s.ok()) << s.status().message();
  const MessageDef& m = s->root();
  EXPECT_TRUE(m.has_header);
  EXPECT_EQ(s->types[static_cast<size_t>(m.fields[1].message)].name, "vision/Detection");
  const MessageDef& thing = s->types[static_cast<size_t>(m.fields[2].message)];
  EXPECT_EQ(thing.name, "other_pkg/msg/Thing");
  EXPECT_EQ(s->types[static_cast<size_t>(thing.fields[0].message)].name, "other_pkg/Part");
  EXPECT_EQ(s->types.size(), 6u);  // the repeated section is one type
}

TEST(ParseSchema, EmptyDefinitionIsAnEmptyMessage) {
  auto s = ParseSchema("test_msgs/msg/Empty", "", WireFormat::kCdr);
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_TRUE(s->root().fields.empty());
}

void ExpectError(const std::string& def, WireFormat format, const std::string& part) {
  auto s = ParseSchema("pkg/Bad", def, format);
  ASSERT_FALSE(s.ok()) << "accepted: " << def;
  EXPECT_EQ(s.status().code(), ErrorCode::kInvalidInput);
  EXPECT_NE(s.status().message().find(part), std::string::npos)
      << "message '" << s.status().message() << "' lacks '" << part << "'";
}

TEST(ParseSchema, Errors_badarg) {
  ExpectError("int32 a\nFoo b\n", WireFormat::kRos1, "line 2: unknown type 'Foo'");
  ExpectError("int32 a\nint32\n", WireFormat::kRos1, "line 2: expected a field name");
  ExpectError("int32[x] a\n", WireFormat::kRos1, "line 1: bad array size");
  ExpectError("int32[<=3] a\n", WireFormat::kRos1, "line 1: bad array size");
  ExpectError("int32[3 a\n", WireFormat::kCdr, "line 1: bad array type");
  ExpectError("int32 x 5\n", WireFormat::kRos1, "line 1: unexpected '5'");
  ExpectError("string<=0 s\n", WireFormat::kCdr, "line 1: bad string bound");
  ExpectError("int32<=3 s\n", WireFormat::kCdr, "line 1: bad string bound");
  ExpectError("int32 FOO=\n", WireFormat::kRos1, "line 1: constant 'FOO' has no value");
  ExpectError("Bar[] FOO=1\n", WireFormat::kRos1, "must be of a primitive type");
  ExpectError("wstring w\n", WireFormat::kRos1, "unknown type 'wstring'");
  ExpectError("time t\n", WireFormat::kCdr, "unknown type 'time'");
  ExpectError("int32 a\n---\nint32 b\n", WireFormat::kCdr, "line 2: '---'");
  ExpectError(
      "A a\n"
      "===\n"
      "MSG: pkg/A\n"
      "B[] b\n"
      "===\n"
      "MSG: pkg/B\n"
      "A a\n",
      WireFormat::kRos1, "line 7: type 'pkg/A' contains itself");
  // 150 types each holding the next: refused before any decoder recurses that deep.
  std::string deep = "T0 t\n";
  for (int k = 0; k < 150; ++k) {
    deep += "===\nMSG: pkg/T" + std::to_string(k) + "\nT" + std::to_string(k + 1) + " t\n";
  }
  deep += "===\nMSG: pkg/T150\nint32 x\n";
  ExpectError(deep, WireFormat::kRos1, "types nested more than 100 deep");
}

// Issue #22: a definition of 300 000 `MSG:` sections (4.8 MB) took two minutes (each section
// compared with every earlier one, each type looked up by a scan), a 100 000-deep chain 40 s
// before it was rejected. Both in a child bounded to 10 s of CPU and 1 GB.
TEST(ParseSchema, HundredsOfThousandsOfSectionsParseInLinearTime) {
  const auto r = heed::testing::RunBounded(
      [] {
        std::string def;
        for (int i = 0; i < 1000; ++i) def += "p/T" + std::to_string(i) + " f" + std::to_string(i) + "\n";
        def += "int32 x\n";
        for (int i = 0; i < 300000; ++i) {
          def += "================================================================================\n";
          def += "MSG: p/T" + std::to_string(i) + "\n";
          if (i < 1000) def += "int32 v\n";
        }
        def += "MSG: p/T7\nfloat64 ignored_duplicate\n";  // a repeated section: the first wins
        auto s = ParseSchema("p/Root", def, WireFormat::kRos1);
        if (!s.ok() || s->types.size() != 1001 || s->root().fields.size() != 1001) return 1;
        const MessageDef& t7 = s->types[static_cast<size_t>(s->root().fields[7].message)];
        if (t7.fields.size() != 1 || t7.fields[0].type != FieldType::kInt32) return 2;
        // Short names resolve through the same index: "T5" in package p is p/T5.
        auto short_names = ParseSchema("p/Root", "T5 a\nMSG: p/T5\nint8 b\n", WireFormat::kRos1);
        if (!short_names.ok() || short_names->types.size() != 2) return 3;
        return 0;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

TEST(ParseSchema, HundredThousandDeepChainIsRejectedQuickly) {
  const auto r = heed::testing::RunBounded(
      [] {
        std::string def = "p/T1 next\n";
        for (int i = 1; i < 100000; ++i) {
          def += "MSG: p/T" + std::to_string(i) + "\np/T" + std::to_string(i + 1) + " next\n";
        }
        def += "MSG: p/T100000\nint32 end\n";
        auto s = ParseSchema("p/T0", def, WireFormat::kRos1);
        if (s.ok()) return 1;
        return s.status().message().find("nested more than 100 deep") != std::string::npos ? 0 : 2;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

}  // namespace
}  // namespace heed::recording
