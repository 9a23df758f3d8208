// Messages decoded at run time from the definitions a recording carries (docs/method.md M10): ROS 1
// `message_definition` text and MCAP `ros2msg` schemas (both: the root type's fields, then
// "=====" lines and "MSG: pkg/Type" sections for every nested type), constants and fixed,
// bounded and unbounded arrays included. No generated code.
//
// Two ways to read a message:
// - Decode(): the whole message as a Value tree (for `heed inspect --jsonl`). Arrays of
//   fixed-size primitives (image and point-cloud data) are views into the message buffer,
//   never copied.
// - FieldReader: a plan compiled once per (schema, field paths) that walks the wire bytes and
//   returns only the requested numbers/strings, without building a tree (for the role mapping,
//   which reads millions of messages).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/status.h"
#include "heed/recording/recording.h"

namespace heed::recording {

enum class FieldType : uint8_t {
  kBool, kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kInt64, kUInt64,
  kFloat32, kFloat64,
  kString, kWString,  // ROS 2 wstring
  kTime, kDuration,   // ROS 1 builtins: {uint32 sec, uint32 nsec} / {int32 sec, int32 nsec}
  kMessage,           // a nested type: FieldDef::message
};
const char* FieldTypeName(FieldType t);
// Bytes on the wire of a fixed-size primitive (bool..float64: 1..8, time/duration: 8); 0 for
// strings and messages.
int FieldTypeSize(FieldType t);

enum class ArrayKind : uint8_t { kScalar, kFixed, kDynamic, kBounded };

struct FieldDef {
  std::string name;
  FieldType type = FieldType::kInt32;
  int32_t message = -1;         // index into MessageSchema::types when type == kMessage
  ArrayKind array = ArrayKind::kScalar;
  uint32_t array_size = 0;      // kFixed: the length; kBounded: the bound
  uint32_t string_bound = 0;    // string<=N (ROS 2), 0 = unbounded
  int line = 0;                 // 1-based line of the definition text (for messages)
};

struct ConstantDef {
  std::string name;
  FieldType type = FieldType::kInt32;
  std::string value;  // as written in the definition
};

struct MessageDef {
  std::string name;  // full name as the definition gives it ("geometry_msgs/Pose")
  std::vector<FieldDef> fields;
  std::vector<ConstantDef> constants;
  bool has_header = false;  // first field is a std_msgs/Header named "header"
};

struct MessageSchema {
  WireFormat format = WireFormat::kRos1;
  std::vector<MessageDef> types;  // types[0] is the root
  const MessageDef& root() const { return types[0]; }
};

// Parses `definition` for root type `type`. Dependencies are resolved by full name, by short
// name within the same package, and ROS 1's "Header" -> std_msgs/Header; ROS 2 names
// "pkg/msg/Type" and "pkg/Type" are the same type. Errors name the line and the problem.
Result<MessageSchema> ParseSchema(const std::string& type, std::string_view definition,
                                  WireFormat format);

// A decoded value. Strings are views into the message buffer (valid as long as the buffer).
struct Value {
  enum class Kind : uint8_t {
    kBool, kInt, kUInt, kDouble, kString, kTime,  // kTime: sec + nsec (time and duration)
    kPrimitiveArray,  // a view: `elem` type, `count` elements at `bytes` (little endian
                      // unless `big_endian`, unaligned; ROS 2 alignment already applied to
                      // the start). bool..float64 only; time[] is a kArray of kTime.
    kArray,           // of strings or messages: `items`
    kMessage,         // `items` in the order of `def->fields`
  };
  Kind kind = Kind::kInt;
  FieldType elem = FieldType::kUInt8;  // kPrimitiveArray; also the original type of scalars
  bool big_endian = false;             // kPrimitiveArray (and wstring) of a CDR_BE message
  bool duration = false;               // kTime: a ROS 1 duration / builtin_interfaces Duration
  int64_t i = 0;                       // kInt, kBool, kTime (sec)
  uint64_t u = 0;                      // kUInt, kTime (nsec)
  double d = 0.0;                      // kDouble
  std::string_view str;                // kString (ROS 2 CDR: without the NUL; a wstring:
                                       // the raw UTF-16 code units, one per uint32)
  std::span<const uint8_t> bytes;      // kPrimitiveArray
  size_t count = 0;                    // kPrimitiveArray
  std::vector<Value> items;            // kArray, kMessage
  const MessageDef* def = nullptr;     // kMessage

