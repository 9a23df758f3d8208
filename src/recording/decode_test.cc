#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "heed/recording/message.h"
#include "src/testing/bounded.h"
#include "wire_writer_test_util.h"

namespace heed::recording {
namespace {

using testing::MustParse;
using testing::WireWriter;

Value MustDecode(const MessageSchema& s, const std::vector<uint8_t>& bytes) {
  auto v = Decode(s, bytes);
  EXPECT_TRUE(v.ok()) << v.status().message();
  return v.ok() ? *v : Value{};
}

double Num(const Value& v, const std::string& path) {
  const Value* f = v.Find(path);
  EXPECT_NE(f, nullptr) << path;
  if (f == nullptr) return std::nan("");
  const auto d = f->AsDouble();
  EXPECT_TRUE(d.has_value()) << path;
  return d.value_or(std::nan(""));
}

constexpr char kAllPrimitives[] =
    "bool b\nint8 i8\nuint8 u8\nint16 i16\nuint16 u16\nint32 i32\nuint32 u32\n"
    "int64 i64\nuint64 u64\nfloat32 f32\nfloat64 f64\nstring s\n";

void PutAllPrimitives(WireWriter& w) {
  w.U8(1).Put<int8_t>(-5).U8(250).Put<int16_t>(-30000).Put<uint16_t>(60000);
  w.Put<int32_t>(-2000000000).U32(4000000000u).Put<int64_t>(-9000000000000000000LL);
  w.Put<uint64_t>(18000000000000000000ULL).Put<float>(1.5f).Put<double>(-2.25).Str("hé");
}

void CheckAllPrimitives(const Value& v) {
  ASSERT_EQ(v.kind, Value::Kind::kMessage);
  EXPECT_EQ(v.Field("b")->kind, Value::Kind::kBool);
  EXPECT_EQ(v.Field("b")->i, 1);
  EXPECT_EQ(v.Field("i8")->i, -5);
  EXPECT_EQ(v.Field("u8")->u, 250u);
  EXPECT_EQ(v.Field("i16")->i, -30000);
  EXPECT_EQ(v.Field("u16")->u, 60000u);
  EXPECT_EQ(v.Field("i32")->i, -2000000000);
  EXPECT_EQ(v.Field("u32")->u, 4000000000u);
  EXPECT_EQ(v.Field("i64")->i, -9000000000000000000LL);
  EXPECT_EQ(v.Field("u64")->u, 18000000000000000000ULL);
  EXPECT_EQ(v.Field("f32")->d, 1.5);
  EXPECT_EQ(v.Field("f32")->elem, FieldType::kFloat32);
  EXPECT_EQ(v.Field("f64")->d, -2.25);
  EXPECT_EQ(v.Field("s")->str, "hé");
  EXPECT_EQ(v.Field("nope"), nullptr);
}

TEST(Decode, Ros1EveryPrimitive) {
  const auto s =
      MustParse("pkg/All", std::string(kAllPrimitives) + "time t\nduration d\n", WireFormat::kRos1);
  WireWriter w(WireFormat::kRos1);
  PutAllPrimitives(w);
  w.U32(1600000000).U32(123456789).Put<int32_t>(-3).Put<int32_t>(-500);
  // Packed: 1+1+1+2+2+4+4+8+8+4+8 + (4+3) + 8 + 8 bytes.
  ASSERT_EQ(w.bytes.size(), 66u);
  const Value v = MustDecode(s, w.bytes);
  CheckAllPrimitives(v);
  const Value* t = v.Field("t");
  EXPECT_EQ(t->kind, Value::Kind::kTime);
  EXPECT_EQ(t->i, 1600000000);
  EXPECT_EQ(t->u, 123456789u);
  EXPECT_FALSE(t->duration);
  EXPECT_DOUBLE_EQ(*t->AsDouble(), 1600000000.123456789);
  EXPECT_TRUE(v.Field("d")->duration);
  EXPECT_DOUBLE_EQ(*v.Field("d")->AsDouble(), -3.0000005);
}

TEST(Decode, CdrAlignmentIsRelativeToTheBodyStart) {
  const auto s = MustParse("pkg/A", "uint8 a\nfloat64 b\nuint16 c\nint32 d\nstring e\nint64 f\n",
                           WireFormat::kCdr);
  // header 4 | a 1 + pad 7 | b 8 | c 2 + pad 2 | d 4 | e: len 4 + "xy\0" 3 + pad 1 | f 8
  std::vector<uint8_t> bytes = {0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0};
  const double b = 0.5;
  const uint8_t* bp = reinterpret_cast<const uint8_t*>(&b);
  bytes.insert(bytes.end(), bp, bp + 8);
  for (int x : {9, 0, 0, 0, 0xfe, 0xff, 0xff, 0xff, 3, 0, 0, 0, int{'x'}, int{'y'}, 0}) {
    bytes.push_back(static_cast<uint8_t>(x));
  }
  bytes.push_back(0);
  for (int x : {0x2a, 0, 0, 0, 0, 0, 0, 0x80}) bytes.push_back(static_cast<uint8_t>(x));
  const Value v = MustDecode(s, bytes);
  EXPECT_EQ(v.Field("a")->u, 7u);
  EXPECT_EQ(v.Field("b")->d, 0.5);
  EXPECT_EQ(v.Field("c")->u, 9u);
  EXPECT_EQ(v.Field("d")->i, -2);
  EXPECT_EQ(v.Field("e")->str, "xy");
  EXPECT_EQ(v.Field("f")->i, std::numeric_limits<int64_t>::min() + 0x2a);
  // The writer used by the other tests lays it out the same way.
  WireWriter w(WireFormat::kCdr);
  w.U8(7).Put<double>(0.5).Put<uint16_t>(9).Put<int32_t>(-2).Str("xy");
  w.Put<int64_t>(std::numeric_limits<int64_t>::min() + 0x2a);
  EXPECT_EQ(w.bytes, bytes);
}

TEST(Decode, CdrEveryPrimitiveLittleAndBigEndian) {
  const auto s = MustParse("pkg/All", kAllPrimitives, WireFormat::kCdr);
  for (bool big : {false, true}) {
    WireWriter w(WireFormat::kCdr, big);
    PutAllPrimitives(w);
    SCOPED_TRACE(big ? "CDR_BE" : "CDR_LE");
    CheckAllPrimitives(MustDecode(s, w.bytes));
  }
}

TEST(Decode, PlainXcdr2Aligns8ByteTypesTo4) {
  const auto s = MustParse("pkg/A", "uint32 a\nfloat64 b\n", WireFormat::kCdr);
  WireWriter w(WireFormat::kCdr, false, /*xcdr2=*/true);
  w.U32(1).Put<double>(2.5);
  ASSERT_EQ(w.bytes.size(), 16u);  // no padding before b
  const Value v = MustDecode(s, w.bytes);
  EXPECT_EQ(v.Field("b")->d, 2.5);
}

TEST(Decode, UnsupportedEncapsulation_badarg) {
  const auto s = MustParse("pkg/A", "uint32 a\n", WireFormat::kCdr);
  const std::vector<uint8_t> pl_cdr = {0, 3, 0, 0, 1, 0, 0, 0};
  auto v = Decode(s, pl_cdr);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.status().message().find("unsupported CDR encapsulation 0x0003"), std::string::npos)
      << v.status().message();
  auto empty = Decode(s, std::vector<uint8_t>{0, 1});
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("4-byte encapsulation header"), std::string::npos);
}

