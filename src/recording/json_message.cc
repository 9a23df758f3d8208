// MCAP json messages (schemaless or jsonschema) rewritten as ROS 2 CDR (transcode.h, mcap.h).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "src/recording/transcode.h"

namespace heed::recording::internal {

namespace {
constexpr int kMaxDepth = 64;                       // nesting of objects and arrays
constexpr size_t kMinOutputCap = 64ull << 20;  // a rewritten message may take max(this, 2 × in)
constexpr size_t kMaxFields = 100000;               // of one synthesized definition
}  // namespace

std::string SynFieldName(std::string_view key, std::vector<std::string>* taken) {
  std::string n;
  for (const char c : key) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    n.push_back(ok ? c : '_');
  }
  if (n.empty() || !((n[0] >= 'a' && n[0] <= 'z') || (n[0] >= 'A' && n[0] <= 'Z'))) {
    n = "f" + n;
  }
  std::string u = n;
  for (int k = 2; std::find(taken->begin(), taken->end(), u) != taken->end(); ++k) {
    u = fmt::format("{}_{}", n, k);
  }
  taken->push_back(u);
  return u;
}

std::string SynDefinition(const std::vector<SynType>& types) {
  auto field_type = [&](const SynField& f) -> std::string {
    switch (f.kind) {
      case SynField::kBool: return "bool";
      case SynField::kInt32: return "int32";
      case SynField::kUInt32: return "uint32";
      case SynField::kInt64: return "int64";
      case SynField::kUInt64: return "uint64";
      case SynField::kFloat32: return "float32";
      case SynField::kFloat64: return "float64";
      case SynField::kString: return "string";
      case SynField::kBytes: return "uint8[]";
      case SynField::kMessage: return types[static_cast<size_t>(f.message)].name;
    }
    return "float64";
  };
  std::string out;
  for (size_t i = 0; i < types.size(); ++i) {
    if (i > 0) {
      out += "================================================================================\n";
      out += "MSG: " + types[i].name + "\n";
    }
    for (const SynField& f : types[i].fields) {
      out += field_type(f) + (f.repeated ? "[] " : " ") + f.name + "\n";
    }
  }
  return out;
}

