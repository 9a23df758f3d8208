// FieldReader: a plan compiled once per (schema, paths) that reads a few fields per message by
// walking the wire bytes, without building a Value tree.
//
// The plan of a type is a list of ops. Runs of fixed-size parts (primitives, fixed arrays of
// them, nested messages without variable parts, times) are merged into one Block whose layout
// is precomputed: in ROS 1 one layout, in CDR one per (largest alignment 8 or 4) x (start
// offset mod 8), so a block costs one table look-up however many fields it spans. Variable
// parts (strings, sequences, arrays of messages) are ops of their own. The root plan stops
// after the last op that yields a requested value.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "heed/recording/message.h"
#include "message_internal.h"

namespace heed::recording {

namespace {

using internal::Load;

enum class OpKind : uint8_t { kBlock, kString, kPrimSeq, kStringSeq, kMsgSeq, kElements };

// A ROS 2 builtin_interfaces Time/Duration read as one number: int32 sec + uint32 nanosec.
// Internal only: a code outside FieldType's named values, handled before LoadAsDoubleT.
constexpr FieldType kRos2Time = static_cast<FieldType>(200);

// A value a block yields: where (from the block start, for one layout) and into which slot.
struct PlacedOutput {
  uint32_t offset;
  int32_t slot;
  FieldType type;  // bool..float64, kTime, kDuration, kRos2Time
};

struct Op {
  OpKind kind = OpKind::kBlock;
  bool wide = false;          // kString/kStringSeq: wstring (4-byte code units)
  bool fixed = false;         // array ops: fixed count (no length prefix)
  uint8_t elem_size = 0;      // kPrimSeq
  int32_t slot = -1;          // kString: output slot, -1 = skip
  uint32_t count = 0;         // array ops: the fixed count or the bound (0 = unbounded)
  uint32_t string_bound = 0;  // kString / kStringSeq
  int32_t program = -1;       // kMsgSeq / kElements: the element plan
  uint64_t elem_min = 0;      // array ops: least bytes per element (hostile counts)
  uint32_t sizes = 0;         // kBlock: index of its layouts in Impl::sizes
  uint32_t outputs = 0;       // kBlock: its outputs in Plan::placed, n_outputs per layout
  uint32_t n_outputs = 0;
  uint32_t name = 0;  // index into Impl::names (the field, for errors)
};

struct Program {
  std::vector<Op> ops;
  bool single_block = false;  // one kBlock without outputs (a fixed-size type)
  std::vector<std::pair<int32_t, int32_t>> copies;  // (from, to) slots of repeated strings
};

// One fixed-size part of a block before its layout is computed.
struct Atom {
  uint32_t align = 1;
  uint32_t size = 0;
  struct Out {
    FieldType type;
    int32_t slot;
    uint32_t offset;  // within the atom
  };
  std::vector<Out> outs;
  std::string name;  // the field, for errors
};

struct PathComponent {
  std::string name;
  int64_t index = -1;
};

struct Request {
  std::string path;  // as given, for errors
  std::vector<PathComponent> comps;
  int32_t slot = -1;
  bool elements = false;  // the array_path
};

constexpr uint64_t kMaxEmptyElements = uint64_t{1} << 20;

struct Plan {
  WireFormat format = WireFormat::kRos1;
  std::vector<Program> programs;     // [0] the root
  std::vector<uint32_t> sizes;       // per block: its layouts' sizes (1 in ROS 1, 16 in CDR)
  std::vector<PlacedOutput> placed;  // per block: layout x output
  std::vector<std::string> names;
  size_t n_paths = 0;
  size_t n_element_paths = 0;
  bool has_elements = false;
  uint32_t variants = 1;
  uint64_t max_elements = 0;  // DecodeOptions::max_elements

  struct Cursor {
    const uint8_t* data = nullptr;
    size_t size = 0;
    size_t pos = 0;
    size_t origin = 0;
    bool big = false;
    bool cdr = false;
    uint32_t max_align = 8;
    uint32_t variant_base = 0;  // 0 (XCDR1) or 8 (XCDR2)
    uint64_t budget = 0;        // elements this message may still walk (max_elements)
    // The first failure: what, and two numbers for its message (built only then).
    enum class Why : uint8_t { kNeed, kBound, kCount, kString, kStringBound, kBudget };
    const Op* failed = nullptr;
    Why why = Why::kNeed;
    uint64_t a = 0, b = 0;
  };