constexpr char kArraysDef[] =
    "uint8[] data\n"
    "float32[3] fixed\n"
    "int16[] shorts\n"
    "string[] names\n"
    "Point[2] corners\n"
    "Point[] path\n"
    "float64 tail\n"
    "===\n"
    "MSG: geo/Point\n"
    "float64 x\n"
    "float64 y\n";

void PutArrays(WireWriter& w, bool cdr) {
  w.U32(5);
  for (uint8_t k = 0; k < 5; ++k) w.U8(static_cast<uint8_t>(10 + k));
  w.Put<float>(1.f).Put<float>(2.f).Put<float>(3.f);  // fixed: no length
  w.U32(2).Put<int16_t>(-1).Put<int16_t>(300);
  w.U32(2).Str("a").Str("bcd");
  for (double d : {1.0, 2.0, 3.0, 4.0}) w.Put<double>(d);
  w.U32(3);
  for (double d : {5.0, 6.0, 7.0, 8.0, 9.0, 10.0}) w.Put<double>(d);
  w.Put<double>(-1.0);
  (void)cdr;
}

void CheckArrays(const Value& v, const std::vector<uint8_t>& buffer) {
  const Value* data = v.Field("data");
  ASSERT_EQ(data->kind, Value::Kind::kPrimitiveArray);
  EXPECT_EQ(data->count, 5u);
  EXPECT_EQ(data->elem, FieldType::kUInt8);
  // A view into the message buffer, not a copy.
  EXPECT_GE(data->bytes.data(), buffer.data());
  EXPECT_LT(data->bytes.data(), buffer.data() + buffer.size());
  EXPECT_EQ(data->ArrayElement(4), 14.0);
  EXPECT_TRUE(std::isnan(data->ArrayElement(5)));
  const Value* fixed = v.Field("fixed");
  ASSERT_EQ(fixed->count, 3u);
  EXPECT_EQ(fixed->ArrayElement(2), 3.0);
  EXPECT_EQ(v.Field("shorts")->ArrayElement(0), -1.0);
  EXPECT_EQ(v.Field("shorts")->ArrayElement(1), 300.0);
  const Value* names = v.Field("names");
  ASSERT_EQ(names->kind, Value::Kind::kArray);
  ASSERT_EQ(names->items.size(), 2u);
  EXPECT_EQ(names->items[1].str, "bcd");
  EXPECT_EQ(Num(v, "corners[1].y"), 4.0);
  EXPECT_EQ(Num(v, "path[2].x"), 9.0);
  EXPECT_EQ(v.Find("path[3].x"), nullptr);
  EXPECT_EQ(v.Find("path[x].x"), nullptr);
  EXPECT_EQ(Num(v, "tail"), -1.0);
}