namespace {

using Json = nlohmann::json;
using OJson = nlohmann::ordered_json;

// The shape of a JSON value, from a JSON Schema or inferred from messages. A property is its
// own struct, not std::pair<std::string, JNode>: a pair needs JNode complete where JNode is
// declared (clang with libstdc++ refuses it), a vector of an incomplete type does not.
struct JProp;
struct JNode {
  enum Kind : uint8_t { kUnknown, kBool, kInt, kNumber, kString, kBytes, kObject, kArray };
  Kind kind = kUnknown;
  std::vector<JProp> props;             // kObject, in order
  std::vector<JNode> items;             // kArray: one element
  std::map<std::string, size_t> index;  // Infer: key -> props index
};
struct JProp {
  std::string first;
  JNode second;
};

Status FromSchema(const OJson& s, int depth, JNode* out) {
  if (depth > kMaxDepth) return InvalidInput("JSON Schema nested deeper than 64 levels");
  if (!s.is_object()) return Status::Ok();  // true / false schemas: unknown
  std::string type;
  if (auto t = s.find("type"); t != s.end()) {
    if (t->is_string()) {
      type = t->get<std::string>();
    } else if (t->is_array()) {
      for (const auto& x : *t) {
        if (x.is_string() && x.get<std::string>() != "null") {
          type = x.get<std::string>();
          break;
        }
      }
    }
  } else if (s.contains("properties")) {
    type = "object";
  }
  if (type == "boolean") {
    out->kind = JNode::kBool;
  } else if (type == "integer") {
    out->kind = JNode::kInt;
  } else if (type == "number") {
    out->kind = JNode::kNumber;
  } else if (type == "string") {
    const auto e = s.find("contentEncoding");
    out->kind = e != s.end() && e->is_string() && e->get<std::string>() == "base64"
                    ? JNode::kBytes
                    : JNode::kString;
  } else if (type == "object") {
    out->kind = JNode::kObject;
    if (auto p = s.find("properties"); p != s.end() && p->is_object()) {
      for (auto it = p->begin(); it != p->end(); ++it) {
        JNode child;
        HEED_RETURN_IF_ERROR(FromSchema(it.value(), depth + 1, &child));
        out->props.push_back(JProp{it.key(), std::move(child)});
      }
    }
  } else if (type == "array") {
    out->kind = JNode::kArray;
    out->items.resize(1);
    if (auto i = s.find("items"); i != s.end()) {
      HEED_RETURN_IF_ERROR(FromSchema(*i, depth + 1, &out->items[0]));
    }
  }
  return Status::Ok();
}

// Merges the shape of `v` into `n` (the first kind seen wins; numbers stay numbers).
void Infer(const OJson& v, int depth, JNode* n) {
  if (depth > kMaxDepth) return;
  if (v.is_boolean()) {
    if (n->kind == JNode::kUnknown) n->kind = JNode::kBool;
  } else if (v.is_number()) {
    if (n->kind == JNode::kUnknown) n->kind = JNode::kNumber;
  } else if (v.is_string()) {
    if (n->kind == JNode::kUnknown) n->kind = JNode::kString;
  } else if (v.is_object()) {
    if (n->kind == JNode::kUnknown) n->kind = JNode::kObject;
    if (n->kind != JNode::kObject) return;
    for (auto it = v.begin(); it != v.end(); ++it) {
      auto [at, fresh] = n->index.emplace(it.key(), n->props.size());
      if (fresh) {
        if (n->props.size() >= 10000) {
          n->index.erase(at);
          continue;
        }
        n->props.push_back(JProp{it.key(), JNode{}});
      }
      Infer(it.value(), depth + 1, &n->props[at->second].second);
    }
  } else if (v.is_array()) {
    if (n->kind == JNode::kUnknown) {
      n->kind = JNode::kArray;
      n->items.resize(1);
    }
    if (n->kind != JNode::kArray) return;
    for (const auto& x : v) Infer(x, depth + 1, &n->items[0]);
  }
}

bool IsTime(const JNode& n) {
  return n.kind == JNode::kObject && n.props.size() == 2 && n.props[0].first == "sec" &&
         n.props[1].first == "nanosec" &&
         (n.props[0].second.kind == JNode::kInt || n.props[0].second.kind == JNode::kNumber) &&
         (n.props[1].second.kind == JNode::kInt || n.props[1].second.kind == JNode::kNumber);
}
bool IsHeader(const JNode& n) {
  return n.kind == JNode::kObject && n.props.size() == 2 && n.props[0].first == "stamp" &&
         IsTime(n.props[0].second) && n.props[1].first == "frame_id" &&
         n.props[1].second.kind == JNode::kString;
}

std::string Ident(std::string_view s) {
  std::string n;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    n.push_back(ok ? c : '_');
  }
  if (n.empty() || !((n[0] >= 'a' && n[0] <= 'z') || (n[0] >= 'A' && n[0] <= 'Z'))) n = "x" + n;
  return n;
}

class Builder {
 public:
  explicit Builder(std::vector<SynType>* types) : types_(types) {}