  static size_t Left(const Cursor& c) { return c.pos <= c.size ? c.size - c.pos : 0; }
  template <bool kCdr>
  static void Align(Cursor& c, uint32_t n) {
    if (!kCdr || n <= 1) return;
    const size_t a = n < c.max_align ? n : c.max_align;  // a power of two
    c.pos += (c.origin - c.pos) & (a - 1);
  }
  [[gnu::cold, gnu::noinline]] static bool Fail(Cursor& c, const Op& op, Cursor::Why why,
                                                uint64_t a, uint64_t b) {
    c.failed = &op;
    c.why = why;
    c.a = a;
    c.b = b;
    return false;
  }
  static std::string Describe(const Cursor& c) {
    const std::string a = std::to_string(c.a), b = std::to_string(c.b);
    switch (c.why) {
      case Cursor::Why::kNeed:
        return "needs " + a + " bytes, " + b + " left (message of " + std::to_string(c.size) +
               " bytes)";
      case Cursor::Why::kBound:
        return "sequence of " + a + " elements over its bound " + b;
      case Cursor::Why::kCount:
        return "array of " + a + " elements longer than the " + b + " bytes left";
      case Cursor::Why::kString:
        return "string of " + a + " bytes longer than the " + b + " bytes left";
      case Cursor::Why::kStringBound:
        return "string over its bound " + a;
      case Cursor::Why::kBudget:
        return "the message has more than " + a +
               " elements in arrays of strings and messages (DecodeOptions::max_elements)";
    }
    return "?";
  }
  // Takes `n` elements from the message's budget before walking them one by one.
  bool Charge(Cursor& c, const Op& op, uint64_t n) const {
    if (__builtin_expect(n <= c.budget, 1)) {
      c.budget -= n;
      return true;
    }
    return Fail(c, op, Cursor::Why::kBudget, max_elements, 0);
  }
  static bool Need(Cursor& c, const Op& op, uint64_t n) {
    if (__builtin_expect(c.pos <= c.size && n <= c.size - c.pos, 1)) return true;
    return Fail(c, op, Cursor::Why::kNeed, n, Left(c));
  }
  template <bool kCdr, bool kBig>
  static bool ReadU32(Cursor& c, const Op& op, uint32_t* v) {
    Align<kCdr>(c, 4);
    if (!Need(c, op, 4)) return false;
    *v = Load<uint32_t>(c.data + c.pos, kBig);
    c.pos += 4;
    return true;
  }
  template <bool kCdr, bool kBig>
  static bool Count(Cursor& c, const Op& op, uint64_t* n) {
    if (op.fixed) {
      *n = op.count;
    } else {
      uint32_t v = 0;
      if (!ReadU32<kCdr, kBig>(c, op, &v)) return false;
      if (op.count != 0 && v > op.count) {
        c.pos -= 4;
        return Fail(c, op, Cursor::Why::kBound, v, op.count);
      }
      *n = v;
    }
    const uint64_t left = Left(c);
    if (op.elem_min > 0 ? *n > left / op.elem_min : *n > kMaxEmptyElements) {
      return Fail(c, op, Cursor::Why::kCount, *n, left);
    }
    return true;
  }
  template <bool kCdr, bool kBig>
  [[gnu::always_inline]] static bool String(Cursor& c, const Op& op, std::string_view* out) {
    uint32_t len = 0;
    if (!ReadU32<kCdr, kBig>(c, op, &len)) return false;
    const uint64_t bytes = op.wide ? uint64_t{len} * 4 : len;
    if (bytes > Left(c)) {
      c.pos -= 4;
      return Fail(c, op, Cursor::Why::kString, len, Left(c) - 4);
    }
    const char* p = reinterpret_cast<const char*>(c.data + c.pos);
    size_t chars = static_cast<size_t>(bytes);
    if (kCdr && !op.wide && chars > 0 && p[chars - 1] == '\0') --chars;
    if (op.string_bound != 0 && (op.wide ? len : chars) > op.string_bound) {
      c.pos -= 4;
      return Fail(c, op, Cursor::Why::kStringBound, op.string_bound, 0);
    }
    *out = std::string_view(p, chars);
    c.pos += bytes;
    return true;
  }

