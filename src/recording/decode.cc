// Decode: one ROS 1 / CDR message -> a Value tree; Value accessors.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "heed/recording/message.h"
#include "message_internal.h"

namespace heed::recording {

namespace internal {

Status ReadCdrHeader(std::span<const uint8_t> data, CdrHeader* header) {
  if (data.size() < 4) {
    return InvalidInput("CDR message of " + std::to_string(data.size()) +
                        " bytes: shorter than its 4-byte encapsulation header");
  }
  // The representation identifier is big endian: 0x0000 CDR_BE, 0x0001 CDR_LE (XCDR1),
  // 0x0006 / 0x0007 plain XCDR2 (8-byte types aligned to 4).
  const unsigned kind = (unsigned{data[0]} << 8) | data[1];
  switch (kind) {
    case 0x0000:
      *header = {true, 8};
      return Status::Ok();
    case 0x0001:
      *header = {false, 8};
      return Status::Ok();
    case 0x0006:
      *header = {true, 4};
      return Status::Ok();
    case 0x0007:
      *header = {false, 4};
      return Status::Ok();
    default:
      break;
  }
  char hex[8];
  std::snprintf(hex, sizeof(hex), "0x%04x", kind);
  return InvalidInput(std::string("unsupported CDR encapsulation ") + hex +
                      " (supported: CDR_BE, CDR_LE, plain CDR2)");
}

}  // namespace internal

namespace {

using internal::Load;

struct PathElem {
  const std::string* name;
  int64_t index;  // -1: not an array element
};

class Decoder {
 public:
  Decoder(const MessageSchema& schema, std::span<const uint8_t> data,
          const DecodeOptions& options)
      : schema_(schema),
        data_(data.data()),
        size_(data.size()),
        cdr_(schema.format == WireFormat::kCdr),
        max_elements_(options.max_elements),
        budget_(options.max_elements) {}

  Result<Value> Run() {
    if (cdr_) {
      internal::CdrHeader h;
      HEED_RETURN_IF_ERROR(internal::ReadCdrHeader({data_, size_}, &h));
      big_ = h.big_endian;
      max_align_ = h.max_align;
      pos_ = origin_ = 4;
    }
    Value root;
    HEED_RETURN_IF_ERROR(Charge(1));
    HEED_RETURN_IF_ERROR(DecodeMessage(0, &root));
    return root;
  }

 private:
  Status Fail(const std::string& what) const {
    std::string path;
    for (const PathElem& e : path_) {
      if (!path.empty() && e.name != nullptr) path += '.';
      if (e.name != nullptr) path += *e.name;
      if (e.index >= 0) path += "[" + std::to_string(e.index) + "]";
    }
    if (path.empty()) path = schema_.root().name;
    return InvalidInput("field '" + path + "' at byte " + std::to_string(pos_) + ": " + what);
  }

  void Align(size_t n) {
    if (!cdr_ || n <= 1) return;
    const size_t a = n < max_align_ ? n : max_align_;  // a power of two
    pos_ += (origin_ - pos_) & (a - 1);
  }
  size_t Left() const { return pos_ <= size_ ? size_ - pos_ : 0; }
  // Takes `n` values from the message's budget before they are allocated.
  Status Charge(uint64_t n) {
    if (n <= budget_) {
      budget_ -= n;
      return Status::Ok();
    }
    return Fail("the message decodes into more than " + std::to_string(max_elements_) +
                " elements (DecodeOptions::max_elements)");
  }
  uint64_t TypeMin(int32_t type) {
    if (type_min_.empty()) type_min_ = internal::MinWireSizes(schema_);
    return type_min_[static_cast<size_t>(type)];
  }
  Status Need(uint64_t n, const char* what) const {
    if (pos_ <= size_ && n <= size_ - pos_) return Status::Ok();
    return Fail("needs " + std::to_string(n) + " bytes for " + what + ", " +
                std::to_string(Left()) + " left (message of " + std::to_string(size_) + " bytes)");
  }

