// MCAP protobuf messages rewritten as ROS 2 CDR (transcode.h, mcap.h): the schema, a serialized
// FileDescriptorSet, goes into a DescriptorPool; messages are parsed by DynamicMessageFactory's
// prototype and walked through their Reflection.
#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/descriptor_database.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/message.h>

#include <algorithm>
#include <map>
#include <set>

#include "src/recording/transcode.h"

namespace heed::recording::internal {

namespace {

namespace pb = google::protobuf;

constexpr size_t kMinOutputCap = 64ull << 20;  // a rewritten message may take max(this, 16 × in)
constexpr size_t kMaxTypes = 10000;

std::string Underscored(std::string s) {
  std::replace(s.begin(), s.end(), '.', '_');
  return s;
}

// "a.b.Outer.Inner" in package "a.b" -> "a_b/Outer_Inner" (package "" -> "pb").
std::string RosName(const pb::Descriptor* d) {
  const std::string& pkg = d->file()->package();
  std::string inner = d->full_name();
  if (!pkg.empty()) inner = inner.substr(pkg.size() + 1);
  return (pkg.empty() ? std::string("pb") : Underscored(pkg)) + "/" + Underscored(inner);
}

class Collector : public pb::DescriptorPool::ErrorCollector {
 public:
  void AddError(const std::string& filename, const std::string& element, const pb::Message*,
                ErrorLocation, const std::string& message) override {
    if (first.empty()) first = fmt::format("{}: {}: {}", filename, element, message);
  }
  std::string first;
};

class ProtobufTranscoder : public MessageTranscoder {
 public:
  Status Init(const std::string& name, std::string_view data) {
    pb::FileDescriptorSet set;
    if (data.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
        !set.ParseFromArray(data.data(), static_cast<int>(data.size()))) {
      return InvalidInput("the schema is not a serialized google.protobuf.FileDescriptorSet");
    }
    for (const auto& f : set.file()) {
      if (!db_.Add(f)) {
        return InvalidInput(fmt::format("the schema's FileDescriptorSet defines file '{}' twice, "
                                        "differently", f.name()));
      }
    }
    pool_ = std::make_unique<pb::DescriptorPool>(&db_, &errors_);
    const pb::Descriptor* root = pool_->FindMessageTypeByName(name);
    if (root == nullptr) {
      return InvalidInput(fmt::format("the schema's FileDescriptorSet does not define message "
                                      "'{}'{}", name,
                                      errors_.first.empty() ? "" : " (" + errors_.first + ")"));
    }
    std::set<const pb::Descriptor*> open;
    auto r = Add(root, &open);
    if (!r) return r.status();
    type_ = types_[0].name;
    definition_ = SynDefinition(types_);
    factory_ = std::make_unique<pb::DynamicMessageFactory>(pool_.get());
    const pb::Message* proto = factory_->GetPrototype(root);
    if (proto == nullptr) return InvalidInput("libprotobuf cannot build message " + name);
    message_.reset(proto->New());
    return Status::Ok();
  }

  Status Transcode(std::span<const uint8_t> in, std::vector<uint8_t>* out) override {
    message_->Clear();
    if (in.size() > static_cast<size_t>(std::numeric_limits<int>::max()) ||
        !message_->ParseFromArray(in.data(), static_cast<int>(in.size()))) {
      return InvalidInput(fmt::format("not a valid {} protobuf message",
                                      message_->GetDescriptor()->full_name()));
    }
    CdrWriter w(out);
    cap_ = std::max<size_t>(kMinOutputCap, 16 * in.size());
    return Write(*message_, 0, &w);
  }

