// AppendJson: a decoded Value as JSON (`heed inspect --jsonl`, docs/method.md M10).
#include <charconv>
#include <cmath>
#include <string>

#include "heed/recording/message.h"
#include "message_internal.h"

namespace heed::recording {
namespace {

void AppendInt(int64_t v, std::string* out) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}
void AppendUInt(uint64_t v, std::string* out) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}
// Shortest text that reads back as the same number; float32 values as floats (1.1f -> 1.1).
void AppendDouble(double v, bool is_float, std::string* out) {
  if (!std::isfinite(v)) {
    out->append("null");
    return;
  }
  char buf[32];
  const auto r = is_float ? std::to_chars(buf, buf + sizeof(buf), static_cast<float>(v))
                          : std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}

void AppendCodePoint(uint32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xc0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xe0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3f)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
  } else {
    out->push_back(static_cast<char>(0xf0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3f)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3f)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3f)));
  }
}

constexpr uint32_t kReplacement = 0xfffd;

void AppendEscaped(uint32_t cp, std::string* out) {
  static const char kHex[] = "0123456789abcdef";
  switch (cp) {
    case '"':
      out->append("\\\"");
      return;
    case '\\':
      out->append("\\\\");
      return;
    case '\n':
      out->append("\\n");
      return;
    case '\r':
      out->append("\\r");
      return;
    case '\t':
      out->append("\\t");
      return;
    case '\b':
      out->append("\\b");
      return;
    case '\f':
      out->append("\\f");
      return;
    default:
      break;
  }
  if (cp < 0x20) {
    out->append("\\u00");
    out->push_back(kHex[cp >> 4]);
    out->push_back(kHex[cp & 0xf]);
    return;
  }
  AppendCodePoint(cp, out);
}

// Length of the valid UTF-8 sequence at s[i], or 0.
size_t Utf8Length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<uint8_t>(s[i + k]); };
  const uint8_t c = b(0);
  size_t n = 0;
  uint32_t cp = 0;
  if (c >= 0xc2 && c <= 0xdf) {
    n = 2, cp = c & 0x1f;
  } else if (c >= 0xe0 && c <= 0xef) {
    n = 3, cp = c & 0x0f;
  } else if (c >= 0xf0 && c <= 0xf4) {
    n = 4, cp = c & 0x07;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((b(k) & 0xc0) != 0x80) return 0;
    cp = (cp << 6) | (b(k) & 0x3f);
  }
  if ((n == 3 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) ||
      (n == 4 && (cp < 0x10000 || cp > 0x10ffff))) {
    return 0;
  }
  return n;
}

// A UTF-8 string (bytes that are not UTF-8 become U+FFFD).
void AppendString(std::string_view s, std::string* out) {
  out->push_back('"');
  for (size_t i = 0; i < s.size();) {
    const uint8_t c = static_cast<uint8_t>(s[i]);
    if (c < 0x80) {
      if (c >= 0x20 && c != '"' && c != '\\') {
        out->push_back(static_cast<char>(c));
      } else {
        AppendEscaped(c, out);
      }
      ++i;
      continue;
    }
    const size_t n = Utf8Length(s, i);
    if (n == 0) {
      AppendCodePoint(kReplacement, out);
      ++i;
    } else {
      out->append(s.substr(i, n));
      i += n;
    }
  }
  out->push_back('"');
}

// A ROS 2 wstring as Fast-DDS writes it: UTF-16 code units, each in a uint32.
void AppendWString(std::string_view raw, bool big_endian, std::string* out) {
  out->push_back('"');
  const auto* p = reinterpret_cast<const uint8_t*>(raw.data());
  const size_t n = raw.size() / 4;
  for (size_t k = 0; k < n; ++k) {
    uint32_t u = internal::Load<uint32_t>(p + 4 * k, big_endian);
    if (u >= 0xd800 && u <= 0xdbff && k + 1 < n) {
      const uint32_t lo = internal::Load<uint32_t>(p + 4 * (k + 1), big_endian);
      if (lo >= 0xdc00 && lo <= 0xdfff) {
        u = 0x10000 + ((u - 0xd800) << 10) + (lo - 0xdc00);
        ++k;
      }
    }
    if ((u >= 0xd800 && u <= 0xdfff) || u > 0x10ffff) u = kReplacement;
    AppendEscaped(u, out);
  }
  out->push_back('"');
}