  Status ReadU32(uint32_t* v, const char* what) {
    Align(4);
    HEED_RETURN_IF_ERROR(Need(4, what));
    *v = Load<uint32_t>(data_ + pos_, big_);
    pos_ += 4;
    return Status::Ok();
  }

  // The element count of an array field: fixed, or a uint32 prefix (checked against the bound
  // and against what the rest of the buffer can hold).
  Status ReadCount(const FieldDef& f, uint64_t min_elem_size, uint64_t* count) {
    if (f.array == ArrayKind::kFixed) {
      *count = f.array_size;
    } else {
      uint32_t n = 0;
      HEED_RETURN_IF_ERROR(ReadU32(&n, "an array length"));
      if (f.array == ArrayKind::kBounded && n > f.array_size) {
        pos_ -= 4;
        return Fail("sequence of " + std::to_string(n) + " elements over its bound " +
                    std::to_string(f.array_size));
      }
      *count = n;
    }
    const uint64_t left = Left();
    const bool too_many =
        min_elem_size > 0 ? *count > left / min_elem_size : *count > kMaxEmptyElements;
    if (too_many) {
      return Fail("array of " + std::to_string(*count) + " elements longer than the " +
                  std::to_string(left) + " bytes left");
    }
    return Status::Ok();
  }

  Status DecodeString(const FieldDef& f, Value* out) {
    uint32_t len = 0;
    HEED_RETURN_IF_ERROR(ReadU32(&len, "a string length"));
    out->kind = Value::Kind::kString;
    out->elem = f.type;
    out->big_endian = big_;
    const uint64_t unit = f.type == FieldType::kWString ? 4 : 1;
    if (uint64_t{len} * unit > Left()) {
      pos_ -= 4;
      return Fail("string of " + std::to_string(len) + " bytes longer than the " +
                  std::to_string(Left() - 4) + " bytes left");
    }
    const char* p = reinterpret_cast<const char*>(data_ + pos_);
    size_t chars = len;
    if (cdr_ && f.type == FieldType::kString && len > 0 && p[len - 1] == '\0') --chars;
    if (f.string_bound != 0 && chars > f.string_bound) {
      pos_ -= 4;
      return Fail("string of " + std::to_string(chars) + " characters over its bound " +
                  std::to_string(f.string_bound));
    }
    out->str = std::string_view(p, f.type == FieldType::kWString ? len * 4 : chars);
    pos_ += len * unit;
    return Status::Ok();
  }

  Status DecodePrimitive(FieldType t, Value* out) {
    const int size = FieldTypeSize(t);
    Align(t == FieldType::kTime || t == FieldType::kDuration ? 4 : size);
    HEED_RETURN_IF_ERROR(Need(size, FieldTypeName(t)));
    const uint8_t* p = data_ + pos_;
    pos_ += size;
    out->elem = t;
    switch (t) {
      case FieldType::kBool:
        out->kind = Value::Kind::kBool;
        out->i = p[0] != 0;
        break;
      case FieldType::kInt8:
        out->kind = Value::Kind::kInt;
        out->i = static_cast<int8_t>(p[0]);
        break;
      case FieldType::kInt16:
        out->kind = Value::Kind::kInt;
        out->i = Load<int16_t>(p, big_);
        break;
      case FieldType::kInt32:
        out->kind = Value::Kind::kInt;
        out->i = Load<int32_t>(p, big_);
        break;
      case FieldType::kInt64:
        out->kind = Value::Kind::kInt;
        out->i = Load<int64_t>(p, big_);
        break;
      case FieldType::kUInt8:
        out->kind = Value::Kind::kUInt;
        out->u = p[0];
        break;
      case FieldType::kUInt16:
        out->kind = Value::Kind::kUInt;
        out->u = Load<uint16_t>(p, big_);
        break;
      case FieldType::kUInt32:
        out->kind = Value::Kind::kUInt;
        out->u = Load<uint32_t>(p, big_);
        break;
      case FieldType::kUInt64:
        out->kind = Value::Kind::kUInt;
        out->u = Load<uint64_t>(p, big_);
        break;
      case FieldType::kFloat32:
        out->kind = Value::Kind::kDouble;
        out->d = Load<float>(p, big_);
        break;
      case FieldType::kFloat64:
        out->kind = Value::Kind::kDouble;
        out->d = Load<double>(p, big_);
        break;
      case FieldType::kTime:
        out->kind = Value::Kind::kTime;
        out->i = Load<uint32_t>(p, big_);
        out->u = Load<uint32_t>(p + 4, big_);
        break;
      case FieldType::kDuration:
        out->kind = Value::Kind::kTime;
        out->duration = true;
        out->i = Load<int32_t>(p, big_);
        out->u = static_cast<uint64_t>(static_cast<int64_t>(Load<int32_t>(p + 4, big_)));
        break;
      default:
        break;
    }
    return Status::Ok();
  }