  template <bool kCdr, bool kBig>
  bool Run(const Program& prog, Cursor& c, double* values, std::string_view* strings,
           FieldReader::Output* out) const {
    for (const Op& op : prog.ops) {
      switch (op.kind) {
        case OpKind::kBlock: {
          const uint32_t v = kCdr ? c.variant_base + ((c.pos - c.origin) & 7) : 0;
          const uint32_t size = sizes[op.sizes + v];
          if (!Need(c, op, size)) return false;
          const uint8_t* base = c.data + c.pos;
          const PlacedOutput* o = placed.data() + op.outputs + v * op.n_outputs;
          for (const PlacedOutput* end = o + op.n_outputs; o != end; ++o) {
            // float64 (poses, sizes) without the type dispatch
            const uint8_t* p = base + o->offset;
            values[o->slot] = o->type == FieldType::kFloat64 ? Load<double>(p, kBig)
                              : o->type == kRos2Time
                                  ? Load<int32_t>(p, kBig) + 1e-9 * Load<uint32_t>(p + 4, kBig)
                                  : internal::LoadAsDoubleT<kBig>(o->type, p);
          }
          c.pos += size;
          break;
        }
        case OpKind::kString: {
          if (op.slot < 0 && !op.wide && op.string_bound == 0) {  // skipped: length only
            uint32_t len = 0;
            if (!ReadU32<kCdr, kBig>(c, op, &len)) return false;
            if (__builtin_expect(len > Left(c), 0)) {
              c.pos -= 4;
              return Fail(c, op, Cursor::Why::kString, len, Left(c) - 4);
            }
            c.pos += len;
            break;
          }
          std::string_view s;
          if (!String<kCdr, kBig>(c, op, &s)) return false;
          if (op.slot >= 0) {
            strings[op.slot] = s;
            double d = std::numeric_limits<double>::quiet_NaN();
            if (!op.wide) {
              const char* b = s.data();
              const char* e = b + s.size();
              while (b < e && *b == ' ') ++b;
              if (b < e && *b == '+') ++b;
              const auto r = std::from_chars(b, e, d);
              if (r.ec != std::errc() || r.ptr != e) d = std::numeric_limits<double>::quiet_NaN();
            }
            values[op.slot] = d;
          }
          break;
        }
        case OpKind::kPrimSeq: {
          uint64_t n = 0;
          if (!Count<kCdr, kBig>(c, op, &n)) return false;
          if (n > 0) Align<kCdr>(c, op.elem_size);
          if (!Need(c, op, n * op.elem_size)) return false;
          c.pos += n * op.elem_size;
          break;
        }
        case OpKind::kStringSeq: {
          uint64_t n = 0;
          if (!Count<kCdr, kBig>(c, op, &n) || !Charge(c, op, n)) return false;
          std::string_view s;
          for (uint64_t k = 0; k < n; ++k) {
            if (!String<kCdr, kBig>(c, op, &s)) return false;
          }
          break;
        }
        case OpKind::kMsgSeq: {
          uint64_t n = 0;
          if (!Count<kCdr, kBig>(c, op, &n)) return false;
          const Program& elem = programs[static_cast<size_t>(op.program)];
          if (!kCdr && elem.single_block) {  // ROS 1 fixed-size elements: one jump
            const uint64_t bytes = n * sizes[elem.ops[0].sizes];
            if (!Need(c, op, bytes)) return false;
            c.pos += bytes;
            break;
          }
          if (!Charge(c, op, n)) return false;
          if (elem.ops.empty()) break;  // a ROS 1 empty type: nothing to walk
          for (uint64_t k = 0; k < n; ++k) {
            if (!Run<kCdr, kBig>(elem, c, nullptr, nullptr, nullptr)) return false;
          }
          break;
        }
        case OpKind::kElements: {
          uint64_t n = 0;
          if (!Count<kCdr, kBig>(c, op, &n) || !Charge(c, op, n)) return false;
          const Program& elem = programs[static_cast<size_t>(op.program)];
          const size_t m = n_element_paths;
          out->elements = static_cast<size_t>(n);
          out->element_values.resize(static_cast<size_t>(n) * m);
          out->element_strings.resize(static_cast<size_t>(n) * m);
          for (uint64_t k = 0; k < n; ++k) {
            if (!Run<kCdr, kBig>(elem, c, out->element_values.data() + k * m,
                                 out->element_strings.data() + k * m, nullptr)) {
              return false;
            }
          }
          break;
        }
      }
    }
    for (const auto& [from, to] : prog.copies) {
      values[to] = values[from];
      strings[to] = strings[from];
    }
    return true;
  }
};

Result<std::vector<PathComponent>> ParsePath(const std::string& path) {
  std::vector<PathComponent> comps;
  std::string_view rest = path;
  if (rest.empty()) return InvalidInput("empty field path");
  while (!rest.empty()) {
    const size_t dot = rest.find('.');
    std::string_view part = rest.substr(0, dot);
    rest = dot == std::string_view::npos ? std::string_view() : rest.substr(dot + 1);
    if (dot != std::string_view::npos && rest.empty()) part = {};
    PathComponent c;
    const size_t bracket = part.find('[');
    if (bracket != std::string_view::npos) {
      const std::string_view idx = part.substr(bracket + 1);
      int64_t i = -1;
      const auto r = std::from_chars(idx.data(), idx.data() + idx.size(), i);
      if (r.ec != std::errc() || r.ptr != idx.data() + idx.size() - 1 || idx.back() != ']' ||
          i < 0) {
        return InvalidInput("field path '" + path + "': bad index in '" + std::string(part) + "'");
      }
      c.index = i;
      part = part.substr(0, bracket);
    }
    if (part.empty()) return InvalidInput("field path '" + path + "': empty component");
    c.name = std::string(part);
    comps.push_back(std::move(c));
  }
  return comps;
}

class Compiler {
 public:
  using Copies = std::vector<std::pair<int32_t, int32_t>>;

