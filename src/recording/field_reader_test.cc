#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "golden_test_util.h"
#include "heed/recording/message.h"
#include "src/testing/bounded.h"
#include "wire_writer_test_util.h"

namespace heed::recording {
namespace {

using testing::MustParse;
using testing::WireWriter;

FieldReader MustCompile(const MessageSchema& s, const FieldReader::Spec& spec) {
  auto r = FieldReader::Compile(s, spec);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? *r : FieldReader{};
}

// A cut-down nav_msgs/Odometry plus a tracked-objects array and fields after it.
std::string TrackDef(WireFormat f) {
  const std::string stamp =
      f == WireFormat::kRos1 ? "time stamp\n" : "builtin_interfaces/Time stamp\n";
  return "Header header\n"
         "string child_frame_id\n"
         "geometry_msgs/Pose pose\n"
         "float64[4] cov\n"
         "uint8[] blob\n"
         "Object[] objects\n"
         "int16 after\n"
         "string label_after\n"
         "===\nMSG: std_msgs/Header\nuint32 seq\n" +
         stamp +
         "string frame_id\n"
         "===\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\n"
         "geometry_msgs/Quaternion orientation\n"
         "===\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
         "===\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
         "===\nMSG: pkg/Object\nuint32 id\nstring label\ngeometry_msgs/Point center\n"
         "string[] tags\nfloat32 width\n";
}

struct Obj {
  uint32_t id;
  std::string label;
  double x, y, z;
  std::vector<std::string> tags;
  float width;
};

std::vector<uint8_t> TrackMessage(WireFormat f, bool big, const std::vector<Obj>& objs) {
  WireWriter w(f, big);
  w.U32(7);  // seq
  if (f == WireFormat::kRos1) {
    w.U32(1600000000).U32(250000000);
  } else {
    w.Put<int32_t>(1600000000).U32(250000000);
  }
  w.Str("map").Str("base_link");
  for (double d : {1.0, 2.0, 3.0, 0.0, 0.0, 0.6, 0.8}) w.Put<double>(d);
  for (double d : {0.1, 0.2, 0.3, 0.4}) w.Put<double>(d);
  w.U32(3).U8(1).U8(2).U8(3);
  w.U32(static_cast<uint32_t>(objs.size()));
  for (const Obj& o : objs) {
    w.U32(o.id).Str(o.label).Put<double>(o.x).Put<double>(o.y).Put<double>(o.z);
    w.U32(static_cast<uint32_t>(o.tags.size()));
    for (const auto& t : o.tags) w.Str(t);
    w.Put<float>(o.width);
  }
  w.Put<int16_t>(-12).Str("42.5");
  return w.bytes;
}

const std::vector<Obj> kObjects = {{3, "car", 10.5, -2.0, 0.0, {"a", "bb"}, 1.75f},
                                   {9, "1", 4.0, 5.0, 6.0, {}, 0.5f},
                                   {12, "pedestrian", -1.0, 0.25, 0.0, {"c"}, 0.0f}};

TEST(FieldReader, RootAndElementFields) {
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    for (bool big : {false, true}) {
      if (f == WireFormat::kRos1 && big) continue;
      SCOPED_TRACE(std::string(f == WireFormat::kRos1 ? "ROS 1" : "CDR") + (big ? " BE" : ""));
      const auto s = MustParse("pkg/Tracks", TrackDef(f), f);
      FieldReader::Spec spec;
      spec.paths = {"header.stamp",    "pose.position.x", "pose.orientation.w",
                    "cov[3]",          "after",           "label_after",
                    "header.frame_id", "header.seq",      "pose.position.x"};
      spec.array_path = "objects";
      spec.element_paths = {"id", "label", "center.y", "width", "center.x"};
      const FieldReader r = MustCompile(s, spec);
      const auto bytes = TrackMessage(f, big, kObjects);
      FieldReader::Output out;
      for (int pass = 0; pass < 2; ++pass) {  // the output is reused
        const Status st = r.Read(bytes, &out);
        ASSERT_TRUE(st.ok()) << st.message();
        ASSERT_EQ(out.values.size(), 9u);
        EXPECT_DOUBLE_EQ(out.values[0], 1600000000.25);
        EXPECT_EQ(out.values[1], 1.0);
        EXPECT_EQ(out.values[2], 0.8);
        EXPECT_EQ(out.values[3], 0.4);
        EXPECT_EQ(out.values[4], -12.0);
        EXPECT_EQ(out.values[5], 42.5);  // a string that is a number
        EXPECT_EQ(out.strings[5], "42.5");
        EXPECT_TRUE(std::isnan(out.values[6]));
        EXPECT_EQ(out.strings[6], "map");
        EXPECT_EQ(out.strings[1], "");
        EXPECT_EQ(out.values[7], 7.0);
        EXPECT_EQ(out.values[8], 1.0);
        ASSERT_EQ(out.elements, 3u);
        ASSERT_EQ(out.element_values.size(), 15u);
        for (size_t e = 0; e < 3; ++e) {
          const double* v = &out.element_values[e * 5];
          EXPECT_EQ(v[0], kObjects[e].id);
          EXPECT_EQ(out.element_strings[e * 5 + 1], kObjects[e].label);
          EXPECT_EQ(v[2], kObjects[e].y);
          EXPECT_EQ(v[3], kObjects[e].width);
          EXPECT_EQ(v[4], kObjects[e].x);
        }
        EXPECT_EQ(out.element_values[5 + 1], 1.0);  // label "1"
        EXPECT_TRUE(std::isnan(out.element_values[1]));
      }
      // An empty array, then the same reader on a longer message.
      ASSERT_TRUE(r.Read(TrackMessage(f, big, {}), &out).ok());
      EXPECT_EQ(out.elements, 0u);
      EXPECT_TRUE(out.element_values.empty());
      EXPECT_EQ(out.values[4], -12.0);
    }
  }
}

TEST(FieldReader, TimeParts) {
  const auto s1 = MustParse("pkg/Tracks", TrackDef(WireFormat::kRos1), WireFormat::kRos1);
  const FieldReader r1 =
      MustCompile(s1, {{"header.stamp.secs", "header.stamp.nsec", "header.stamp"}, "", {}});
  FieldReader::Output out;
  ASSERT_TRUE(r1.Read(TrackMessage(WireFormat::kRos1, false, kObjects), &out).ok());
  EXPECT_EQ(out.values[0], 1600000000.0);
  EXPECT_EQ(out.values[1], 250000000.0);
  const auto s2 = MustParse("pkg/Tracks", TrackDef(WireFormat::kCdr), WireFormat::kCdr);
  const FieldReader r2 =
      MustCompile(s2, {{"header.stamp.sec", "header.stamp.nanosec", "header.stamp"}, "", {}});
  ASSERT_TRUE(r2.Read(TrackMessage(WireFormat::kCdr, false, kObjects), &out).ok());
  EXPECT_EQ(out.values[0], 1600000000.0);
  EXPECT_EQ(out.values[1], 250000000.0);
  EXPECT_DOUBLE_EQ(out.values[2], 1600000000.25);
}

void ExpectCompileError(const MessageSchema& s, const FieldReader::Spec& spec,
                        const std::string& want) {
  auto r = FieldReader::Compile(s, spec);
  ASSERT_FALSE(r.ok()) << "compiled: " << want;
  EXPECT_EQ(r.status().code(), ErrorCode::kInvalidInput);
  EXPECT_EQ(r.status().message(), want);
}

TEST(FieldReader, CompileErrorsNameThePath_badarg) {
  const auto s = MustParse("pkg/Tracks", TrackDef(WireFormat::kRos1), WireFormat::kRos1);
  ExpectCompileError(s, {{"pose.postion.x"}, "", {}},
                     "field path 'pose.postion.x': no field 'postion' in geometry_msgs/Pose "
                     "(in 'pose')");
  ExpectCompileError(s, {{"pose.position"}, "", {}},
                     "field path 'pose.position': 'pose.position' is a message, not a number");
  ExpectCompileError(s, {{"cov"}, "", {}},
                     "field path 'cov': 'cov' is an array (give an index into a fixed-size array "
                     "of numbers, or read arrays of messages with array_path)");
  ExpectCompileError(s, {{"cov[4]"}, "", {}}, "field path 'cov[4]': index 4 outside 'cov[4]'");
  ExpectCompileError(s, {{"blob[0]"}, "", {}},
                     "field path 'blob[0]': indexing is supported only into fixed-size arrays "
                     "of numbers");
  ExpectCompileError(s, {{"after.x"}, "", {}},
                     "field path 'after.x': 'after' is a int16, not a message");
  ExpectCompileError(
      s, {{"header.frame_id.x"}, "", {}},
      "field path 'header.frame_id.x': 'header.frame_id' is a string, not a message");
  ExpectCompileError(s, {{"pose[0].x"}, "", {}}, "field path 'pose[0].x': 'pose' is not an array");
  ExpectCompileError(s, {{"pose..x"}, "", {}}, "field path 'pose..x': empty component");
  ExpectCompileError(s, {{"cov[x]"}, "", {}}, "field path 'cov[x]': bad index in 'cov[x]'");
  ExpectCompileError(s, {{}, "blob", {}}, "field path 'blob': 'blob' is not an array of messages");
  ExpectCompileError(s, {{}, "pose", {}}, "field path 'pose': 'pose' is not an array of messages");
  ExpectCompileError(s, {{}, "objects", {"center.w"}},
                     "field path 'objects[].center.w': no field 'w' in geometry_msgs/Point "
                     "(in 'center')");
  ExpectCompileError(s, {{}, "objects", {"tags"}},
                     "field path 'objects[].tags': 'tags' is an array (give an index into a "
                     "fixed-size array of numbers, or read arrays of messages with array_path)");
  ExpectCompileError(s, {{}, "", {"id"}}, "element paths without an array_path");
  FieldReader::Output out;
  EXPECT_FALSE(FieldReader().Read(std::vector<uint8_t>{1, 2}, &out).ok());
  ExpectCompileError(s, {{"header.stamp.x"}, "", {}},
                     "field path 'header.stamp.x': no field 'x' in time");
}

// Every cut of a message is an error naming a field and an offset, never a crash.
TEST(FieldReader, TruncatedAtEveryByte_badarg) {
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    const auto s = MustParse("pkg/Tracks", TrackDef(f), f);
    const FieldReader r =
        MustCompile(s, {{"pose.position.x", "label_after"}, "objects", {"label", "width"}});
    const auto bytes = TrackMessage(f, false, kObjects);
    FieldReader::Output out;
    ASSERT_TRUE(r.Read(bytes, &out).ok());
    for (size_t n = 0; n < bytes.size(); ++n) {
      const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
      const Status st = r.Read(cut, &out);
      ASSERT_FALSE(st.ok()) << "cut at " << n;
      if (f == WireFormat::kCdr && n < 4) continue;
      EXPECT_EQ(st.message().rfind("field '", 0), 0u) << st.message();
      EXPECT_NE(st.message().find("' at byte "), std::string::npos) << st.message();
    }
  }
  // Named: the element array's length claims more than the buffer holds.
  const auto s = MustParse("pkg/Tracks", TrackDef(WireFormat::kRos1), WireFormat::kRos1);
  const FieldReader r = MustCompile(s, {{"after"}, "objects", {"id"}});
  auto bytes = TrackMessage(WireFormat::kRos1, false, kObjects);
  // header 4+8+4+3, child 4+9, pose 56, cov 32, blob 4+3: the objects count at 127.
  const size_t at = 127;
  bytes[at] = 0;
  bytes[at + 1] = 0;
  bytes[at + 2] = 0;
  bytes[at + 3] = 0x80;  // 2^31 objects
  FieldReader::Output out;
  const Status st = r.Read(bytes, &out);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(),
            "field 'objects' at byte 131: array of 2147483648 elements longer than "
            "the " +
                std::to_string(bytes.size() - 131) + " bytes left");
}