  // One element (or the scalar) of field `f`.
  Status DecodeOne(const FieldDef& f, Value* out) {
    if (f.type == FieldType::kMessage) return DecodeMessage(f.message, out);
    if (f.type == FieldType::kString || f.type == FieldType::kWString) {
      return DecodeString(f, out);
    }
    return DecodePrimitive(f.type, out);
  }

  Status DecodeField(const FieldDef& f, Value* out) {
    if (f.array == ArrayKind::kScalar) return DecodeOne(f, out);
    const bool numeric = f.type != FieldType::kMessage && f.type != FieldType::kString &&
                         f.type != FieldType::kWString && f.type != FieldType::kTime &&
                         f.type != FieldType::kDuration;
    const uint64_t elem_min = f.type == FieldType::kMessage
                                  ? TypeMin(f.message)
                              : numeric ? static_cast<uint64_t>(FieldTypeSize(f.type))
                              : f.type == FieldType::kString || f.type == FieldType::kWString ? 4
                                                                                              : 8;
    uint64_t count = 0;
    HEED_RETURN_IF_ERROR(ReadCount(f, elem_min, &count));
    if (numeric) {
      const size_t size = static_cast<size_t>(FieldTypeSize(f.type));
      if (count > 0) Align(size);  // an empty array is not aligned (as Fast-CDR / foxglove)
      HEED_RETURN_IF_ERROR(Need(count * size, "the array"));
      out->kind = Value::Kind::kPrimitiveArray;
      out->elem = f.type;
      out->big_endian = big_;
      out->count = static_cast<size_t>(count);
      out->bytes = {data_ + pos_, static_cast<size_t>(count * size)};
      pos_ += count * size;
      return Status::Ok();
    }
    out->kind = Value::Kind::kArray;
    out->elem = f.type;
    HEED_RETURN_IF_ERROR(Charge(count));
    out->items.resize(static_cast<size_t>(count));
    for (uint64_t i = 0; i < count; ++i) {
      path_.push_back({nullptr, static_cast<int64_t>(i)});
      HEED_RETURN_IF_ERROR(DecodeOne(f, &out->items[i]));
      path_.pop_back();
    }
    return Status::Ok();
  }

  Status DecodeMessage(int32_t type, Value* out) {
    const MessageDef& def = schema_.types[static_cast<size_t>(type)];
    out->kind = Value::Kind::kMessage;
    out->elem = FieldType::kMessage;
    out->def = &def;
    if (def.fields.empty()) {
      // ROS 2 serializes an empty message as one dummy uint8.
      if (cdr_) {
        HEED_RETURN_IF_ERROR(Need(1, "the placeholder byte of an empty message"));
        ++pos_;
      }
      return Status::Ok();
    }
    HEED_RETURN_IF_ERROR(Charge(def.fields.size()));
    out->items.resize(def.fields.size());
    for (size_t i = 0; i < def.fields.size(); ++i) {
      path_.push_back({&def.fields[i].name, -1});
      HEED_RETURN_IF_ERROR(DecodeField(def.fields[i], &out->items[i]));
      path_.pop_back();
    }
    return Status::Ok();
  }

  // Arrays of empty ROS 1 messages take no bytes; this caps what a hostile count allocates.
  static constexpr uint64_t kMaxEmptyElements = uint64_t{1} << 20;

