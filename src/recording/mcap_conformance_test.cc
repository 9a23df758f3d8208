// Golden test on the official MCAP conformance suite (foxglove/mcap tests/conformance, in
// ../shared/data/mcap_conformance: every NAME.mcap beside NAME.json, the list of the records it
// holds). heed must read every file and give exactly its messages (channel topic, sequence,
// log and publish time, data bytes), attachments and metadata (as `heed inspect` lists them).
// The folder missing is a failure, not a skip.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "heed/recording/mcap.h"

namespace heed::recording {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kSuite = std::string(HEED_SOURCE_DIR) + "/../shared/data/mcap_conformance";

struct Message {
  std::string topic;
  uint32_t sequence = 0;
  int64_t log_time = 0, publish_time = 0;
  std::vector<uint8_t> data;
  bool operator==(const Message& o) const {
    return std::tie(topic, sequence, log_time, publish_time, data) ==
           std::tie(o.topic, o.sequence, o.log_time, o.publish_time, o.data);
  }
};
std::ostream& operator<<(std::ostream& os, const Message& m) {
  return os << "{" << m.topic << " seq " << m.sequence << " log " << m.log_time << " pub "
            << m.publish_time << " " << m.data.size() << " bytes}";
}

struct Expected {
  std::vector<Message> messages;  // log-time order (stable: file order)
  std::vector<McapAttachment> attachments;
  std::vector<McapMetadata> metadata;
};

// A record's fields ([[name, value], ...]) as a map.
std::map<std::string, json> Fields(const json& record) {
  std::map<std::string, json> f;
  for (const auto& kv : record.at("fields")) f[kv.at(0).get<std::string>()] = kv.at(1);
  return f;
}
int64_t Int(const json& j) { return std::stoll(j.get<std::string>()); }
std::vector<uint8_t> Bytes(const json& j) {
  std::vector<uint8_t> b;
  for (const auto& x : j) b.push_back(static_cast<uint8_t>(std::stoi(x.get<std::string>())));
  return b;
}

Expected Load(const std::string& json_path) {
  std::ifstream in(json_path);
  std::stringstream ss;
  ss << in.rdbuf();
  const json j = json::parse(ss.str());
  Expected e;
  std::map<int64_t, std::string> topics;
  for (const auto& r : j.at("records")) {
    const std::string type = r.at("type");
    auto f = Fields(r);
    if (type == "Channel") {
      topics[Int(f["id"])] = f["topic"].get<std::string>();
    } else if (type == "Message") {
      Message m;
      m.topic = topics.at(Int(f["channel_id"]));
      m.sequence = static_cast<uint32_t>(Int(f["sequence"]));
      m.log_time = Int(f["log_time"]);
      m.publish_time = Int(f["publish_time"]);
      m.data = Bytes(f["data"]);
      e.messages.push_back(std::move(m));
    } else if (type == "Attachment") {
      McapAttachment a;
      a.name = f["name"];
      a.media_type = f["media_type"];
      a.log_time_ns = Int(f["log_time"]);
      a.create_time_ns = Int(f["create_time"]);
      a.data = Bytes(f["data"]);
      a.data_bytes = a.data.size();
      e.attachments.push_back(std::move(a));
    } else if (type == "Metadata") {
      McapMetadata m;
      m.name = f["name"];
      for (auto it = f["metadata"].begin(); it != f["metadata"].end(); ++it) {
        m.entries.emplace_back(it.key(), it.value().get<std::string>());
      }
      e.metadata.push_back(std::move(m));
    }
  }
  std::stable_sort(e.messages.begin(), e.messages.end(),
                   [](const Message& a, const Message& b) { return a.log_time < b.log_time; });
  return e;
}

std::vector<std::string> SuiteFiles() {
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(kSuite)) {
    if (e.path().extension() == ".mcap") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(McapConformance, EveryFileGivesItsRecords) {
  ASSERT_TRUE(fs::is_directory(kSuite))
      << kSuite << " is missing: the official MCAP conformance suite (foxglove/mcap "
      << "tests/conformance) must be there for this test";
  const auto files = SuiteFiles();
  ASSERT_EQ(files.size(), 416u) << "the suite has 416 .mcap files";
  int passed = 0;
  for (const std::string& path : files) {
    SCOPED_TRACE(path);
    const std::string json_path = fs::path(path).replace_extension(".json").string();
    ASSERT_TRUE(fs::exists(json_path)) << json_path;
    const Expected want = Load(json_path);
    McapReaderOptions raw;
    raw.raw_messages = true;
    auto rec = OpenMcap(path, raw);
    ASSERT_TRUE(rec.ok()) << rec.status().message();
    std::vector<Message> got;
    auto r = (*rec)->Read({}, [&](const RawMessage& m) {
      got.push_back({(*rec)->topics()[m.topic].name, m.sequence, m.log_time_ns,
                     m.publish_time_ns, std::vector<uint8_t>(m.data.begin(), m.data.end())});
      return Status::Ok();
    });
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_EQ(got, want.messages);
    // Counts and spans of the topic table agree with the messages.
    uint64_t count = 0;
    for (const auto& t : (*rec)->topics()) count += t.message_count;
    EXPECT_EQ(count, want.messages.size());
    auto extras = ReadMcapExtras(path, {}, /*with_data=*/true);
    ASSERT_TRUE(extras.ok()) << extras.status().message();
    ASSERT_EQ(extras->attachments.size(), want.attachments.size());
    for (size_t i = 0; i < want.attachments.size(); ++i) {
      const auto& a = extras->attachments[i];
      const auto& b = want.attachments[i];
      EXPECT_EQ(std::tie(a.name, a.media_type, a.log_time_ns, a.create_time_ns, a.data_bytes,
                         a.data),
                std::tie(b.name, b.media_type, b.log_time_ns, b.create_time_ns, b.data_bytes,
                         b.data));
    }
    ASSERT_EQ(extras->metadata.size(), want.metadata.size());
    for (size_t i = 0; i < want.metadata.size(); ++i) {
      auto a = extras->metadata[i].entries;
      auto b = want.metadata[i].entries;
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      EXPECT_EQ(extras->metadata[i].name, want.metadata[i].name);
      EXPECT_EQ(a, b);
    }
    // Read for decoding: the suite's made-up encodings are named, with the topic.
    auto dec = OpenMcap(path);
    ASSERT_TRUE(dec.ok()) << dec.status().message();
    for (const auto& t : (*dec)->topics()) {
      if (t.encoding == "a/c") {
        EXPECT_EQ(t.undecodable, "topic example: message encoding 'a' (schema encoding 'c') is "
                                 "not supported (ros1, cdr, json, protobuf are)");
      } else if (t.encoding == "text/") {
        EXPECT_EQ(t.undecodable, "topic example: message encoding 'text' (no schema) is not "
                                 "supported (ros1, cdr, json, protobuf are)");
      } else {
        ADD_FAILURE() << "unexpected encoding " << t.encoding;
      }
    }
    if (!::testing::Test::HasFailure()) ++passed;
  }
  EXPECT_EQ(passed, 416);
}

}  // namespace
}  // namespace heed::recording