// Paths to every scalar reachable without crossing a variable-length array (and indices into
// fixed numeric arrays), resolved against the decoded tree.
void ScalarPaths(const MessageSchema& s, int32_t type, const std::string& prefix,
                 std::vector<std::string>* out) {
  for (const FieldDef& f : s.types[static_cast<size_t>(type)].fields) {
    const std::string p = prefix + f.name;
    if (f.array == ArrayKind::kScalar) {
      if (f.type == FieldType::kMessage) {
        const MessageDef& sub = s.types[static_cast<size_t>(f.message)];
        if (sub.name.find("builtin_interfaces/") == 0 && sub.fields.size() == 2) out->push_back(p);
        ScalarPaths(s, f.message, p + ".", out);
      } else {
        out->push_back(p);
      }
    } else if (f.array == ArrayKind::kFixed && f.type != FieldType::kMessage &&
               f.type != FieldType::kString && f.type != FieldType::kTime &&
               f.type != FieldType::kDuration && f.array_size > 0) {
      out->push_back(p + "[0]");
      out->push_back(p + "[" + std::to_string(f.array_size - 1) + "]");
    }
  }
}

// The value at `path` in a decoded tree (with [i] into primitive arrays).
bool Lookup(const Value& root, const std::string& path, double* num, std::string_view* str) {
  const size_t bracket = path.rfind('[');
  if (bracket != std::string::npos && path.back() == ']') {
    const Value* a = root.Find(path.substr(0, bracket));
    if (a == nullptr || a->kind != Value::Kind::kPrimitiveArray) return false;
    size_t i = 0;
    std::from_chars(path.data() + bracket + 1, path.data() + path.size() - 1, i);
    *num = a->ArrayElement(i);
    return true;
  }
  const Value* v = root.Find(path);
  if (v == nullptr) return false;
  if (v->kind == Value::Kind::kString) {
    *str = v->str;
    return true;
  }
  const auto d = v->AsDouble();
  if (!d) return false;
  *num = *d;
  return true;
}