  // The type of object `n` named `name`; returns its index.
  Result<int32_t> Object(const JNode& n, const std::string& name, const std::string& pkg,
                         int depth) {
    if (depth > kMaxDepth) return InvalidInput("JSON objects nested deeper than 64 levels");
    std::string type_name = name;
    if (depth > 0 && IsTime(n)) type_name = "builtin_interfaces/Time";
    if (depth > 0 && IsHeader(n)) type_name = "std_msgs/Header";
    if (auto it = named_.find(type_name); it != named_.end()) return it->second;
    const int32_t index = static_cast<int32_t>(types_->size());
    types_->push_back(SynType{type_name, {}});
    named_[type_name] = index;
    std::vector<SynField> fields;
    std::vector<std::string> taken;
    for (const auto& [key, child] : n.props) {
      SynField f;
      f.key = key;
      const JNode* c = &child;
      if (c->kind == JNode::kArray) {
        f.repeated = true;
        c = &c->items[0];
        if (c->kind == JNode::kArray) continue;  // arrays of arrays: left out
      }
      if (c->kind == JNode::kUnknown) {
        if (!f.repeated) continue;  // a field only ever null: left out
        f.kind = SynField::kFloat64;
      }
      f.name = SynFieldName(key, &taken);
      switch (c->kind) {
        case JNode::kBool: f.kind = SynField::kBool; break;
        case JNode::kInt: f.kind = SynField::kInt64; break;
        case JNode::kNumber: f.kind = SynField::kFloat64; break;
        case JNode::kString: f.kind = SynField::kString; break;
        case JNode::kBytes:
          if (f.repeated) {
            taken.pop_back();
            continue;  // arrays of byte strings: left out
          }
          f.kind = SynField::kBytes;
          break;
        case JNode::kObject: {
          f.kind = SynField::kMessage;
          auto sub = Object(*c, name + "_" + f.name, pkg, depth + 1);
          if (!sub) return sub.status();
          f.message = *sub;
          break;
        }
        default: break;
      }
      if (++fields_ > kMaxFields) return InvalidInput("JSON Schema has over 100000 fields");
      fields.push_back(std::move(f));
    }
    if (type_name == "builtin_interfaces/Time") {
      fields[0].kind = SynField::kInt32;
      fields[1].kind = SynField::kUInt32;
    }
    (*types_)[static_cast<size_t>(index)].fields = std::move(fields);
    return index;
  }

 private:
  std::vector<SynType>* types_;
  std::map<std::string, int32_t> named_;
  size_t fields_ = 0;
};

// "geometry_msgs/msg/PoseStamped" stays; "foxglove.PoseInFrame" -> "foxglove/PoseInFrame".
std::string RootName(const std::string& schema_name, const std::string& topic) {
  std::string pkg, name;
  if (schema_name.empty()) {
    std::string_view t = topic;
    while (!t.empty() && t.front() == '/') t.remove_prefix(1);
    pkg = "json";
    name = Ident(t.empty() ? "Message" : t);
  } else if (const size_t slash = schema_name.rfind('/'); slash != std::string::npos) {
    pkg = Ident(schema_name.substr(0, schema_name.find('/')));
    name = Ident(schema_name.substr(slash + 1));
    if (schema_name.find('/') != slash) {
      return pkg + "/msg/" + name;
    }
  } else if (const size_t dot = schema_name.rfind('.'); dot != std::string::npos) {
    pkg = Ident(schema_name.substr(0, dot));
    name = Ident(schema_name.substr(dot + 1));
  } else {
    pkg = "json";
    name = Ident(schema_name);
  }
  return pkg + "/" + name;
}

// True when brackets nest deeper than kMaxDepth (strings skipped). Checked before parsing: the
// parser's callback cannot be used for this (its discard handling is quadratic in array size).
bool TooDeep(std::span<const uint8_t> in) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < in.size(); ++i) {
    const uint8_t c = in[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) return true;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return false;
}