void AppendArrayElement(const Value& v, size_t k, std::string* out) {
  const size_t size = static_cast<size_t>(FieldTypeSize(v.elem));
  const uint8_t* p = v.bytes.data() + k * size;
  const bool be = v.big_endian;
  switch (v.elem) {
    case FieldType::kBool:
      out->append(p[0] != 0 ? "true" : "false");
      break;
    case FieldType::kInt8:
      AppendInt(static_cast<int8_t>(p[0]), out);
      break;
    case FieldType::kUInt8:
      AppendUInt(p[0], out);
      break;
    case FieldType::kInt16:
      AppendInt(internal::Load<int16_t>(p, be), out);
      break;
    case FieldType::kUInt16:
      AppendUInt(internal::Load<uint16_t>(p, be), out);
      break;
    case FieldType::kInt32:
      AppendInt(internal::Load<int32_t>(p, be), out);
      break;
    case FieldType::kUInt32:
      AppendUInt(internal::Load<uint32_t>(p, be), out);
      break;
    case FieldType::kInt64:
      AppendInt(internal::Load<int64_t>(p, be), out);
      break;
    case FieldType::kUInt64:
      AppendUInt(internal::Load<uint64_t>(p, be), out);
      break;
    case FieldType::kFloat32:
      AppendDouble(internal::Load<float>(p, be), true, out);
      break;
    case FieldType::kFloat64:
      AppendDouble(internal::Load<double>(p, be), false, out);
      break;
    default:
      out->append("null");
      break;
  }
}

}  // namespace

void AppendJson(const Value& v, WireFormat format, std::string* out) {
  switch (v.kind) {
    case Value::Kind::kBool:
      out->append(v.i != 0 ? "true" : "false");
      return;
    case Value::Kind::kInt:
      AppendInt(v.i, out);
      return;
    case Value::Kind::kUInt:
      AppendUInt(v.u, out);
      return;
    case Value::Kind::kDouble:
      AppendDouble(v.d, v.elem == FieldType::kFloat32, out);
      return;
    case Value::Kind::kString:
      if (v.elem == FieldType::kWString) {
        AppendWString(v.str, v.big_endian, out);
      } else {
        AppendString(v.str, out);
      }
      return;
    case Value::Kind::kTime:
      // Only ROS 1 has time/duration builtins; ROS 2 times are messages {sec, nanosec}.
      out->append("{\"sec\":");
      AppendInt(v.i, out);
      out->append(",\"nsec\":");
      if (v.duration) {
        AppendInt(static_cast<int64_t>(v.u), out);
      } else {
        AppendUInt(v.u, out);
      }
      out->push_back('}');
      return;
    case Value::Kind::kPrimitiveArray:
      out->push_back('[');
      for (size_t k = 0; k < v.count; ++k) {
        if (k > 0) out->push_back(',');
        AppendArrayElement(v, k, out);
      }
      out->push_back(']');
      return;
    case Value::Kind::kArray:
      out->push_back('[');
      for (size_t k = 0; k < v.items.size(); ++k) {
        if (k > 0) out->push_back(',');
        AppendJson(v.items[k], format, out);
      }
      out->push_back(']');
      return;
    case Value::Kind::kMessage:
      out->push_back('{');
      for (size_t k = 0; v.def != nullptr && k < v.items.size(); ++k) {
        if (k > 0) out->push_back(',');
        AppendString(v.def->fields[k].name, out);
        out->push_back(':');
        AppendJson(v.items[k], format, out);
      }
      out->push_back('}');
      return;
  }
}

}  // namespace heed::recording