  // Field of a message by name, or nullptr.
  const Value* Field(std::string_view name) const;
  // A dot path ("pose.pose.position.x", "objects[2].label"), or nullptr.
  const Value* Find(std::string_view path) const;
  // A number as double (bool, ints, floats; kTime as sec + 1e-9 nsec); nullopt otherwise.
  std::optional<double> AsDouble() const;
  // Element i of a kPrimitiveArray as double.
  double ArrayElement(size_t i) const;
};

// Budgets of one message against hostile definitions: `E1[1000000] pad` with E1 = E2[1000000]
// and E2 empty takes no bytes on the wire but is 10^12 elements.
struct DecodeOptions {
  // Decoded elements per message, empty messages included. Decode(): every value of the tree
  // (each field, each array element; ~100 bytes each, so the default caps a tree near 0.4 GB).
  // FieldReader: the elements of arrays of strings and messages it walks one by one.
  uint64_t max_elements = uint64_t{1} << 22;
  // FieldReader::Compile: parts of the compiled plan (fields of nested types expanded).
  uint64_t max_plan_parts = uint64_t{1} << 20;
  std::string Validate() const;
};

// Decodes one message. Errors (a buffer too short, a string or array longer than the buffer,
// a bounded sequence over its bound, more elements than options.max_elements) say which
// field and the byte offset.
Result<Value> Decode(const MessageSchema& schema, std::span<const uint8_t> data,
                     const DecodeOptions& options = {});

// A decoded message's time (M10): header.stamp (sec + 1e-9 nsec) when it has a std_msgs/Header
// and the stamp is not 0, else the log time.
double MessageTime(const MessageSchema& schema, const Value& message, int64_t log_time_ns);

// Writes a decoded value as JSON (docs/method.md M10 `heed inspect --jsonl`): fields named as in
// the definition, arrays as arrays, times as {"sec","nsec"} (ROS 1) or the message's own
// {"sec","nanosec"} fields (ROS 2), uint8[] data as arrays of numbers, non-finite floats as
// null. Numbers are the shortest text that reads back exactly (float32 as a float: 0.1f ->
// 0.1; 64-bit integers in full); bools and bool[] as true/false; string bytes that are not
// UTF-8 become U+FFFD, so the line is always valid JSON.
void AppendJson(const Value& v, WireFormat format, std::string* out);

// A compiled reader of a few fields from every message of one schema.
// Paths are dot paths from the root; `array_path` (optional) names an array of messages whose
// elements are read with element-relative paths. A path ends at a number (bool and integers
// as double), a string, a time as seconds (ROS 1 time/duration and ROS 2 builtin_interfaces
// Time/Duration messages: "header.stamp"; their parts too: "stamp.sec", ROS 1 "stamp.nsec",
// ROS 2 "stamp.nanosec"), or an element of a fixed-size numeric array ("covariance[0]").
// Read() checks every length it meets against the buffer but stops after the last requested
// field, so bytes after it are not validated.
class FieldReader {
 public:
  struct Spec {
    std::vector<std::string> paths;   // root-relative numeric or string fields
    std::string array_path;           // "" = none
    std::vector<std::string> element_paths;  // relative to each element of array_path
  };
  // Errors name the path that does not resolve or is not a scalar field.
  static Result<FieldReader> Compile(const MessageSchema& schema, const Spec& spec,
                                     const DecodeOptions& options = {});

  struct Output {
    std::vector<double> values;       // one per Spec::paths (NaN when a string is not a number)
    std::vector<std::string_view> strings;  // one per Spec::paths (empty unless a string field)
    size_t elements = 0;
    // elements × element_paths, row major
    std::vector<double> element_values;
    std::vector<std::string_view> element_strings;
  };
  // Reads one message into `out` (reused across calls to avoid allocations).
  Status Read(std::span<const uint8_t> data, Output* out) const;

  const Spec& spec() const { return spec_; }

 private:
  struct Impl;  // the compiled plan (implementation's choice)
  Spec spec_;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace heed::recording