// Parses one message, refusing nesting deeper than kMaxDepth.
template <typename J = Json>
Result<J> ParseMessage(std::span<const uint8_t> in) {
  if (TooDeep(in)) return InvalidInput("JSON nested deeper than 64 levels");
  J j = J::parse(reinterpret_cast<const char*>(in.data()),
                 reinterpret_cast<const char*>(in.data() + in.size()), nullptr,
                 /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidInput("not valid JSON");
  return j;
}

bool DecodeBase64(std::string_view s, std::vector<uint8_t>* out) {
  out->clear();
  uint32_t acc = 0;
  int bits = 0;
  for (const char c : s) {
    int v;
    if (c >= 'A' && c <= 'Z') v = c - 'A';
    else if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
    else if (c >= '0' && c <= '9') v = c - '0' + 52;
    else if (c == '+' || c == '-') v = 62;
    else if (c == '/' || c == '_') v = 63;
    else if (c == '=' || c == '\n' || c == '\r') continue;
    else return false;
    acc = (acc << 6) | static_cast<uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out->push_back(static_cast<uint8_t>(acc >> bits));
    }
  }
  return true;
}

class JsonTranscoder : public MessageTranscoder {
 public:
  JsonTranscoder(std::vector<SynType> types, std::string type) : types_(std::move(types)) {
    type_ = std::move(type);
    definition_ = SynDefinition(types_);
  }

  Status Transcode(std::span<const uint8_t> in, std::vector<uint8_t>* out) override {
    auto j = ParseMessage(in);
    if (!j) return j.status();
    if (!j->is_object()) return InvalidInput("JSON message is not an object");
    CdrWriter w(out);
    cap_ = std::max<size_t>(kMinOutputCap, 2 * in.size());
    return Write(*j, 0, &w);
  }

 private:
  Status Write(const Json& v, int32_t type, CdrWriter* w) {
    if (w->size() > cap_) {
      return InvalidInput(fmt::format("the message rewritten as CDR passes {} bytes, 64 MiB or "
                                      "twice its size (defaults of missing fields)", cap_));
    }
    const SynType& t = types_[static_cast<size_t>(type)];
    for (const SynField& f : t.fields) {
      const Json* x = nullptr;
      if (v.is_object()) {
        const auto it = v.find(f.key);
        if (it != v.end()) x = &*it;
      }
      if (f.repeated) {
        if (x == nullptr || !x->is_array()) {
          w->Put<uint32_t>(0);
          continue;
        }
        w->Put<uint32_t>(static_cast<uint32_t>(x->size()));
        for (const Json& e : *x) HEED_RETURN_IF_ERROR(One(f, &e, w));
      } else {
        HEED_RETURN_IF_ERROR(One(f, x, w));
      }
    }
    return Status::Ok();
  }

  template <typename T>
  static T Int(const Json* x) {
    if (x == nullptr) return 0;
    if (x->is_number_unsigned()) {
      const uint64_t u = x->get<uint64_t>();
      return u > static_cast<uint64_t>(std::numeric_limits<T>::max()) ? std::numeric_limits<T>::max()
                                                                      : static_cast<T>(u);
    }
    if (x->is_number_integer()) {
      const int64_t i = x->get<int64_t>();
      if (i < 0 && !std::numeric_limits<T>::is_signed) return 0;
      if (std::numeric_limits<T>::is_signed && i < static_cast<int64_t>(std::numeric_limits<T>::min())) {
        return std::numeric_limits<T>::min();
      }
      if (i > 0 && static_cast<uint64_t>(i) > static_cast<uint64_t>(std::numeric_limits<T>::max())) {
        return std::numeric_limits<T>::max();
      }
      return static_cast<T>(i);
    }
    if (x->is_number_float()) {
      const double d = x->get<double>();
      if (!std::isfinite(d)) return 0;
      const double lo = static_cast<double>(std::numeric_limits<T>::min());
      const double hi = static_cast<double>(std::numeric_limits<T>::max());
      if (d <= lo) return std::numeric_limits<T>::min();
      if (d >= hi) return std::numeric_limits<T>::max();
      return static_cast<T>(d);
    }
    if (x->is_boolean()) return x->get<bool>() ? 1 : 0;
    return 0;
  }

