// MCAP protobuf messages rewritten as CDR (protobuf_message.cc). The schema and the messages
// are written by libprotobuf itself (descriptors built here, messages set and serialized through
// DynamicMessageFactory), independently of the code under test.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>

#include "heed/recording/message.h"
#include "src/recording/transcode.h"

namespace heed::recording {
namespace {

namespace pb = google::protobuf;
using FDP = pb::FieldDescriptorProto;

void AddField(pb::DescriptorProto* m, const std::string& name, int number, FDP::Type type,
              const std::string& type_name = "", bool repeated = false) {
  FDP* f = m->add_field();
  f->set_name(name);
  f->set_number(number);
  f->set_type(type);
  f->set_label(repeated ? FDP::LABEL_REPEATED : FDP::LABEL_OPTIONAL);
  if (!type_name.empty()) f->set_type_name(type_name);
}

// Three files, two packages and a dependency chain, as protoc would give them.
pb::FileDescriptorSet SceneSet() {
  pb::FileDescriptorSet set;
  pb::FileDescriptorProto* bi = set.add_file();
  bi->set_name("builtin_interfaces/time.proto");
  bi->set_package("builtin_interfaces");
  bi->set_syntax("proto3");
  pb::DescriptorProto* time = bi->add_message_type();
  time->set_name("Time");
  AddField(time, "sec", 1, FDP::TYPE_INT32);
  AddField(time, "nanosec", 2, FDP::TYPE_UINT32);
  pb::FileDescriptorProto* std = set.add_file();
  std->set_name("std_msgs/header.proto");
  std->set_package("std_msgs");
  std->set_syntax("proto3");
  std->add_dependency("builtin_interfaces/time.proto");
  pb::DescriptorProto* header = std->add_message_type();
  header->set_name("Header");
  AddField(header, "stamp", 1, FDP::TYPE_MESSAGE, ".builtin_interfaces.Time");
  AddField(header, "frame_id", 2, FDP::TYPE_STRING);
  pb::FileDescriptorProto* f = set.add_file();
  f->set_name("heed_test/scene.proto");
  f->set_package("heed_test.v1");
  f->set_syntax("proto3");
  f->add_dependency("std_msgs/header.proto");
  pb::EnumDescriptorProto* kind = f->add_enum_type();
  kind->set_name("Kind");
  for (int i = 0; i < 3; ++i) {
    auto* v = kind->add_value();
    v->set_name("K" + std::to_string(i));
    v->set_number(i);
  }
  pb::DescriptorProto* obj = f->add_message_type();
  obj->set_name("Obj");
  AddField(obj, "id", 1, FDP::TYPE_UINT32);
  AddField(obj, "label", 2, FDP::TYPE_STRING);
  AddField(obj, "x", 3, FDP::TYPE_DOUBLE);
  AddField(obj, "y", 4, FDP::TYPE_FLOAT);
  AddField(obj, "kind", 5, FDP::TYPE_ENUM, ".heed_test.v1.Kind");
  AddField(obj, "blob", 6, FDP::TYPE_BYTES);
  pb::DescriptorProto* scene = f->add_message_type();
  scene->set_name("Scene");
  pb::DescriptorProto* inner = scene->add_nested_type();
  inner->set_name("Inner");
  AddField(inner, "big", 1, FDP::TYPE_SINT64);
  AddField(scene, "header", 1, FDP::TYPE_MESSAGE, ".std_msgs.Header");
  AddField(scene, "objects", 2, FDP::TYPE_MESSAGE, ".heed_test.v1.Obj", true);
  AddField(scene, "values", 3, FDP::TYPE_DOUBLE, "", true);
  AddField(scene, "inner", 4, FDP::TYPE_MESSAGE, ".heed_test.v1.Scene.Inner");
  AddField(scene, "flag", 5, FDP::TYPE_BOOL);
  AddField(scene, "_private", 6, FDP::TYPE_FIXED64);
  return set;
}

std::string Serialize(const pb::Message& m) {
  std::string s;
  EXPECT_TRUE(m.SerializeToString(&s));
  return s;
}

TEST(ProtobufMessage, DescriptorSetGivesARos2TreeWithHeader) {
  const pb::FileDescriptorSet set = SceneSet();
  // The message, written by libprotobuf.
  pb::DescriptorPool pool;
  for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr);
  pb::DynamicMessageFactory factory(&pool);
  const pb::Descriptor* d = pool.FindMessageTypeByName("heed_test.v1.Scene");
  ASSERT_NE(d, nullptr);
  std::unique_ptr<pb::Message> m(factory.GetPrototype(d)->New());
  const pb::Reflection* r = m->GetReflection();
  pb::Message* header = r->MutableMessage(m.get(), d->FindFieldByName("header"));
  pb::Message* stamp = header->GetReflection()->MutableMessage(
      header, header->GetDescriptor()->FindFieldByName("stamp"));
  stamp->GetReflection()->SetInt32(stamp, stamp->GetDescriptor()->FindFieldByName("sec"), 5);
  stamp->GetReflection()->SetUInt32(stamp, stamp->GetDescriptor()->FindFieldByName("nanosec"),
                                    250000000);
  header->GetReflection()->SetString(header, header->GetDescriptor()->FindFieldByName("frame_id"),
                                     "map");
  for (int i = 0; i < 2; ++i) {
    pb::Message* o = r->AddMessage(m.get(), d->FindFieldByName("objects"));
    const pb::Reflection* orf = o->GetReflection();
    const pb::Descriptor* od = o->GetDescriptor();
    orf->SetUInt32(o, od->FindFieldByName("id"), 10 + i);
    orf->SetString(o, od->FindFieldByName("label"), i == 0 ? "car" : "pedestrian");
    orf->SetDouble(o, od->FindFieldByName("x"), 2.5 * (i + 1));
    orf->SetFloat(o, od->FindFieldByName("y"), 0.5f);
    orf->SetEnumValue(o, od->FindFieldByName("kind"), 2);
    if (i == 1) orf->SetString(o, od->FindFieldByName("blob"), std::string("\x07\x08", 2));
  }
  r->AddDouble(m.get(), d->FindFieldByName("values"), 1.0);
  r->AddDouble(m.get(), d->FindFieldByName("values"), -3.75);
  pb::Message* in = r->MutableMessage(m.get(), d->FindFieldByName("inner"));
  in->GetReflection()->SetInt64(in, in->GetDescriptor()->FindFieldByName("big"), -5000000000);
  r->SetBool(m.get(), d->FindFieldByName("flag"), true);
  const std::string bytes = Serialize(*m);