  Compiler(const MessageSchema& schema, Plan* impl, uint64_t max_parts)
      : schema_(schema),
        impl_(impl),
        cdr_(schema.format == WireFormat::kCdr),
        type_min_(internal::MinWireSizes(schema)),
        parts_left_(max_parts),
        max_parts_(max_parts) {
    impl_->format = schema.format;
    impl_->variants = cdr_ ? 16 : 1;
  }

  // Compiles the plan of `type` for `reqs` (their comps from `depth` on) into a new program.
  Result<int32_t> CompileProgram(int32_t type, std::vector<Request*> reqs, bool trim) {
    const int32_t id = static_cast<int32_t>(impl_->programs.size());
    impl_->programs.emplace_back();
    std::vector<Op> ops;
    std::vector<Atom> atoms;
    Copies copies;
    HEED_RETURN_IF_ERROR(Flatten(type, reqs, 0, "", &ops, &atoms, &copies));
    if (trim) {  // the root plan stops after the last value it yields
      while (!atoms.empty() && atoms.back().outs.empty()) atoms.pop_back();
      if (atoms.empty()) {
        while (!ops.empty() && !Yields(ops.back())) ops.pop_back();
      }
    }
    CloseBlock(&ops, &atoms);
    Program& p = impl_->programs[static_cast<size_t>(id)];
    p.ops = std::move(ops);
    p.copies = std::move(copies);
    p.single_block =
        p.ops.size() == 1 && p.ops[0].kind == OpKind::kBlock && p.ops[0].n_outputs == 0;
    return id;
  }

 private:
  static bool Yields(const Op& op) {
    return (op.kind == OpKind::kBlock && op.n_outputs > 0) ||
           (op.kind == OpKind::kString && op.slot >= 0) || op.kind == OpKind::kElements;
  }

  uint32_t Name(const std::string& n) {
    impl_->names.push_back(n);
    return static_cast<uint32_t>(impl_->names.size() - 1);
  }