bool SameNumber(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

// FieldReader agrees with Decode on every scalar of every golden message (both formats), and on
// the elements of the first array of messages of each type.
void CrossCheck(const std::vector<testing::GoldenMessage>& golden, WireFormat format,
                size_t* checked, size_t* element_checked) {
  for (const auto& m : golden) {
    SCOPED_TRACE(m.topic + " (" + m.type + ")");
    const auto s = MustParse(m.type, m.definition, format);
    FieldReader::Spec spec;
    ScalarPaths(s, 0, "", &spec.paths);
    for (const FieldDef& f : s.root().fields) {
      if (f.type == FieldType::kMessage && f.array != ArrayKind::kScalar) {
        spec.array_path = f.name;
        ScalarPaths(s, f.message, "", &spec.element_paths);
        break;
      }
    }
    const FieldReader r = MustCompile(s, spec);
    const std::span<const uint8_t> bytes(reinterpret_cast<const uint8_t*>(m.bytes.data()),
                                         m.bytes.size());
    auto v = Decode(s, bytes);
    ASSERT_TRUE(v.ok()) << v.status().message();
    FieldReader::Output out;
    const Status st = r.Read(bytes, &out);
    ASSERT_TRUE(st.ok()) << st.message();
    for (size_t k = 0; k < spec.paths.size(); ++k) {
      double num = std::nan("");
      std::string_view str;
      ASSERT_TRUE(Lookup(*v, spec.paths[k], &num, &str)) << spec.paths[k];
      if (!str.empty()) {
        EXPECT_EQ(out.strings[k], str) << spec.paths[k];
      } else {
        EXPECT_TRUE(SameNumber(out.values[k], num)) << spec.paths[k];
      }
      ++*checked;
    }
    if (spec.array_path.empty()) continue;
    const Value* arr = v->Field(spec.array_path);
    ASSERT_EQ(out.elements, arr->items.size());
    const size_t n = spec.element_paths.size();
    for (size_t e = 0; e < out.elements; ++e) {
      for (size_t k = 0; k < n; ++k) {
        double num = std::nan("");
        std::string_view str;
        ASSERT_TRUE(Lookup(arr->items[e], spec.element_paths[k], &num, &str));
        if (!str.empty()) {
          EXPECT_EQ(out.element_strings[e * n + k], str);
        } else {
          EXPECT_TRUE(SameNumber(out.element_values[e * n + k], num))
              << spec.array_path << "[" << e << "]." << spec.element_paths[k];
        }
        ++*element_checked;
      }
    }
  }
}

// Mutated messages (random bytes changed, random cuts): Decode and FieldReader return, never
// crash; whenever Decode accepts a message, FieldReader reads the same values from it and its
// JSON is valid (bytes that are not UTF-8 included).
TEST(FieldReader, MutatedMessagesAgreeWithDecode_badarg) {
  std::mt19937 rng(11);
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    for (bool big : {false, true}) {
      if (f == WireFormat::kRos1 && big) continue;
      const auto s = MustParse("pkg/Tracks", TrackDef(f), f);
      FieldReader::Spec spec{
          {"header.stamp", "pose.orientation.w", "cov[2]", "after", "label_after"},
          "objects",
          {"id", "label", "center.x", "width"}};
      const FieldReader r = MustCompile(s, spec);
      const auto base = TrackMessage(f, big, kObjects);
      int decoded = 0;
      for (int it = 0; it < 4000; ++it) {
        std::vector<uint8_t> m = base;
        const int changes = 1 + static_cast<int>(rng() % 3);
        for (int k = 0; k < changes; ++k) {
          m[rng() % m.size()] = static_cast<uint8_t>(rng() % 4 == 0 ? 0xff : rng() % 8);
        }
        if (rng() % 4 == 0) m.resize(rng() % m.size());
        auto v = Decode(s, m);
        FieldReader::Output out;
        const Status st = r.Read(m, &out);
        if (!v.ok()) continue;
        ++decoded;
        std::string json;
        AppendJson(*v, f, &json);
        ASSERT_TRUE(nlohmann::json::accept(json)) << json;
        ASSERT_TRUE(st.ok()) << st.message();
        for (size_t k = 0; k < spec.paths.size(); ++k) {
          double num = std::nan("");
          std::string_view str;
          ASSERT_TRUE(Lookup(*v, spec.paths[k], &num, &str));
          if (spec.paths[k] == "label_after") {
            EXPECT_EQ(out.strings[k], str);
          } else {
            EXPECT_TRUE(SameNumber(out.values[k], num)) << spec.paths[k];
          }
        }
        ASSERT_EQ(out.elements, v->Field("objects")->items.size());
        for (size_t e = 0; e < out.elements; ++e) {
          const Value& o = v->Field("objects")->items[e];
          EXPECT_EQ(out.element_values[e * 4], *o.Field("id")->AsDouble());
          EXPECT_EQ(out.element_strings[e * 4 + 1], o.Field("label")->str);
          EXPECT_TRUE(SameNumber(out.element_values[e * 4 + 2], *o.Find("center.x")->AsDouble()));
        }
      }
      EXPECT_GT(decoded, 300);  // the property was checked on many accepted messages
    }
  }
}