TEST(Decode, ArraysRos1AndCdr) {
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    for (bool big : {false, true}) {
      if (f == WireFormat::kRos1 && big) continue;
      SCOPED_TRACE(std::string(f == WireFormat::kRos1 ? "ROS 1" : "CDR") + (big ? " BE" : ""));
      const auto s = MustParse("geo/Arrays", kArraysDef, f);
      WireWriter w(f, big);
      PutArrays(w, f == WireFormat::kCdr);
      const Value v = MustDecode(s, w.bytes);
      CheckArrays(v, w.bytes);
      EXPECT_EQ(v.Field("shorts")->big_endian, big);
    }
  }
}

TEST(Decode, EmptyMessages) {
  const std::string def = "Empty e\nuint8 after\n===\nMSG: pkg/Empty\n";
  // ROS 1: an empty message takes no bytes.
  const auto s1 = MustParse("pkg/Outer", def, WireFormat::kRos1);
  EXPECT_EQ(MustDecode(s1, {42}).Field("after")->u, 42u);
  // ROS 2: one placeholder byte (structure_needs_at_least_one_member).
  const auto s2 = MustParse("pkg/Outer", def, WireFormat::kCdr);
  EXPECT_EQ(MustDecode(s2, {0, 1, 0, 0, 0, 42}).Field("after")->u, 42u);
}

TEST(Decode, BoundsAreChecked_badarg) {
  const auto s = MustParse("pkg/B", "int32[<=2] xs\nstring<=3 name\n", WireFormat::kCdr);
  WireWriter ok(WireFormat::kCdr);
  ok.U32(2).Put<int32_t>(1).Put<int32_t>(2).Str("abc");
  EXPECT_TRUE(Decode(s, ok.bytes).ok());
  WireWriter over(WireFormat::kCdr);
  over.U32(3).Put<int32_t>(1).Put<int32_t>(2).Put<int32_t>(3).Str("abc");
  auto v = Decode(s, over.bytes);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(), "field 'xs' at byte 4: sequence of 3 elements over its bound 2");
  WireWriter long_name(WireFormat::kCdr);
  long_name.U32(0).Str("abcd");
  v = Decode(s, long_name.bytes);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(),
            "field 'name' at byte 8: string of 4 characters over its bound 3");
}

TEST(Decode, HugeLengthsAreErrorsNotAllocations_badarg) {
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    const auto s = MustParse("geo/Arrays", kArraysDef, f);
    WireWriter w(f);
    w.U32(0x80000000u);  // data: 2^31 bytes claimed
    auto v = Decode(s, w.bytes);
    ASSERT_FALSE(v.ok());
    EXPECT_NE(v.status().message().find("field 'data'"), std::string::npos) << v.status().message();
    EXPECT_NE(v.status().message().find("2147483648 elements"), std::string::npos)
        << v.status().message();
    // 2^31 messages of 16 bytes: rejected before anything is allocated.
    WireWriter p(f);
    p.U32(0).Put<float>(0).Put<float>(0).Put<float>(0).U32(0).U32(0);
    for (int k = 0; k < 4; ++k) p.Put<double>(0);
    p.U32(0x80000000u);
    v = Decode(s, p.bytes);
    ASSERT_FALSE(v.ok());
    EXPECT_NE(v.status().message().find("field 'path'"), std::string::npos) << v.status().message();
    // A string of 2^31 bytes.
    const auto ss = MustParse("pkg/S", "string s\n", f);
    WireWriter sw(f);
    sw.U32(0x80000000u).U8('a');
    v = Decode(ss, sw.bytes);
    ASSERT_FALSE(v.ok());
    EXPECT_NE(v.status().message().find("field 's' at byte " +
                                        std::to_string(f == WireFormat::kCdr ? 4 : 0) +
                                        ": string of 2147483648 bytes"),
              std::string::npos)
        << v.status().message();
  }
  // Empty ROS 1 messages take no bytes: a hostile count of them is capped.
  const auto e = MustParse("pkg/E", "Empty[] es\n===\nMSG: pkg/Empty\n", WireFormat::kRos1);
  WireWriter ew(WireFormat::kRos1);
  ew.U32(0xffffffffu);
  EXPECT_FALSE(Decode(e, ew.bytes).ok());
}