  // Turns the pending atoms into one kBlock op with its precomputed layouts.
  void CloseBlock(std::vector<Op>* ops, std::vector<Atom>* atoms) {
    if (atoms->empty()) return;
    const std::string& first = atoms->front().name;
    const std::string& last = atoms->back().name;
    Op op;
    op.kind = OpKind::kBlock;
    op.sizes = static_cast<uint32_t>(impl_->sizes.size());
    op.outputs = static_cast<uint32_t>(impl_->placed.size());
    op.name = Name(first == last ? first : first + "' .. '" + last);
    for (const Atom& a : *atoms) op.n_outputs += static_cast<uint32_t>(a.outs.size());
    for (uint32_t v = 0; v < impl_->variants; ++v) {
      const uint32_t max_align = v < 8 ? 8 : 4;
      const uint64_t phase = v % 8;
      uint64_t rel = phase;
      for (const Atom& a : *atoms) {
        const uint64_t al = cdr_ ? std::min(a.align, max_align) : 1;
        rel = (rel + al - 1) / al * al;
        for (const Atom::Out& o : a.outs) {
          impl_->placed.push_back({static_cast<uint32_t>(rel - phase + o.offset), o.slot, o.type});
        }
        rel += a.size;
      }
      impl_->sizes.push_back(static_cast<uint32_t>(std::min<uint64_t>(rel - phase, UINT32_MAX)));
    }
    ops->push_back(op);
    atoms->clear();
  }

  void AddOp(std::vector<Op>* ops, std::vector<Atom>* atoms, Op op, const std::string& name) {
    CloseBlock(ops, atoms);
    op.name = Name(name);
    ops->push_back(op);
  }

  Status PathError(const Request& r, const std::string& why) const {
    return InvalidInput("field path '" + r.path + "': " + why);
  }

  // A plan that only skips values of `type` (cached per type).
  Result<int32_t> SkipProgram(int32_t type) {
    const auto it = skip_.find(type);
    if (it != skip_.end()) return it->second;
    auto id = CompileProgram(type, {}, /*trim=*/false);
    if (id.ok()) skip_[type] = *id;
    return id;
  }

  uint64_t ElemMin(const FieldDef& f) const {
    if (f.type == FieldType::kMessage) return type_min_[static_cast<size_t>(f.message)];
    FieldDef one = f;
    one.array = ArrayKind::kScalar;
    return internal::MinWireSize(schema_, one);
  }

  // Counts `n` parts of the plan (fields visited, atoms copied): nested types shared level
  // after level (T0 = {T1 a, T1 b}, T1 = {T2 a, T2 b}, ...) expand to 2^depth parts.
  Status Spend(uint64_t n) {
    if (n <= parts_left_) {
      parts_left_ -= n;
      return Status::Ok();
    }
    return InvalidInput("type '" + schema_.root().name + "' expands to more than " +
                        std::to_string(max_parts_) +
                        " fields when its nested types are laid out (DecodeOptions::"
                        "max_plan_parts)");
  }

  Status Flatten(int32_t type, const std::vector<Request*>& reqs, size_t depth,
                 const std::string& prefix, std::vector<Op>* ops, std::vector<Atom>* atoms,
                 Copies* copies) {
    const MessageDef& def = schema_.types[static_cast<size_t>(type)];
    HEED_RETURN_IF_ERROR(Spend(1 + def.fields.size()));
    if (def.fields.empty() && cdr_) atoms->push_back({1, 1, {}, prefix});  // placeholder byte
    std::vector<bool> matched(reqs.size(), false);
    for (const FieldDef& f : def.fields) {
      std::vector<Request*> mine;
      for (size_t k = 0; k < reqs.size(); ++k) {
        if (reqs[k]->comps[depth].name == f.name) {
          matched[k] = true;
          mine.push_back(reqs[k]);
        }
      }
      const std::string name = prefix.empty() ? f.name : prefix + "." + f.name;
      HEED_RETURN_IF_ERROR(FlattenField(f, mine, depth, name, ops, atoms, copies));
    }
    for (size_t k = 0; k < reqs.size(); ++k) {
      if (!matched[k]) {
        const std::string at = prefix.empty() ? "" : " (in '" + prefix + "')";
        return PathError(*reqs[k],
                         "no field '" + reqs[k]->comps[depth].name + "' in " + def.name + at);
      }
    }
    return Status::Ok();
  }

