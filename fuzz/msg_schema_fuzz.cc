// Message definition text: ParseSchema as ROS 1 and as ROS 2 (ros2msg). The first line is the
// root type's name, the rest the definition; a parsed schema must be usable by Decode on a
// few bytes and by FieldReader::Compile of its first field.
#include "fuzz/fuzz_util.h"
#include "heed/recording/message.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parts = heed::fuzz::Sections(heed::fuzz::AsText(data, size), "\n", 2);
  const std::string type(parts[0]);
  const std::string_view definition = parts.size() > 1 ? parts[1] : std::string_view();
  static const uint8_t kBytes[64] = {0, 1, 0, 0, 3, 0, 0, 0, 'a', 'b', 0, 0};
  for (auto format : {heed::recording::WireFormat::kRos1, heed::recording::WireFormat::kCdr}) {
    auto schema = heed::recording::ParseSchema(type, definition, format);
    if (!schema.ok()) continue;
    heed::fuzz::Check(!schema->types.empty(), "a parsed schema has its root type");
    for (const auto& t : schema->types) {
      for (const auto& f : t.fields) {
        heed::fuzz::Check(f.type != heed::recording::FieldType::kMessage ||
                              (f.message >= 0 &&
                               static_cast<size_t>(f.message) < schema->types.size()),
                          "nested type index in range");
      }
    }
    auto v = heed::recording::Decode(*schema, kBytes);
    if (v.ok()) {
      std::string json;
      heed::recording::AppendJson(*v, format, &json);
    }
    if (!schema->root().fields.empty()) {
      heed::recording::FieldReader::Spec spec;
      spec.paths.push_back(schema->root().fields[0].name);
      auto reader = heed::recording::FieldReader::Compile(*schema, spec);
      if (reader.ok()) {
        heed::recording::FieldReader::Output out;
        (void)reader->Read(kBytes, &out);
      }
    }
  }
  return 0;
}