 private:
  // The type of `d` (recursive types are refused: ROS 2 messages cannot hold themselves).
  Result<int32_t> Add(const pb::Descriptor* d, std::set<const pb::Descriptor*>* open) {
    if (auto it = index_.find(d); it != index_.end()) return it->second;
    if (open->count(d)) {
      return InvalidInput(fmt::format("protobuf message {} contains itself (recursive types "
                                      "are not supported)", d->full_name()));
    }
    if (types_.size() >= kMaxTypes) return InvalidInput("the schema has over 10000 messages");
    open->insert(d);
    SynType t;
    t.name = RosName(d);
    std::vector<const pb::FieldDescriptor*> fds;
    std::vector<std::string> taken;
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* fd = d->field(i);
      SynField f;
      f.key = fd->name();
      f.number = fd->number();
      f.repeated = fd->is_repeated();
      switch (fd->cpp_type()) {
        case pb::FieldDescriptor::CPPTYPE_DOUBLE: f.kind = SynField::kFloat64; break;
        case pb::FieldDescriptor::CPPTYPE_FLOAT: f.kind = SynField::kFloat32; break;
        case pb::FieldDescriptor::CPPTYPE_INT32:
        case pb::FieldDescriptor::CPPTYPE_ENUM: f.kind = SynField::kInt32; break;
        case pb::FieldDescriptor::CPPTYPE_UINT32: f.kind = SynField::kUInt32; break;
        case pb::FieldDescriptor::CPPTYPE_INT64: f.kind = SynField::kInt64; break;
        case pb::FieldDescriptor::CPPTYPE_UINT64: f.kind = SynField::kUInt64; break;
        case pb::FieldDescriptor::CPPTYPE_BOOL: f.kind = SynField::kBool; break;
        case pb::FieldDescriptor::CPPTYPE_STRING:
          f.kind = fd->type() == pb::FieldDescriptor::TYPE_BYTES ? SynField::kBytes
                                                                 : SynField::kString;
          break;
        case pb::FieldDescriptor::CPPTYPE_MESSAGE: {
          f.kind = SynField::kMessage;
          auto sub = Add(fd->message_type(), open);
          if (!sub) return sub.status();
          f.message = *sub;
          break;
        }
      }
      if (f.kind == SynField::kBytes && f.repeated) continue;  // no ROS 2 spelling: left out
      f.name = SynFieldName(f.key, &taken);
      t.fields.push_back(std::move(f));
      fds.push_back(fd);
    }
    open->erase(d);
    // Children were added first (index order does not matter except the root at 0): the root
    // is moved to the front at the end.
    const int32_t index = static_cast<int32_t>(types_.size());
    types_.push_back(std::move(t));
    fields_.push_back(std::move(fds));
    index_[d] = index;
    if (open->empty() && index != 0) {
      // Move the root to 0 and renumber.
      std::vector<int32_t> map(types_.size());
      for (size_t i = 0; i < types_.size(); ++i) map[i] = static_cast<int32_t>(i) + 1;
      map[static_cast<size_t>(index)] = 0;
      std::rotate(types_.rbegin(), types_.rbegin() + 1, types_.rend());
      std::rotate(fields_.rbegin(), fields_.rbegin() + 1, fields_.rend());
      for (SynType& ty : types_) {
        for (SynField& f : ty.fields) {
          if (f.message >= 0) f.message = map[static_cast<size_t>(f.message)];
        }
      }
      for (auto& [desc, i] : index_) i = map[static_cast<size_t>(i)];
      return 0;
    }
    return index;
  }