  Status FlattenField(const FieldDef& f, const std::vector<Request*>& reqs, size_t depth,
                      const std::string& name, std::vector<Op>* ops, std::vector<Atom>* atoms,
                      Copies* copies) {
    const bool is_string = f.type == FieldType::kString || f.type == FieldType::kWString;
    const bool is_msg = f.type == FieldType::kMessage;
    // Array elements.
    if (f.array != ArrayKind::kScalar) {
      for (Request* r : reqs) {
        const PathComponent& c = r->comps[depth];
        if (r->elements && c.index < 0 && r->comps.size() == depth + 1) {
          if (!is_msg) return PathError(*r, "'" + name + "' is not an array of messages");
          continue;
        }
        if (c.index < 0) {
          return PathError(*r, "'" + name +
                                   "' is an array (give an index into a fixed-size "
                                   "array of numbers, or read arrays of messages "
                                   "with array_path)");
        }
        if (f.array != ArrayKind::kFixed || is_msg || is_string) {
          return PathError(*r, "indexing is supported only into fixed-size arrays of numbers");
        }
        if (static_cast<uint64_t>(c.index) >= f.array_size) {
          return PathError(*r, "index " + std::to_string(c.index) + " outside '" + name + "[" +
                                   std::to_string(f.array_size) + "]'");
        }
        if (r->comps.size() != depth + 1) {
          return PathError(*r, "'" + name + "' elements are numbers, not messages");
        }
      }
    } else {
      for (Request* r : reqs) {
        if (r->comps[depth].index >= 0) return PathError(*r, "'" + name + "' is not an array");
        if (r->elements && r->comps.size() == depth + 1) {
          return PathError(*r, "'" + name + "' is not an array of messages");
        }
      }
    }

    if (f.array == ArrayKind::kScalar) {
      if (is_msg) {
        const MessageDef& sub = schema_.types[static_cast<size_t>(f.message)];
        bool whole = false;
        for (Request* r : reqs) {
          if (r->comps.size() != depth + 1) continue;
          if (!internal::IsRos2TimeMessage(sub)) {
            return PathError(*r, "'" + name + "' is a message, not a number");
          }
          whole = true;
        }
        if (whole) {
          // A ROS 2 Time/Duration as one number: one 8-byte part {int32 sec, uint32 nanosec}.
          Atom a{4, 8, {}, name};
          for (Request* r : reqs) {
            if (r->comps.size() == depth + 1) {
              a.outs.push_back({kRos2Time, r->slot, 0});
              continue;
            }
            const std::string& c = r->comps[depth + 1].name;
            if (r->comps.size() != depth + 2 || (c != "sec" && c != "nanosec")) {
              return PathError(*r, "no field '" + c + "' in " + sub.name);
            }
            a.outs.push_back(c == "sec" ? Atom::Out{FieldType::kInt32, r->slot, 0}
                                        : Atom::Out{FieldType::kUInt32, r->slot, 4});
          }
          atoms->push_back(std::move(a));
          return Status::Ok();
        }
        return Flatten(f.message, reqs, depth + 1, name, ops, atoms, copies);
      }
      if (is_string) {
        Op op;
        op.kind = OpKind::kString;
        op.wide = f.type == FieldType::kWString;
        op.string_bound = f.string_bound;
        for (Request* r : reqs) {
          if (r->comps.size() != depth + 1) {
            return PathError(*r, "'" + name + "' is a string, not a message");
          }
          // The same string requested twice: read once, copied after the plan has run.
          if (op.slot >= 0) {
            copies->push_back({op.slot, r->slot});
          } else {
            op.slot = r->slot;
          }
        }
        AddOp(ops, atoms, op, name);
        return Status::Ok();
      }
      // A primitive or a ROS 1 time.
      const bool time = f.type == FieldType::kTime || f.type == FieldType::kDuration;
      Atom a{time ? 4u : static_cast<uint32_t>(FieldTypeSize(f.type)),
             static_cast<uint32_t>(FieldTypeSize(f.type)),
             {},
             name};
      for (Request* r : reqs) {
        if (r->comps.size() == depth + 1) {
          a.outs.push_back({f.type, r->slot, 0});
          continue;
        }
        const std::string& c = r->comps[depth + 1].name;
        if (!time || r->comps.size() != depth + 2) {
          return PathError(*r, "'" + name + "' is a " + FieldTypeName(f.type) + ", not a message");
        }
        const bool signed_parts = f.type == FieldType::kDuration;
        if (c == "sec" || c == "secs") {
          a.outs.push_back({signed_parts ? FieldType::kInt32 : FieldType::kUInt32, r->slot, 0});
        } else if (c == "nsec" || c == "nsecs") {
          a.outs.push_back({signed_parts ? FieldType::kInt32 : FieldType::kUInt32, r->slot, 4});
        } else {
          return PathError(*r, "no field '" + c + "' in " + FieldTypeName(f.type));
        }
      }
      atoms->push_back(std::move(a));
      return Status::Ok();
    }

    // Arrays.
    const bool numeric = !is_msg && !is_string;
    if (numeric) {
      const uint32_t esize = static_cast<uint32_t>(FieldTypeSize(f.type));
      const bool time = f.type == FieldType::kTime || f.type == FieldType::kDuration;
      if (f.array == ArrayKind::kFixed) {
        if (f.array_size == 0) return Status::Ok();
        Atom a{
            time ? 4u : esize,
            static_cast<uint32_t>(std::min<uint64_t>(uint64_t{esize} * f.array_size, UINT32_MAX)),
            {},
            name};
        for (Request* r : reqs) {
          a.outs.push_back({f.type, r->slot, static_cast<uint32_t>(r->comps[depth].index) * esize});
        }
        atoms->push_back(std::move(a));
        return Status::Ok();
      }
      Op op;
      op.kind = OpKind::kPrimSeq;
      op.elem_size = static_cast<uint8_t>(esize);
      op.count = f.array == ArrayKind::kBounded ? f.array_size : 0;
      op.elem_min = esize;
      AddOp(ops, atoms, op, name);
      return Status::Ok();
    }
    Op op;
    op.fixed = f.array == ArrayKind::kFixed;
    op.count = f.array == ArrayKind::kDynamic ? 0 : f.array_size;
    op.elem_min = ElemMin(f);
    if (is_string) {
      if (op.fixed && op.count == 0) return Status::Ok();
      op.kind = OpKind::kStringSeq;
      op.wide = f.type == FieldType::kWString;
      op.string_bound = f.string_bound;
      AddOp(ops, atoms, op, name);
      return Status::Ok();
    }
    if (!reqs.empty()) {  // the array_path
      std::vector<Request*> elem_reqs;
      for (Request& r : element_requests_) elem_reqs.push_back(&r);
      auto prog = CompileProgram(f.message, elem_reqs, /*trim=*/false);
      if (!prog.ok()) return prog.status();
      op.kind = OpKind::kElements;
      op.program = *prog;
      impl_->has_elements = true;
      AddOp(ops, atoms, op, name);
      return Status::Ok();
    }
    auto prog = SkipProgram(f.message);
    if (!prog.ok()) return prog.status();
    const Program& elem = impl_->programs[static_cast<size_t>(*prog)];
    // A short fixed array of fixed-size messages joins the surrounding block.
    if (op.fixed && (elem.ops.empty() || elem.single_block) && f.array_size <= 64) {
      std::vector<Atom> one;
      std::vector<Op> none;
      Copies no_copies;
      HEED_RETURN_IF_ERROR(Flatten(f.message, {}, 0, name, &none, &one, &no_copies));
      if (none.empty()) {
        HEED_RETURN_IF_ERROR(Spend(uint64_t{f.array_size} * one.size()));
        for (uint32_t k = 0; k < f.array_size; ++k) {
          atoms->insert(atoms->end(), one.begin(), one.end());
        }
        return Status::Ok();
      }
    }
    if (op.fixed && op.count == 0) return Status::Ok();
    op.kind = OpKind::kMsgSeq;
    op.program = *prog;
    AddOp(ops, atoms, op, name);
    return Status::Ok();
  }