  Status One(const SynField& f, const Json* x, CdrWriter* w) {
    switch (f.kind) {
      case SynField::kBool:
        w->Put<uint8_t>(x != nullptr && (x->is_boolean() ? x->get<bool>()
                                         : x->is_number() ? x->get<double>() != 0
                                                          : false));
        return Status::Ok();
      case SynField::kInt32: w->Put<int32_t>(Int<int32_t>(x)); return Status::Ok();
      case SynField::kUInt32: w->Put<uint32_t>(Int<uint32_t>(x)); return Status::Ok();
      case SynField::kInt64: w->Put<int64_t>(Int<int64_t>(x)); return Status::Ok();
      case SynField::kUInt64: w->Put<uint64_t>(Int<uint64_t>(x)); return Status::Ok();
      case SynField::kFloat32:
      case SynField::kFloat64: {
        double d = std::numeric_limits<double>::quiet_NaN();
        if (x != nullptr && x->is_number()) d = x->get<double>();
        if (x != nullptr && x->is_boolean()) d = x->get<bool>() ? 1.0 : 0.0;
        if (f.kind == SynField::kFloat32) {
          w->Put<float>(static_cast<float>(d));
        } else {
          w->Put<double>(d);
        }
        return Status::Ok();
      }
      case SynField::kString:
        if (x != nullptr && x->is_string()) {
          w->String(x->get_ref<const std::string&>());
        } else if (x != nullptr && (x->is_number() || x->is_boolean())) {
          w->String(x->dump());
        } else {
          w->String("");
        }
        return Status::Ok();
      case SynField::kBytes:
        bytes_.clear();
        if (x != nullptr && x->is_string()) {
          if (!DecodeBase64(x->get_ref<const std::string&>(), &bytes_)) {
            return InvalidInput(fmt::format("field '{}': not base64", f.key));
          }
        } else if (x != nullptr && x->is_array()) {
          for (const Json& b : *x) bytes_.push_back(Int<uint8_t>(&b));
        }
        w->Bytes(bytes_);
        return Status::Ok();
      case SynField::kMessage: {
        static const Json kNull;
        return Write(x != nullptr ? *x : kNull, f.message, w);
      }
    }
    return Status::Ok();
  }

  std::vector<SynType> types_;
  std::vector<uint8_t> bytes_;
  size_t cap_ = kMinOutputCap;
};

}  // namespace

Result<std::unique_ptr<MessageTranscoder>> MakeJsonTranscoder(
    const std::string& topic, const std::string& schema_name, const std::string& schema_encoding,
    std::string_view schema_data, const std::vector<std::span<const uint8_t>>& samples) {
  JNode root;
  if (schema_encoding == "jsonschema") {
    if (TooDeep({reinterpret_cast<const uint8_t*>(schema_data.data()), schema_data.size()})) {
      return InvalidInput("JSON Schema nested deeper than 64 levels");
    }
    const OJson s = OJson::parse(schema_data, nullptr, /*allow_exceptions=*/false);
    if (s.is_discarded()) return InvalidInput("the JSON Schema is not valid JSON");
    HEED_RETURN_IF_ERROR(FromSchema(s, 0, &root));
    if (root.kind != JNode::kObject) {
      return InvalidInput("the JSON Schema does not describe an object (type \"object\")");
    }
  } else {
    for (const auto& m : samples) {
      auto j = ParseMessage<OJson>(m);
      if (!j) return j.status();
      if (!j->is_object()) return InvalidInput("JSON message is not an object");
      Infer(*j, 0, &root);
    }
    root.kind = JNode::kObject;
  }
  const std::string name = RootName(schema_name, topic);
  std::vector<SynType> types;
  Builder b(&types);
  auto r = b.Object(root, name, name.substr(0, name.find('/')), 0);
  if (!r) return r.status();
  return std::unique_ptr<MessageTranscoder>(new JsonTranscoder(std::move(types), name));
}

}  // namespace heed::recording::internal
