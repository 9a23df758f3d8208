// The shared part of ros1_decode_fuzz and cdr_decode_fuzz: a few real message definitions
// (nav_msgs/Odometry, sensor_msgs/PointCloud2 and a custom type with arrays of messages), the
// input's first byte picks one and the rest is the message. Decode, AppendJson and a
// FieldReader on a few paths; when Decode succeeds the FieldReader must succeed too and give
// the same numbers and strings (else abort: a find).
#pragma once

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "heed/recording/message.h"

namespace heed::fuzz {

struct DecodeCase {
  const char* type;
  const char* definition;
  recording::FieldReader::Spec spec;
};

struct CompiledCase {
  recording::MessageSchema schema;
  recording::FieldReader reader;
  recording::FieldReader::Spec spec;
};

inline std::vector<CompiledCase> CompileCases(const std::vector<DecodeCase>& cases,
                                              recording::WireFormat format) {
  std::vector<CompiledCase> out;
  for (const DecodeCase& c : cases) {
    auto schema = recording::ParseSchema(c.type, c.definition, format);
    if (!schema.ok()) {
      std::fprintf(stderr, "heed fuzz: schema %s: %s\n", c.type,
                   schema.status().message().c_str());
      std::abort();
    }
    auto reader = recording::FieldReader::Compile(*schema, c.spec);
    if (!reader.ok()) {
      std::fprintf(stderr, "heed fuzz: reader %s: %s\n", c.type,
                   reader.status().message().c_str());
      std::abort();
    }
    out.push_back({std::move(*schema), std::move(*reader), c.spec});
  }
  return out;
}

// The value at `path` of a decoded message, also "name[i]" of a fixed-size numeric array (which
// Value::Find does not index): 0 = absent, 1 = a number in *num, 2 = a string in *str.
inline int ValueAt(const recording::Value& root, const std::string& path, double* num,
                    std::string_view* str) {
  const size_t open = path.rfind('[');
  if (open != std::string::npos && path.back() == ']') {
    const recording::Value* arr = root.Find(path.substr(0, open));
    if (arr != nullptr && arr->kind == recording::Value::Kind::kPrimitiveArray) {
      const size_t i = std::stoul(path.substr(open + 1));
      if (i >= arr->count) return 0;
      *num = arr->ArrayElement(i);
      return 1;
    }
  }
  const recording::Value* v = root.Find(path);
  if (const size_t dot = path.rfind('.'); v == nullptr && dot != std::string::npos) {
    // ROS 1 time/duration parts: "stamp.sec", "stamp.nsec" of a kTime value.
    const recording::Value* t = root.Find(path.substr(0, dot));
    const std::string part = path.substr(dot + 1);
    if (t != nullptr && t->kind == recording::Value::Kind::kTime &&
        (part == "sec" || part == "nsec")) {
      *num = part == "sec" ? static_cast<double>(t->i) : static_cast<double>(t->u);
      return 1;
    }
  }
  if (v == nullptr) return 0;
  if (v->kind == recording::Value::Kind::kString) {
    *str = v->str;
    return 2;
  }
  const auto d = v->AsDouble();
  if (!d) return 0;
  *num = *d;
  return 1;
}

inline bool SameNumber(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b ||
         std::fabs(a - b) <= 1e-9 * std::max(std::fabs(a), std::fabs(b));
}

inline void CheckAgainstDecode(const recording::Value& v, const recording::FieldReader::Spec& spec,
                               const recording::FieldReader::Output& out) {
  Check(out.values.size() == spec.paths.size(), "one value per path");
  for (size_t k = 0; k < spec.paths.size(); ++k) {
    double num = 0;
    std::string_view str;
    const int kind = ValueAt(v, spec.paths[k], &num, &str);
    Check(kind != 0, "path present in the decoded message");
    if (kind == 2) {
      Check(k < out.strings.size() && out.strings[k] == str, "same string as Decode");
    } else {
      Check(SameNumber(out.values[k], num), "same number as Decode");
    }
  }
  if (spec.array_path.empty()) return;
  const recording::Value* arr = v.Find(spec.array_path);
  Check(arr != nullptr && arr->kind == recording::Value::Kind::kArray, "array decoded");
  Check(out.elements == arr->items.size(), "same element count as Decode");
  const size_t n = spec.element_paths.size();
  for (size_t e = 0; e < out.elements; ++e) {
    for (size_t k = 0; k < n; ++k) {
      double num = 0;
      std::string_view str;
      const int kind = ValueAt(arr->items[e], spec.element_paths[k], &num, &str);
      Check(kind != 0, "element path present");
      const size_t at = e * n + k;
      if (kind == 2) {
        Check(at < out.element_strings.size() && out.element_strings[at] == str,
              "same element string as Decode");
      } else {
        Check(at < out.element_values.size() && SameNumber(out.element_values[at], num),
              "same element number as Decode");
      }
    }
  }
}

inline int RunDecodeCase(const std::vector<CompiledCase>& cases, recording::WireFormat format,
                         const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const CompiledCase& c = cases[data[0] % cases.size()];
  // A copy of exactly the message bytes, so ASan sees any read past its end.
  std::vector<uint8_t> msg(data + 1, data + size);
  const std::span<const uint8_t> bytes(msg.data(), msg.size());
  auto v = recording::Decode(c.schema, bytes);
  recording::FieldReader::Output out;
  const Status read = c.reader.Read(bytes, &out);
  if (v.ok()) {
    std::string json;
    recording::AppendJson(*v, format, &json);
    Check(!json.empty() && json.front() == '{', "JSON object");
    if (!read.ok()) std::fprintf(stderr, "FieldReader: %s\n", read.message().c_str());
    Check(read.ok(), "FieldReader reads what Decode decodes");
    CheckAgainstDecode(*v, c.spec, out);
  }
  return 0;
}

}  // namespace heed::fuzz
