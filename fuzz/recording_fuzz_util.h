// The shared part of ros1_bag_fuzz and mcap_fuzz: read every message of an opened recording
// and decode each with its topic's schema (when the definition parses), writing it as JSON.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "heed/recording/message.h"
#include "heed/recording/recording.h"

namespace heed::fuzz {

inline void ReadAndDecodeAll(recording::Recording& rec) {
  std::vector<std::optional<recording::MessageSchema>> schemas;
  for (const auto& t : rec.topics()) {
    auto s = recording::ParseSchema(t.type, t.definition, t.format);
    schemas.push_back(s.ok() ? std::optional(std::move(*s)) : std::nullopt);
  }
  std::string json;
  auto summary = rec.Read({}, [&](const recording::RawMessage& m) -> Status {
    Check(m.topic < schemas.size(), "message of a known topic");
    if (schemas[m.topic]) {
      auto v = recording::Decode(*schemas[m.topic], m.data);
      if (v.ok()) {
        json.clear();
        recording::AppendJson(*v, schemas[m.topic]->format, &json);
      }
    }
    return Status::Ok();
  });
  (void)summary;
}

}  // namespace heed::fuzz