TEST(FieldReaderGolden, AgreesWithDecodeRos1) {
  heed::testing::ScratchDir scratch;
  size_t checked = 0, elements = 0;
  for (const char* bag : {"embag_array_test.bag", "example.bag", "robot_localization_test1.bag",
                          "evo_tf_example.bag"}) {
    SCOPED_TRACE(bag);
    CrossCheck(testing::DumpRos1(scratch, bag, 10), WireFormat::kRos1, &checked, &elements);
  }
  EXPECT_GT(checked, 500u);
  EXPECT_GT(elements, 100u);
}

TEST(FieldReaderGolden, AgreesWithDecodeRos2) {
  heed::testing::ScratchDir scratch;
  size_t checked = 0, elements = 0;
  for (const char* f : {"ros2/cdr_test/cdr_test_0.mcap", "ros2/talker/talker.mcap",
                        "ros2/convert_a/rewriter_a_0.mcap", "ros2/only_topics.mcap"}) {
    SCOPED_TRACE(f);
    CrossCheck(testing::DumpMcap(scratch, f, 10), WireFormat::kCdr, &checked, &elements);
  }
  EXPECT_GT(checked, 300u);
  EXPECT_GT(elements, 50u);
}

// Issue #22: reading a field after `E1[1000000] pad` (E1 = E2[1000000], E2 empty) walked 10^12
// empty elements. The per-message budget stops it (bounded child: 10 s of CPU, 1 GB).
TEST(FieldReader, EmptyTypeFanOutIsRefusedByTheElementBudget_badarg) {
  const auto r = heed::testing::RunBounded(
      [] {
        const MessageSchema s = MustParse("p/Root",
                                          "E1[1000000] pad\nint32 after\n"
                                          "MSG: p/E1\nE2[1000000] x\nMSG: p/E2\n",
                                          WireFormat::kRos1);
        auto reader = FieldReader::Compile(s, {{"after"}, "", {}});
        if (!reader.ok()) return 1;
        WireWriter w(WireFormat::kRos1);
        w.Put<int32_t>(7);
        FieldReader::Output out;
        const Status st = reader->Read(w.bytes, &out);
        if (st.ok()) return 2;
        return st.message().find("(DecodeOptions::max_elements)") != std::string::npos ? 0 : 3;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

TEST(FieldReader, ElementBudgetCountsStringAndMessageArrays) {
  const MessageSchema s =
      MustParse("p/M", "string[] names\nint32 after\n", WireFormat::kRos1);
  WireWriter w(WireFormat::kRos1);
  w.U32(100);
  for (int i = 0; i < 100; ++i) w.Str("n");
  w.Put<int32_t>(9);
  DecodeOptions o;
  o.max_elements = 100;
  auto ok = FieldReader::Compile(s, {{"after"}, "", {}}, o);
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  FieldReader::Output out;
  ASSERT_TRUE(ok->Read(w.bytes, &out).ok());
  EXPECT_EQ(out.values[0], 9.0);
  o.max_elements = 99;
  auto tight = FieldReader::Compile(s, {{"after"}, "", {}}, o);
  ASSERT_TRUE(tight.ok());
  const Status st = tight->Read(w.bytes, &out);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("field 'names'"), std::string::npos) << st.message();
}

// Nested types shared level after level expand to 2^depth parts when laid out: the plan's
// budget refuses them at Compile (bounded child: 10 s of CPU, 1 GB).
TEST(FieldReader, SharedNestedTypesExceedThePlanBudget_badarg) {
  const auto r = heed::testing::RunBounded(
      [] {
        std::string def = "p/T1 one\nint32 after\n";
        for (int i = 1; i < 60; ++i) {
          const std::string next = "p/T" + std::to_string(i + 1);
          def += "MSG: p/T" + std::to_string(i) + "\n" + next + " a\n" + next + " b\n";
        }
        def += "MSG: p/T60\nfloat64 leaf\n";
        const MessageSchema s = MustParse("p/T0", def, WireFormat::kRos1);
        auto reader = FieldReader::Compile(s, {{"after"}, "", {}});
        if (reader.ok()) return 1;
        return reader.status().message().find("max_plan_parts") != std::string::npos ? 0 : 2;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

}  // namespace
}  // namespace heed::recording