  auto t = internal::MakeProtobufTranscoder("heed_test.v1.Scene", Serialize(set));
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ((*t)->type(), "heed_test_v1/Scene");
  auto schema = ParseSchema((*t)->type(), (*t)->definition(), WireFormat::kCdr);
  ASSERT_TRUE(schema.ok()) << schema.status().message() << "\n" << (*t)->definition();
  EXPECT_TRUE(schema->root().has_header);
  std::vector<uint8_t> cdr;
  ASSERT_TRUE(
      (*t)->Transcode({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}, &cdr).ok());
  auto v = Decode(*schema, cdr);
  ASSERT_TRUE(v.ok()) << v.status().message();
  std::string json;
  AppendJson(*v, WireFormat::kCdr, &json);
  EXPECT_EQ(json,
            R"({"header":{"stamp":{"sec":5,"nanosec":250000000},"frame_id":"map"},)"
            R"("objects":[{"id":10,"label":"car","x":2.5,"y":0.5,"kind":2,"blob":[]},)"
            R"({"id":11,"label":"pedestrian","x":5,"y":0.5,"kind":2,"blob":[7,8]}],)"
            R"("values":[1,-3.75],"inner":{"big":-5000000000},"flag":true,"f_private":0})");
  EXPECT_EQ(MessageTime(*schema, *v, 0), 5.25);
  // An empty message: every field at its default.
  ASSERT_TRUE((*t)->Transcode({}, &cdr).ok());
  v = Decode(*schema, cdr);
  ASSERT_TRUE(v.ok());
  json.clear();
  AppendJson(*v, WireFormat::kCdr, &json);
  EXPECT_EQ(json, R"({"header":{"stamp":{"sec":0,"nanosec":0},"frame_id":""},"objects":[],)"
                  R"("values":[],"inner":{"big":0},"flag":false,"f_private":0})");
}

TEST(ProtobufMessage, BadSchemasAndMessagesAreErrors) {
  const std::string set = Serialize(SceneSet());
  auto missing = internal::MakeProtobufTranscoder("heed_test.v1.Nope", set);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("does not define message 'heed_test.v1.Nope'"),
            std::string::npos);
  EXPECT_FALSE(internal::MakeProtobufTranscoder("a.B", "\xff\xff\xff garbage").ok());
  // A file whose dependency is missing.
  pb::FileDescriptorSet broken = SceneSet();
  broken.mutable_file()->DeleteSubrange(0, 1);
  EXPECT_FALSE(internal::MakeProtobufTranscoder("heed_test.v1.Scene", Serialize(broken)).ok());
  // A recursive type.
  pb::FileDescriptorSet rec;
  pb::FileDescriptorProto* f = rec.add_file();
  f->set_name("tree.proto");
  f->set_package("t");
  pb::DescriptorProto* node = f->add_message_type();
  node->set_name("Node");
  AddField(node, "children", 1, FDP::TYPE_MESSAGE, ".t.Node", true);
  auto r = internal::MakeProtobufTranscoder("t.Node", Serialize(rec));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("contains itself"), std::string::npos);
  // A message that is not valid protobuf.
  auto t = internal::MakeProtobufTranscoder("heed_test.v1.Scene", set);
  ASSERT_TRUE(t.ok());
  std::vector<uint8_t> out;
  const uint8_t junk[] = {0x0a, 0xff, 0xff, 0xff, 0xff, 0x0f, 0x01};
  EXPECT_NE((*t)->Transcode(junk, &out).message().find("not a valid heed_test.v1.Scene"),
            std::string::npos);
}

}  // namespace
}  // namespace heed::recording