 public:
  std::vector<Request> element_requests_;

 private:
  const MessageSchema& schema_;
  Plan* impl_;
  bool cdr_;
  std::vector<uint64_t> type_min_;  // MinWireSizes(schema_)
  uint64_t parts_left_;
  uint64_t max_parts_;
  std::map<int32_t, int32_t> skip_;
};

}  // namespace

struct FieldReader::Impl : Plan {};

Result<FieldReader> FieldReader::Compile(const MessageSchema& schema, const Spec& spec,
                                         const DecodeOptions& options) {
  if (schema.types.empty()) return InvalidInput("field reader for an empty schema");
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput("field reader: " + e);
  }
  auto impl = std::make_shared<Impl>();
  impl->max_elements = options.max_elements;
  Compiler compiler(schema, impl.get(), options.max_plan_parts);
  std::vector<Request> root(spec.paths.size());
  for (size_t k = 0; k < spec.paths.size(); ++k) {
    auto comps = ParsePath(spec.paths[k]);
    if (!comps.ok()) return comps.status();
    root[k].path = spec.paths[k];
    root[k].comps = std::move(*comps);
    root[k].slot = static_cast<int32_t>(k);
  }
  if (!spec.array_path.empty()) {
    auto comps = ParsePath(spec.array_path);
    if (!comps.ok()) return comps.status();
    Request r;
    r.path = spec.array_path;
    r.comps = std::move(*comps);
    r.elements = true;
    root.push_back(std::move(r));
    for (size_t k = 0; k < spec.element_paths.size(); ++k) {
      auto ec = ParsePath(spec.element_paths[k]);
      if (!ec.ok()) return ec.status();
      Request e;
      e.path = spec.array_path + "[]." + spec.element_paths[k];
      e.comps = std::move(*ec);
      e.slot = static_cast<int32_t>(k);
      compiler.element_requests_.push_back(std::move(e));
    }
  } else if (!spec.element_paths.empty()) {
    return InvalidInput("element paths without an array_path");
  }
  std::vector<Request*> reqs;
  for (Request& r : root) reqs.push_back(&r);
  auto prog = compiler.CompileProgram(0, reqs, /*trim=*/true);
  if (!prog.ok()) return prog.status();
  impl->n_paths = spec.paths.size();
  impl->n_element_paths = spec.element_paths.size();
  FieldReader reader;
  reader.spec_ = spec;
  reader.impl_ = std::move(impl);
  return reader;
}