  const MessageSchema& schema_;
  const uint8_t* data_;
  size_t size_;
  bool cdr_;
  bool big_ = false;
  uint32_t max_align_ = 8;
  size_t pos_ = 0;
  size_t origin_ = 0;
  uint64_t max_elements_;
  uint64_t budget_;
  std::vector<uint64_t> type_min_;  // MinWireSizes, computed at the first array of messages
  std::vector<PathElem> path_;
};

}  // namespace

std::string DecodeOptions::Validate() const {
  if (max_elements == 0) return "max_elements must be > 0";
  if (max_plan_parts == 0) return "max_plan_parts must be > 0";
  return {};
}

Result<Value> Decode(const MessageSchema& schema, std::span<const uint8_t> data,
                     const DecodeOptions& options) {
  if (schema.types.empty()) return InvalidInput("decode with an empty schema");
  if (const std::string e = options.Validate(); !e.empty()) return InvalidInput("decode: " + e);
  return Decoder(schema, data, options).Run();
}

const Value* Value::Field(std::string_view name) const {
  if (kind != Kind::kMessage || def == nullptr) return nullptr;
  for (size_t i = 0; i < def->fields.size() && i < items.size(); ++i) {
    if (def->fields[i].name == name) return &items[i];
  }
  return nullptr;
}

const Value* Value::Find(std::string_view path) const {
  const Value* v = this;
  while (!path.empty() && v != nullptr) {
    if (path.front() == '.') {
      path.remove_prefix(1);
      continue;
    }
    if (path.front() == '[') {
      const size_t close = path.find(']');
      if (close == std::string_view::npos) return nullptr;
      size_t index = 0;
      const auto [ptr, ec] = std::from_chars(path.data() + 1, path.data() + close, index);
      if (ec != std::errc() || ptr != path.data() + close) return nullptr;
      path.remove_prefix(close + 1);
      if (v->kind != Kind::kArray || index >= v->items.size()) return nullptr;
      v = &v->items[index];
      continue;
    }
    const size_t end = path.find_first_of(".[");
    v = v->Field(path.substr(0, end));
    path = end == std::string_view::npos ? std::string_view() : path.substr(end);
  }
  return v;
}

std::optional<double> Value::AsDouble() const {
  switch (kind) {
    case Kind::kBool:
    case Kind::kInt:
      return static_cast<double>(i);
    case Kind::kUInt:
      return static_cast<double>(u);
    case Kind::kDouble:
      return d;
    case Kind::kTime:
      return static_cast<double>(i) + 1e-9 * static_cast<double>(static_cast<int64_t>(u));
    case Kind::kMessage:
      if (def != nullptr && items.size() == 2 && internal::IsRos2TimeMessage(*def)) {
        return static_cast<double>(items[0].i) + 1e-9 * static_cast<double>(items[1].u);
      }
      return std::nullopt;
    default:
      return std::nullopt;
  }
}

double Value::ArrayElement(size_t index) const {
  if (kind != Kind::kPrimitiveArray || index >= count) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const size_t size = static_cast<size_t>(FieldTypeSize(elem));
  return internal::LoadAsDouble(elem, bytes.data() + index * size, big_endian);
}

double MessageTime(const MessageSchema& schema, const Value& v, int64_t log_time_ns) {
  if (schema.root().has_header) {
    if (const Value* st = v.Find("header.stamp")) {
      double t = 0;
      if (st->kind == Value::Kind::kTime) {
        t = static_cast<double>(st->i) + static_cast<double>(st->u) * 1e-9;
      } else if (const Value *sec = st->Field("sec"), *ns = st->Field("nanosec"); sec && ns) {
        t = sec->AsDouble().value_or(0) + ns->AsDouble().value_or(0) * 1e-9;
      }
      if (t != 0.0 && std::isfinite(t)) return t;
    }
  }
  // The log time, seconds and nanoseconds apart (as the role readers' LogTime).
  return static_cast<double>(log_time_ns / 1000000000) +
         static_cast<double>(log_time_ns % 1000000000) * 1e-9;
}

}  // namespace heed::recording
