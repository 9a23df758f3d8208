// Private to src/recording: MCAP json and protobuf messages rewritten as ROS 2 CDR under a
// ros2msg definition synthesized from their schema (mcap.h describes the mapping), so the
// decoder, the field reader and the role mapping read them as they read ROS 2 messages.
#pragma once

#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/status.h"

namespace heed::recording::internal {

// The synthesized types: types[0] is the root.
struct SynField {
  enum Kind : uint8_t { kBool, kInt32, kUInt32, kInt64, kUInt64, kFloat32, kFloat64, kString,
                        kBytes, kMessage };
  std::string key;   // the JSON key / protobuf field name as given
  std::string name;  // the ros2msg field name (key made a valid identifier, unique)
  Kind kind = kFloat64;
  bool repeated = false;
  int32_t message = -1;  // kMessage: index into the types
  int number = 0;        // protobuf: the field number
};
struct SynType {
  std::string name;  // ros2msg "pkg/Type"
  std::vector<SynField> fields;
};
// The ros2msg text: the root's fields, then "=====" + "MSG: pkg/Type" for each other type.
std::string SynDefinition(const std::vector<SynType>& types);
// `key` as a ros2msg field name: [A-Za-z][A-Za-z0-9_]*, unique among `taken` (added to it).
std::string SynFieldName(std::string_view key, std::vector<std::string>* taken);

class MessageTranscoder {
 public:
  virtual ~MessageTranscoder() = default;
  const std::string& type() const { return type_; }              // "pkg/Type"
  const std::string& definition() const { return definition_; }  // ros2msg text
  // One message as CDR (its 4-byte encapsulation header included) into *out (reused). Errors
  // say what is wrong with the message (no topic or path).
  virtual Status Transcode(std::span<const uint8_t> in, std::vector<uint8_t>* out) = 0;

 protected:
  std::string type_, definition_;
};

// json: `schema_encoding` "jsonschema" (schema_data the JSON Schema) or "" (schemaless: the
// types are inferred from `samples`, the channel's first messages). `schema_name` names the
// root type ("" for schemaless: "json/<topic>").
Result<std::unique_ptr<MessageTranscoder>> MakeJsonTranscoder(
    const std::string& topic, const std::string& schema_name, const std::string& schema_encoding,
    std::string_view schema_data, const std::vector<std::span<const uint8_t>>& samples);

// protobuf: schema_data a serialized FileDescriptorSet, schema_name the message's full name.
Result<std::unique_ptr<MessageTranscoder>> MakeProtobufTranscoder(const std::string& schema_name,
                                                                  std::string_view schema_data);

// A little-endian XCDR1 writer (ROS 2 alignment: a primitive of n bytes at a multiple of n
// from the end of the 4-byte header).
class CdrWriter {
 public:
  explicit CdrWriter(std::vector<uint8_t>* out) : out_(out) {
    out_->assign(4, 0);
    (*out_)[1] = 0x01;  // CDR_LE
  }
  template <typename T>
  void Put(T v) {
    Align(sizeof(T));
    const size_t at = out_->size();
    out_->resize(at + sizeof(T));
    std::memcpy(out_->data() + at, &v, sizeof(T));
  }
  void String(std::string_view s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    out_->insert(out_->end(), s.begin(), s.end());
    out_->push_back(0);
  }
  void Bytes(std::span<const uint8_t> b) {
    Put<uint32_t>(static_cast<uint32_t>(b.size()));
    out_->insert(out_->end(), b.begin(), b.end());
  }
  size_t size() const { return out_->size(); }

 private:
  void Align(size_t n) {
    const size_t pos = out_->size() - 4;
    const size_t pad = (n - pos % n) % n;
    out_->insert(out_->end(), pad, 0);
  }
  std::vector<uint8_t>* out_;
};

}  // namespace heed::recording::internal