Status FieldReader::Read(std::span<const uint8_t> data, Output* out) const {
  if (impl_ == nullptr) return InvalidInput("field reader used without Compile()");
  const Impl& impl = *impl_;
  Plan::Cursor c;
  c.data = data.data();
  c.size = data.size();
  if (impl.format == WireFormat::kCdr) {
    internal::CdrHeader h;
    HEED_RETURN_IF_ERROR(internal::ReadCdrHeader(data, &h));
    c.cdr = true;
    c.big = h.big_endian;
    c.max_align = h.max_align;
    c.variant_base = h.max_align == 8 ? 0 : 8;
    c.pos = c.origin = 4;
  }
  c.budget = impl.max_elements;
  // Every value slot is written by a successful read; string slots of numeric fields stay
  // empty, so the vectors are only reset when their size changes.
  if (out->values.size() != impl.n_paths) {
    out->values.assign(impl.n_paths, std::numeric_limits<double>::quiet_NaN());
    out->strings.assign(impl.n_paths, std::string_view());
  }
  out->elements = 0;
  const Program& root = impl.programs[0];
  const bool ok =
      !c.cdr  ? impl.Run<false, false>(root, c, out->values.data(), out->strings.data(), out)
      : c.big ? impl.Run<true, true>(root, c, out->values.data(), out->strings.data(), out)
              : impl.Run<true, false>(root, c, out->values.data(), out->strings.data(), out);
  if (!ok) {
    return InvalidInput("field '" + impl.names[c.failed->name] + "' at byte " +
                        std::to_string(c.pos) + ": " + Plan::Describe(c));
  }
  return Status::Ok();
}

}  // namespace heed::recording