// Every cut of a message is an error naming a field and a byte offset, never a crash.
TEST(Decode, TruncatedAtEveryByte_badarg) {
  for (WireFormat f : {WireFormat::kRos1, WireFormat::kCdr}) {
    const auto s = MustParse("geo/Arrays", kArraysDef, f);
    WireWriter w(f);
    PutArrays(w, f == WireFormat::kCdr);
    ASSERT_TRUE(Decode(s, w.bytes).ok());
    for (size_t n = 0; n < w.bytes.size(); ++n) {
      const std::vector<uint8_t> cut(w.bytes.begin(), w.bytes.begin() + static_cast<long>(n));
      auto v = Decode(s, cut);
      ASSERT_FALSE(v.ok()) << "cut at " << n;
      const std::string& m = v.status().message();
      if (f == WireFormat::kCdr && n < 4) {
        EXPECT_NE(m.find("encapsulation header"), std::string::npos) << m;
        continue;
      }
      EXPECT_EQ(m.rfind("field '", 0), 0u) << m;
      EXPECT_NE(m.find("' at byte "), std::string::npos) << m;
    }
  }
  // The message names the nested field and the offset.
  const auto s = MustParse("geo/Arrays", kArraysDef, WireFormat::kRos1);
  WireWriter w(WireFormat::kRos1);
  PutArrays(w, false);
  // data 9 + fixed 12 + shorts 8 = 29; names: count, "a" at 33, "bcd" at 38.
  const std::vector<uint8_t> cut(w.bytes.begin(), w.bytes.begin() + 43);
  auto v = Decode(s, cut);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(),
            "field 'names[1]' at byte 38: string of 3 bytes longer than the 1 bytes left");
  // A fixed array the rest cannot hold is refused before its elements are read.
  const std::vector<uint8_t> cut2(w.bytes.begin(), w.bytes.begin() + 70);
  v = Decode(s, cut2);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.status().message(),
            "field 'corners' at byte 45: array of 2 elements longer than the 25 bytes left");
}

TEST(Decode, Ros2TimeMessageAsDouble) {
  const auto s = MustParse("pkg/msg/Stamped", "builtin_interfaces/Time stamp\n", WireFormat::kCdr);
  WireWriter w(WireFormat::kCdr);
  w.Put<int32_t>(1700000000).U32(500000000);
  const Value v = MustDecode(s, w.bytes);
  EXPECT_EQ(v.Field("stamp")->kind, Value::Kind::kMessage);
  EXPECT_DOUBLE_EQ(Num(v, "stamp"), 1700000000.5);
  EXPECT_EQ(Num(v, "stamp.nanosec"), 500000000.0);
}

std::string Json(const MessageSchema& s, const std::vector<uint8_t>& bytes) {
  std::string out;
  AppendJson(MustDecode(s, bytes), s.format, &out);
  return out;
}

TEST(AppendJson, Ros1) {
  const auto s = MustParse("pkg/J",
                           "time t\nduration d\nfloat32 f\nfloat64 nan\nstring s\nuint8[] data\n"
                           "bool[2] flags\nint64 big\nP[] ps\n===\nMSG: pkg/P\nint8 v\n",
                           WireFormat::kRos1);
  WireWriter w(WireFormat::kRos1);
  w.U32(5).U32(6).Put<int32_t>(-1).Put<int32_t>(-2).Put<float>(0.1f);
  w.Put<double>(std::numeric_limits<double>::quiet_NaN());
  w.Str(
      "q\"\\\n\x01\xff"
      "é");
  w.U32(3).U8(0).U8(7).U8(255).U8(1).U8(0).Put<int64_t>(-9007199254740993LL);
  w.U32(2).Put<int8_t>(-1).Put<int8_t>(2);
  EXPECT_EQ(Json(s, w.bytes),
            "{\"t\":{\"sec\":5,\"nsec\":6},\"d\":{\"sec\":-1,\"nsec\":-2},\"f\":0.1,"
            "\"nan\":null,\"s\":\"q\\\"\\\\\\n\\u0001\xef\xbf\xbd\xc3\xa9\","
            "\"data\":[0,7,255],\"flags\":[true,false],\"big\":-9007199254740993,"
            "\"ps\":[{\"v\":-1},{\"v\":2}]}");
}