  Status Write(const pb::Message& m, int32_t type, CdrWriter* w) {
    if (w->size() > cap_) {
      return InvalidInput(fmt::format("the message rewritten as CDR passes {} bytes, 64 MiB or "
                                      "16 times its size (defaults of unset fields)", cap_));
    }
    const pb::Reflection* r = m.GetReflection();
    const SynType& t = types_[static_cast<size_t>(type)];
    const auto& fds = fields_[static_cast<size_t>(type)];
    for (size_t k = 0; k < t.fields.size(); ++k) {
      const SynField& f = t.fields[k];
      const pb::FieldDescriptor* fd = fds[k];
      if (!f.repeated) {
        switch (f.kind) {
          case SynField::kFloat64: w->Put<double>(r->GetDouble(m, fd)); break;
          case SynField::kFloat32: w->Put<float>(r->GetFloat(m, fd)); break;
          case SynField::kInt32:
            w->Put<int32_t>(fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_ENUM
                                ? r->GetEnumValue(m, fd)
                                : r->GetInt32(m, fd));
            break;
          case SynField::kUInt32: w->Put<uint32_t>(r->GetUInt32(m, fd)); break;
          case SynField::kInt64: w->Put<int64_t>(r->GetInt64(m, fd)); break;
          case SynField::kUInt64: w->Put<uint64_t>(r->GetUInt64(m, fd)); break;
          case SynField::kBool: w->Put<uint8_t>(r->GetBool(m, fd) ? 1 : 0); break;
          case SynField::kString: w->String(r->GetStringReference(m, fd, &scratch_)); break;
          case SynField::kBytes: {
            const std::string& s = r->GetStringReference(m, fd, &scratch_);
            w->Bytes({reinterpret_cast<const uint8_t*>(s.data()), s.size()});
            break;
          }
          case SynField::kMessage:
            HEED_RETURN_IF_ERROR(Write(r->GetMessage(m, fd), f.message, w));
            break;
        }
        continue;
      }
      const int n = r->FieldSize(m, fd);
      w->Put<uint32_t>(static_cast<uint32_t>(n));
      for (int i = 0; i < n; ++i) {
        switch (f.kind) {
          case SynField::kFloat64: w->Put<double>(r->GetRepeatedDouble(m, fd, i)); break;
          case SynField::kFloat32: w->Put<float>(r->GetRepeatedFloat(m, fd, i)); break;
          case SynField::kInt32:
            w->Put<int32_t>(fd->cpp_type() == pb::FieldDescriptor::CPPTYPE_ENUM
                                ? r->GetRepeatedEnumValue(m, fd, i)
                                : r->GetRepeatedInt32(m, fd, i));
            break;
          case SynField::kUInt32: w->Put<uint32_t>(r->GetRepeatedUInt32(m, fd, i)); break;
          case SynField::kInt64: w->Put<int64_t>(r->GetRepeatedInt64(m, fd, i)); break;
          case SynField::kUInt64: w->Put<uint64_t>(r->GetRepeatedUInt64(m, fd, i)); break;
          case SynField::kBool: w->Put<uint8_t>(r->GetRepeatedBool(m, fd, i) ? 1 : 0); break;
          case SynField::kString:
            w->String(r->GetRepeatedStringReference(m, fd, i, &scratch_));
            break;
          case SynField::kBytes: break;  // left out of the definition
          case SynField::kMessage:
            HEED_RETURN_IF_ERROR(Write(r->GetRepeatedMessage(m, fd, i), f.message, w));
            break;
        }
      }
    }
    return Status::Ok();
  }

  pb::SimpleDescriptorDatabase db_;
  Collector errors_;
  std::unique_ptr<pb::DescriptorPool> pool_;
  std::unique_ptr<pb::DynamicMessageFactory> factory_;
  std::unique_ptr<pb::Message> message_;
  std::vector<SynType> types_;
  std::vector<std::vector<const pb::FieldDescriptor*>> fields_;
  std::map<const pb::Descriptor*, int32_t> index_;
  std::string scratch_;
  size_t cap_ = kMinOutputCap;
};

}  // namespace

Result<std::unique_ptr<MessageTranscoder>> MakeProtobufTranscoder(const std::string& schema_name,
                                                                  std::string_view schema_data) {
  auto t = std::make_unique<ProtobufTranscoder>();
  HEED_RETURN_IF_ERROR(t->Init(schema_name, schema_data));
  return std::unique_ptr<MessageTranscoder>(std::move(t));
}

}  // namespace heed::recording::internal
