// ParseSchema: ROS 1 message_definition and ROS 2 ros2msg text -> MessageSchema.
#include <algorithm>
#include <charconv>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "heed/recording/message.h"
#include "message_internal.h"

namespace heed::recording {

const char* FieldTypeName(FieldType t) {
  switch (t) {
    case FieldType::kBool:
      return "bool";
    case FieldType::kInt8:
      return "int8";
    case FieldType::kUInt8:
      return "uint8";
    case FieldType::kInt16:
      return "int16";
    case FieldType::kUInt16:
      return "uint16";
    case FieldType::kInt32:
      return "int32";
    case FieldType::kUInt32:
      return "uint32";
    case FieldType::kInt64:
      return "int64";
    case FieldType::kUInt64:
      return "uint64";
    case FieldType::kFloat32:
      return "float32";
    case FieldType::kFloat64:
      return "float64";
    case FieldType::kString:
      return "string";
    case FieldType::kWString:
      return "wstring";
    case FieldType::kTime:
      return "time";
    case FieldType::kDuration:
      return "duration";
    case FieldType::kMessage:
      return "message";
  }
  return "?";
}

int FieldTypeSize(FieldType t) {
  switch (t) {
    case FieldType::kBool:
    case FieldType::kInt8:
    case FieldType::kUInt8:
      return 1;
    case FieldType::kInt16:
    case FieldType::kUInt16:
      return 2;
    case FieldType::kInt32:
    case FieldType::kUInt32:
    case FieldType::kFloat32:
      return 4;
    case FieldType::kInt64:
    case FieldType::kUInt64:
    case FieldType::kFloat64:
    case FieldType::kTime:
    case FieldType::kDuration:
      return 8;
    default:
      return 0;
  }
}

namespace internal {

std::string NormalizeTypeName(std::string_view name) {
  const size_t first = name.find('/');
  const size_t last = name.rfind('/');
  if (first == std::string_view::npos || first == last) return std::string(name);
  return std::string(name.substr(0, first)) + std::string(name.substr(last));
}

bool IsRos2TimeMessage(const MessageDef& def) {
  if (def.fields.size() != 2) return false;
  const std::string n = NormalizeTypeName(def.name);
  if (n != "builtin_interfaces/Time" && n != "builtin_interfaces/Duration") return false;
  const FieldDef& a = def.fields[0];
  const FieldDef& b = def.fields[1];
  return a.name == "sec" && a.type == FieldType::kInt32 && a.array == ArrayKind::kScalar &&
         b.name == "nanosec" && b.type == FieldType::kUInt32 && b.array == ArrayKind::kScalar;
}

namespace {
constexpr uint64_t kHuge = uint64_t{1} << 62;
uint64_t SatMul(uint64_t a, uint64_t b) {
  if (a != 0 && b > kHuge / a) return kHuge;
  return a * b;
}
}  // namespace

namespace {
uint64_t FieldMin(const FieldDef& f, const std::vector<uint64_t>& type_min) {
  if (f.array == ArrayKind::kDynamic || f.array == ArrayKind::kBounded) return 4;
  uint64_t one = 0;
  if (f.type == FieldType::kString || f.type == FieldType::kWString) {
    one = 4;
  } else if (f.type == FieldType::kMessage) {
    one = type_min[static_cast<size_t>(f.message)];
  } else {
    one = static_cast<uint64_t>(FieldTypeSize(f.type));
  }
  return f.array == ArrayKind::kFixed ? SatMul(one, f.array_size) : one;
}
}  // namespace

// Each type once, children before parents (iteratively: a type shared by many fields, level
// after level, would otherwise be visited 2^depth times).
std::vector<uint64_t> MinWireSizes(const MessageSchema& schema) {
  const size_t n = schema.types.size();
  std::vector<uint64_t> min(n, 0);
  std::vector<uint8_t> state(n, 0);  // 0 new, 1 open, 2 done
  std::vector<std::pair<size_t, size_t>> stack;
  for (size_t root = 0; root < n; ++root) {
    if (state[root] != 0) continue;
    stack.push_back({root, 0});
    state[root] = 1;
    while (!stack.empty()) {
      auto& [t, next] = stack.back();
      const MessageDef& def = schema.types[t];
      if (next < def.fields.size()) {
        const FieldDef& f = def.fields[next++];
        if (f.type != FieldType::kMessage || f.message < 0) continue;
        const size_t m = static_cast<size_t>(f.message);
        if (m < n && state[m] == 0) {
          state[m] = 1;
          stack.push_back({m, 0});
        }
        continue;
      }
      // An empty ROS 2 message carries one dummy byte (structure_needs_at_least_one_member).
      uint64_t total = def.fields.empty() && schema.format == WireFormat::kCdr ? 1 : 0;
      for (const FieldDef& f : def.fields) total = std::min(kHuge, total + FieldMin(f, min));
      min[t] = total;  // a cycle (rejected by ParseSchema) reads an open type as 0
      state[t] = 2;
      stack.pop_back();
    }
  }
  return min;
}

uint64_t MinWireSize(const MessageSchema& schema, const FieldDef& f) {
  if (f.type != FieldType::kMessage || f.array == ArrayKind::kDynamic ||
      f.array == ArrayKind::kBounded) {
    return FieldMin(f, {});
  }
  return FieldMin(f, MinWireSizes(schema));
}

uint64_t MinWireSize(const MessageSchema& schema, int32_t type_index) {
  return MinWireSizes(schema)[static_cast<size_t>(type_index)];
}

}  // namespace internal

namespace {

using internal::NormalizeTypeName;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

bool IsIdentChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

std::string_view PackageOf(std::string_view normalized) {
  const size_t slash = normalized.find('/');
  return slash == std::string_view::npos ? std::string_view() : normalized.substr(0, slash);
}

std::optional<uint32_t> ParseCount(std::string_view s) {
  uint32_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

std::optional<FieldType> PrimitiveType(std::string_view t, WireFormat format) {
  const bool ros1 = format == WireFormat::kRos1;
  if (t == "bool") return FieldType::kBool;
  if (t == "int8") return FieldType::kInt8;
  if (t == "uint8") return FieldType::kUInt8;
  if (t == "int16") return FieldType::kInt16;
  if (t == "uint16") return FieldType::kUInt16;
  if (t == "int32") return FieldType::kInt32;
  if (t == "uint32") return FieldType::kUInt32;
  if (t == "int64") return FieldType::kInt64;
  if (t == "uint64") return FieldType::kUInt64;
  if (t == "float32") return FieldType::kFloat32;
  if (t == "float64") return FieldType::kFloat64;
  if (t == "string") return FieldType::kString;
  // Deprecated aliases: ROS 1 char = uint8, byte = int8; ROS 2 both are unsigned (octet).
  if (t == "char") return FieldType::kUInt8;
  if (t == "byte") return ros1 ? FieldType::kInt8 : FieldType::kUInt8;
  if (!ros1 && t == "octet") return FieldType::kUInt8;
  if (!ros1 && t == "wstring") return FieldType::kWString;
  if (ros1 && t == "time") return FieldType::kTime;
  if (ros1 && t == "duration") return FieldType::kDuration;
  return std::nullopt;
}

struct Line {
  int number = 0;
  std::string_view text;
};

struct Section {
  std::string name;  // normalized
  std::string given_name;
  int line = 0;
  std::vector<Line> lines;
  bool synthesized = false;  // a builtin the text left out: found by full name only
};

// A field line before its type is resolved.
struct PendingField {
  FieldDef def;
  std::string type_name;  // for kMessage
};

class Parser {
 public:
  Parser(const std::string& type, std::string_view text, WireFormat format)
      : root_type_(type), format_(format) {
    Split(text);
  }

  Result<MessageSchema> Run() {
    MessageSchema schema;
    schema.format = format_;
    if (!service_error_.empty()) return InvalidInput(service_error_);
    std::map<std::string, int32_t> index;  // normalized name -> schema.types index
    std::vector<size_t> section_of;        // schema.types index -> sections_ index
    std::deque<int32_t> queue;
    auto add_type = [&](size_t section) {
      const int32_t id = static_cast<int32_t>(schema.types.size());
      schema.types.emplace_back();
      schema.types.back().name = sections_[section].given_name;
      section_of.push_back(section);
      index[sections_[section].name] = id;
      queue.push_back(id);
      return id;
    };
    add_type(0);
    while (!queue.empty()) {
      const int32_t id = queue.front();
      queue.pop_front();
      const Section& sec = sections_[section_of[static_cast<size_t>(id)]];
      for (const Line& line : sec.lines) {
        std::optional<PendingField> field;
        std::optional<ConstantDef> constant;
        HEED_RETURN_IF_ERROR(ParseLine(line, &field, &constant));
        MessageDef& def = schema.types[static_cast<size_t>(id)];
        if (constant) {
          def.constants.push_back(std::move(*constant));
          continue;
        }
        if (!field) continue;
        if (field->def.type == FieldType::kMessage) {
          const std::optional<size_t> target = Resolve(field->type_name, sec.name);
          if (!target) {
            return Error(line.number, "unknown type '" + field->type_name +
                                          "' (no 'MSG: " + field->type_name + "' section)");
          }
          const auto it = index.find(sections_[*target].name);
          field->def.message = it != index.end() ? it->second : add_type(*target);
        }
        schema.types[static_cast<size_t>(id)].fields.push_back(std::move(field->def));
      }
    }
    HEED_RETURN_IF_ERROR(CheckCycles(schema));
    for (MessageDef& def : schema.types) {
      if (!def.fields.empty()) {
        const FieldDef& f = def.fields[0];
        def.has_header = f.name == "header" && f.type == FieldType::kMessage &&
                         f.array == ArrayKind::kScalar &&
                         NormalizeTypeName(schema.types[static_cast<size_t>(f.message)].name) ==
                             "std_msgs/Header";
      }
    }
    return schema;
  }

 private:
  // Records section `i` under its full and short names; false when the full name is taken.
  // (Hash look-ups: a definition of 10^5 sections must not cost 10^10 string comparisons.)
  bool Index(const std::string& name, size_t i) {
    if (!by_name_.emplace(name, i).second) return false;
    const size_t slash = name.rfind('/');
    const std::string shortname = slash == std::string::npos ? name : name.substr(slash + 1);
    ++by_short_.emplace(shortname, std::pair<size_t, int>{i, 0}).first->second.second;
    return true;
  }

  void Split(std::string_view text) {
    sections_.push_back({NormalizeTypeName(root_type_), root_type_, 1, {}});
    Index(sections_[0].name, 0);
    int number = 0;
    while (!text.empty() || number == 0) {
      ++number;
      const size_t nl = text.find('\n');
      std::string_view raw = text.substr(0, nl);
      text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
      const std::string_view t = Trim(raw);
      if (t.size() >= 3 && t.find_first_not_of('=') == std::string_view::npos) continue;
      if (t.substr(0, 4) == "MSG:") {
        const std::string given(Trim(t.substr(4)));
        Section s{NormalizeTypeName(given), given, number, {}};
        // rosbag2 repeats a section once per use; the copies are identical, the first wins.
        const bool seen = !Index(s.name, sections_.size());
        sections_.push_back(std::move(s));
        if (seen) sections_.back().name = "\x01dup";
        continue;
      }
      if (t == "---" && service_error_.empty()) {
        service_error_ = "definition of '" + root_type_ + "', line " + std::to_string(number) +
                         ": '---' separates a service or action definition, not a message";
      }
      sections_.back().lines.push_back({number, raw});
    }
    // ROS 2 writers sometimes leave out the builtin time types: they have a fixed layout.
    if (format_ == WireFormat::kCdr) {
      for (const char* builtin : {"builtin_interfaces/Time", "builtin_interfaces/Duration"}) {
        if (by_name_.count(builtin) == 0) {  // found by full name only: not in by_short_
          by_name_.emplace(builtin, sections_.size());
          sections_.push_back(
              {builtin, builtin, 0, {{0, "int32 sec"}, {0, "uint32 nanosec"}}, true});
        }
      }
    }
  }

  Status Error(int line, const std::string& what) const {
    return InvalidInput("definition of '" + root_type_ + "', line " + std::to_string(line) + ": " +
                        what);
  }

  // Finds the section for a type referenced from the section named `from`.
  std::optional<size_t> Resolve(const std::string& type_name, const std::string& from) const {
    const std::string norm = NormalizeTypeName(type_name);
    auto find = [&](const std::string& n) -> std::optional<size_t> {
      const auto it = by_name_.find(n);
      if (it == by_name_.end()) return std::nullopt;
      return it->second;
    };
    if (norm.find('/') != std::string::npos) {
      if (auto s = find(norm)) return s;
    } else {
      if (format_ == WireFormat::kRos1 && norm == "Header") {
        if (auto s = find("std_msgs/Header")) return s;
      }
      const std::string_view pkg = PackageOf(from);
      if (!pkg.empty()) {
        if (auto s = find(std::string(pkg) + "/" + norm)) return s;
      }
      // A short name that only one section has (definitions written without packages).
      const auto it = by_short_.find(norm);
      if (it != by_short_.end() && it->second.second == 1) return it->second.first;
    }
    return std::nullopt;
  }

  Status ParseLine(const Line& line, std::optional<PendingField>* field,
                   std::optional<ConstantDef>* constant) const {
    std::string_view t = Trim(line.text);
    if (t.empty() || t.front() == '#') return Status::Ok();
    size_t end = 0;
    while (end < t.size() && t[end] != ' ' && t[end] != '\t') ++end;
    const std::string_view type_token = t.substr(0, end);
    std::string_view rest = Trim(t.substr(end));
    size_t name_end = 0;
    while (name_end < rest.size() && IsIdentChar(rest[name_end])) ++name_end;
    const std::string_view name = rest.substr(0, name_end);
    if (name.empty()) {
      return Error(line.number, "expected a field name after '" + std::string(type_token) + "'");
    }
    if (!(name[0] >= 'a' && name[0] <= 'z') && !(name[0] >= 'A' && name[0] <= 'Z')) {
      return Error(line.number, "bad field name '" + std::string(name) + "'");
    }
    std::string_view after = Trim(rest.substr(name_end));

    // The type: base, optional string bound, optional array suffix.
    std::string_view base = type_token;
    ArrayKind array = ArrayKind::kScalar;
    uint32_t array_size = 0;
    const size_t bracket = base.find('[');
    if (bracket != std::string_view::npos) {
      if (base.back() != ']')
        return Error(line.number, "bad array type '" + std::string(base) + "'");
      const std::string_view inner = base.substr(bracket + 1, base.size() - bracket - 2);
      base = base.substr(0, bracket);
      if (inner.empty()) {
        array = ArrayKind::kDynamic;
      } else {
        const bool bounded = inner.substr(0, 2) == "<=";
        const auto n = ParseCount(bounded ? inner.substr(2) : inner);
        if (!n || (bounded && format_ == WireFormat::kRos1)) {
          return Error(line.number, "bad array size in '" + std::string(type_token) + "'");
        }
        array = bounded ? ArrayKind::kBounded : ArrayKind::kFixed;
        array_size = *n;
      }
    }
    uint32_t string_bound = 0;
    const size_t le = base.find("<=");
    if (le != std::string_view::npos) {
      const auto n = ParseCount(base.substr(le + 2));
      base = base.substr(0, le);
      if (!n || *n == 0 || (base != "string" && base != "wstring") ||
          format_ == WireFormat::kRos1) {
        return Error(line.number, "bad string bound in '" + std::string(type_token) + "'");
      }
      string_bound = *n;
    }
    if (base.empty()) return Error(line.number, "missing type");
    const std::optional<FieldType> prim = PrimitiveType(base, format_);

    if (!after.empty() && after.front() == '=') {  // a constant
      if (!prim || array != ArrayKind::kScalar || *prim == FieldType::kTime ||
          *prim == FieldType::kDuration) {
        return Error(line.number,
                     "constant '" + std::string(name) + "' must be of a primitive type");
      }
      std::string_view value = Trim(after.substr(1));
      if (*prim == FieldType::kString || *prim == FieldType::kWString) {
        // ROS 1: the rest of the line, '#' included. ROS 2 may quote it.
        if (format_ == WireFormat::kCdr && !value.empty() &&
            (value.front() == '"' || value.front() == '\'')) {
          const size_t close = value.find(value.front(), 1);
          if (close == std::string_view::npos) {
            return Error(line.number, "unterminated string constant '" + std::string(name) + "'");
          }
          value = value.substr(1, close - 1);
        } else if (format_ == WireFormat::kCdr) {
          value = Trim(value.substr(0, value.find('#')));
        }
      } else {
        value = Trim(value.substr(0, value.find('#')));
        if (value.empty()) {
          return Error(line.number, "constant '" + std::string(name) + "' has no value");
        }
      }
      *constant = ConstantDef{std::string(name), *prim, std::string(value)};
      return Status::Ok();
    }
    if (!after.empty() && after.front() != '#' && format_ == WireFormat::kRos1) {
      return Error(line.number, "unexpected '" + std::string(after) + "' after field '" +
                                    std::string(name) + "'");
    }
    // ROS 2: anything else after the name is a default value, which does not affect decoding.
    PendingField f;
    f.def.name = std::string(name);
    f.def.array = array;
    f.def.array_size = array_size;
    f.def.string_bound = string_bound;
    f.def.line = line.number;
    if (prim) {
      f.def.type = *prim;
    } else {
      f.def.type = FieldType::kMessage;
      f.type_name = std::string(base);
    }
    *field = std::move(f);
    return Status::Ok();
  }

  // A type that contains itself has no finite encoding ROS could have generated.
  Status CheckCycles(const MessageSchema& schema) const {
    const size_t n = schema.types.size();
    std::vector<int> state(n, 0);                  // 0 new, 1 on the stack, 2 done
    std::vector<std::pair<size_t, size_t>> stack;  // (type, next field)
    stack.push_back({0, 0});
    state[0] = 1;
    while (!stack.empty()) {
      auto& [t, next] = stack.back();
      const MessageDef& def = schema.types[t];
      if (next == def.fields.size()) {
        state[t] = 2;
        stack.pop_back();
        continue;
      }
      const FieldDef& f = def.fields[next++];
      if (f.type != FieldType::kMessage) continue;
      const size_t m = static_cast<size_t>(f.message);
      if (state[m] == 1) {
        return Error(f.line, "type '" + schema.types[m].name + "' contains itself");
      }
      if (state[m] == 0) {
        // The decoders recurse once per level: a hostile definition must not exhaust the stack.
        if (stack.size() >= kMaxNesting) {
          return Error(f.line, "types nested more than " + std::to_string(kMaxNesting) + " deep");
        }
        state[m] = 1;
        stack.push_back({m, 0});
      }
    }
    return Status::Ok();
  }

  static constexpr size_t kMaxNesting = 100;

  std::string root_type_;
  WireFormat format_;
  std::vector<Section> sections_;
  std::unordered_map<std::string, size_t> by_name_;  // normalized name -> first section
  // short name -> (a section, how many distinct full names have it); builtins left out
  std::unordered_map<std::string, std::pair<size_t, int>> by_short_;
  std::string service_error_;
};

}  // namespace

Result<MessageSchema> ParseSchema(const std::string& type, std::string_view definition,
                                  WireFormat format) {
  if (type.empty()) return InvalidInput("message definition without a type name");
  return Parser(type, definition, format).Run();
}

}  // namespace heed::recording