TEST(AppendJson, Ros2TimesAndWString) {
  const auto s = MustParse("pkg/msg/J", "builtin_interfaces/Time stamp\nwstring w\nfloat64 x\n",
                           WireFormat::kCdr);
  for (bool big : {false, true}) {
    WireWriter w(WireFormat::kCdr, big);
    // "aé😀" in UTF-16: 0x61, 0xe9, 0xd83d 0xde00; each code unit in a uint32.
    w.Put<int32_t>(-7).U32(9).U32(4).U32(0x61).U32(0xe9).U32(0xd83d).U32(0xde00);
    w.Put<double>(1e300);
    EXPECT_EQ(Json(s, w.bytes),
              "{\"stamp\":{\"sec\":-7,\"nanosec\":9},\"w\":\"a\xc3\xa9\xf0\x9f\x98\x80\","
              "\"x\":1e+300}");
  }
}

// Issue #22: `E1[1000000] pad` with E1 = E2[1000000] and E2 empty is 10^12 elements in no
// bytes; the cap on empty elements was per array (2^20), so Decode allocated until memory ran
// out (3.8 GB). The per-message budget refuses it, in a child bounded to 10 s of CPU and 1 GB.
constexpr char kFanOut[] =
    "E1[1000000] pad\n"
    "int32 after\n"
    "================================================================================\n"
    "MSG: p/E1\n"
    "E2[1000000] x\n"
    "================================================================================\n"
    "MSG: p/E2\n";

TEST(Decode, EmptyTypeFanOutIsRefusedByTheElementBudget_badarg) {
  const auto r = heed::testing::RunBounded(
      [] {
        const MessageSchema s = MustParse("p/Root", kFanOut, WireFormat::kRos1);
        WireWriter w(WireFormat::kRos1);
        w.Put<int32_t>(7);
        auto v = Decode(s, w.bytes);
        if (v.ok()) return 1;
        if (v.status().message().find("more than 4194304 elements") == std::string::npos) return 2;
        return 0;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

TEST(Decode, ElementBudgetIsAnOption) {
  // A message of 1000 strings: 1 + 1 + 1000 values.
  const MessageSchema s = MustParse("p/M", "string[] names\n", WireFormat::kCdr);
  WireWriter w(WireFormat::kCdr);
  w.U32(1000);
  for (int i = 0; i < 1000; ++i) w.Str("n");
  DecodeOptions o;
  o.max_elements = 1002;
  EXPECT_TRUE(Decode(s, w.bytes, o).ok());
  o.max_elements = 1001;
  auto v = Decode(s, w.bytes, o);
  ASSERT_FALSE(v.ok());
  EXPECT_NE(v.status().message().find("field 'names'"), std::string::npos) << v.status().message();
  EXPECT_NE(v.status().message().find("more than 1001 elements (DecodeOptions::max_elements)"),
            std::string::npos)
      << v.status().message();
  o.max_elements = 0;
  EXPECT_FALSE(Decode(s, w.bytes, o).ok());
}

// Types shared level after level (T0 = {T1 a, T1 b}, T1 = {T2 a, T2 b}, ...) down to an empty
// type: 2^60 empty messages in no bytes. The least wire size of each type is computed once
// (not 2^60 times), and the tree is refused by the budget.
std::string SharedLevels(int depth) {
  std::string def = "p/T1[] arr\np/T1 one\nint32 after\n";
  for (int i = 1; i < depth; ++i) {
    const std::string next = "p/T" + std::to_string(i + 1);
    def += "MSG: p/T" + std::to_string(i) + "\n" + next + " a\n" + next + " b\n";
  }
  def += "MSG: p/T" + std::to_string(depth) + "\n";
  return def;
}

TEST(Decode, SharedNestedTypesAreNotExpandedExponentially_badarg) {
  const auto r = heed::testing::RunBounded(
      [] {
        const MessageSchema s = MustParse("p/T0", SharedLevels(60), WireFormat::kRos1);
        WireWriter w(WireFormat::kRos1);
        w.U32(0).Put<int32_t>(5);  // arr: no elements; one: no bytes; after
        auto v = Decode(s, w.bytes);
        return !v.ok() && v.status().message().find("elements") != std::string::npos ? 0 : 1;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

}  // namespace
}  // namespace heed::recording
