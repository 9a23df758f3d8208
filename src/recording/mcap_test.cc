// MCAP reader/writer tests against the node reference (tools/mcap/mcap_ref.mjs, @mcap/core):
// the real rosbag2 recordings, files @mcap/core writes (none / lz4 / zstd, with and without a
// summary, chunked and not), files heed writes, and damaged files (cut, corrupt, hostile).
#include "heed/recording/mcap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <set>
#include <tuple>

#include <fmt/format.h>

#include "heed/recording/mcap_writer.h"

namespace heed::recording {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kRos2 = std::string(HEED_SOURCE_DIR) + "/../shared/data/rosbags/ros2";
const std::string kRef = std::string(HEED_SOURCE_DIR) + "/tools/mcap/mcap_ref.mjs";

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("heed_mcap_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Runs the node reference; fails the test (returns "") when it fails.
std::string Node(const std::string& args) {
  const std::string cmd = "node " + kRef + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) {
    ADD_FAILURE() << "cannot run " << cmd;
    return "";
  }
  std::string out;
  char buf[65536];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int rc = pclose(p);
  if (rc != 0) {
    ADD_FAILURE() << cmd << " failed: " << out.substr(0, 2000);
    return "";
  }
  return out;
}

struct Msg {
  std::string topic;
  int64_t t = 0;
  std::string hex;
  bool operator==(const Msg& o) const {
    return std::tie(topic, t, hex) == std::tie(o.topic, o.t, o.hex);
  }
  bool operator<(const Msg& o) const {
    return std::tie(t, topic, hex) < std::tie(o.t, o.topic, o.hex);
  }
};

struct Ref {
  json topics;
  std::vector<Msg> messages;  // of ROS 2 (cdr/ros2msg) topics only, sorted
};

bool Decodable(const json& t) {
  return t["message_encoding"] == "cdr" && t["schema_encoding"] == "ros2msg";
}
bool ServiceEvent(const json& t) {
  const std::string topic = t["topic"], type = t["schema_name"];
  return (topic.size() > 15 && topic.substr(topic.size() - 15) == "/_service_event") ||
         (type.find("/srv/") != std::string::npos && type.size() > 6 &&
          type.substr(type.size() - 6) == "_Event");
}

Ref ToRef(const json& j) {
  Ref r;
  r.topics = j["topics"];
  std::set<std::string> ros;
  for (const auto& t : r.topics) {
    if (Decodable(t) && !ServiceEvent(t)) ros.insert(t["topic"].get<std::string>());
  }
  for (const auto& m : j["messages"]) {
    if (!ros.count(m["topic"].get<std::string>())) continue;
    r.messages.push_back({m["topic"], std::stoll(m["log_time"].get<std::string>()), m["data"]});
  }
  std::sort(r.messages.begin(), r.messages.end());
  return r;
}

std::string Quoted(const std::vector<std::string>& files) {
  std::string args;
  for (const auto& f : files) args += " '" + f + "'";
  return args;
}

Ref NodeDump(const std::vector<std::string>& files, bool stream) {
  const std::string out = Node((stream ? "dump --stream" : "dump") + Quoted(files));
  if (out.empty()) return {};
  return ToRef(json::parse(out));
}

// One node run for many files (each read alone by the stream reader).
std::vector<Ref> NodeDumpEach(const std::vector<std::string>& files) {
  const std::string out = Node("dump --stream --each" + Quoted(files));
  std::vector<Ref> refs;
  if (out.empty()) return refs;
  for (const auto& j : json::parse(out)) {
    EXPECT_FALSE(j.contains("error")) << j.dump();
    refs.push_back(j.contains("error") ? Ref{} : ToRef(j));
  }
  return refs;
}

std::string Hex(std::span<const uint8_t> d) {
  static const char* k = "0123456789abcdef";
  std::string s;
  s.reserve(d.size() * 2);
  for (uint8_t b : d) {
    s.push_back(k[b >> 4]);
    s.push_back(k[b & 15]);
  }
  return s;
}

// All ROS 2 messages heed reads, in its order; checks log times never go back.
Result<std::vector<Msg>> HeedRead(Recording& rec, const std::vector<bool>& selected = {}) {
  std::vector<Msg> out;
  int64_t last = INT64_MIN;
  bool ordered = true;
  std::vector<bool> ros2 = selected;  // by default the ROS 2 topics (the reference's)
  if (ros2.empty()) {
    for (const auto& t : rec.topics()) ros2.push_back(t.encoding == "cdr/ros2msg");
  }
  auto r = rec.Read(ros2, [&](const RawMessage& m) {
    out.push_back({rec.topics()[m.topic].name, m.log_time_ns, Hex(m.data)});
    ordered = ordered && m.log_time_ns >= last;
    last = m.log_time_ns;
    return Status::Ok();
  });
  if (!r.ok()) return r.status();
  EXPECT_TRUE(ordered) << rec.path() << ": messages not in log-time order";
  EXPECT_EQ(r->messages, out.size());
  return out;
}

// Topics (names, types, encodings, counts, spans) and messages equal the reference's.
void ExpectMatches(Recording& rec, const Ref& ref) {
  size_t expected_topics = 0;
  for (const auto& t : ref.topics) {
    if (ServiceEvent(t)) {
      EXPECT_EQ(rec.FindTopic(t["topic"]), -1) << "service-event channel listed: " << t["topic"];
      continue;
    }
    ++expected_topics;
    const int i = rec.FindTopic(t["topic"]);
    ASSERT_GE(i, 0) << rec.path() << ": topic " << t["topic"] << " missing";
    const TopicInfo& ti = rec.topics()[static_cast<size_t>(i)];
    // json / protobuf topics are named by the ros2msg definition heed synthesizes.
    if (Decodable(t)) {
      EXPECT_EQ(ti.type, t["schema_name"].get<std::string>()) << ti.name;
    }
    EXPECT_EQ(ti.encoding, t["message_encoding"].get<std::string>() + "/" +
                               t["schema_encoding"].get<std::string>())
        << ti.name;
    EXPECT_EQ(ti.message_count, t["count"].get<uint64_t>()) << ti.name;
    EXPECT_EQ(ti.first_log_time_ns, std::stoll(t["first"].get<std::string>())) << ti.name;
    EXPECT_EQ(ti.last_log_time_ns, std::stoll(t["last"].get<std::string>())) << ti.name;
  }
  EXPECT_EQ(rec.topics().size(), expected_topics) << rec.path();
  auto got = HeedRead(rec);
  ASSERT_TRUE(got.ok()) << got.status().message();
  std::vector<Msg> sorted = *got;
  std::sort(sorted.begin(), sorted.end());
  ASSERT_EQ(sorted.size(), ref.messages.size()) << rec.path();
  EXPECT_TRUE(sorted == ref.messages) << rec.path() << ": message bytes or times differ";
}

std::vector<std::string> McapFilesOf(const std::string& path) {
  std::vector<std::string> files;
  if (fs::is_directory(path)) {
    for (const auto& e : fs::directory_iterator(path)) {
      if (e.path().extension() == ".mcap") files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
  } else {
    files.push_back(path);
  }
  return files;
}

std::string ReadFile(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
void WriteFile(const std::string& p, const std::string& content) {
  std::ofstream(p, std::ios::binary) << content;
}

TEST(McapRealData, EveryRosbag2RecordingMatchesTheNodeReference) {
  ASSERT_TRUE(fs::is_directory(kRos2)) << kRos2 << " missing (see /work/shared/data/README.md)";
  std::vector<std::string> paths;
  for (const auto& e : fs::directory_iterator(kRos2)) {
    if (e.is_directory() || e.path().extension() == ".mcap") paths.push_back(e.path().string());
  }
  std::sort(paths.begin(), paths.end());
  ASSERT_GE(paths.size(), 6u);
  for (const std::string& p : paths) {
    SCOPED_TRACE(p);
    auto rec = OpenMcap(p);
    ASSERT_TRUE(rec.ok()) << rec.status().message();
    ExpectMatches(**rec, NodeDump(McapFilesOf(p), false));
    for (const auto& w : (*rec)->warnings()) {
      EXPECT_NE(w.find("service-event"), std::string::npos) << "unexpected warning: " << w;
    }
  }
}

TEST(McapRealData, ServiceEventChannelsAreSkipped) {
  auto rec = OpenMcap(kRos2 + "/bag_with_topics_and_service_events");
  ASSERT_TRUE(rec.ok()) << rec.status().message();
  std::vector<std::string> names;
  for (const auto& t : (*rec)->topics()) names.push_back(t.name);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"/events/write_split", "/test_topic1",
                                             "/test_topic2"}));
  ASSERT_EQ((*rec)->warnings().size(), 1u);
  EXPECT_NE((*rec)->warnings()[0].find("/test_service1/_service_event"), std::string::npos);
  auto msgs = HeedRead(**rec);
  ASSERT_TRUE(msgs.ok());
  EXPECT_EQ(msgs->size(), 2u);
}

// How a file is written. The node reference reads files with a summary and chunks with
// McapIndexedReader, others with McapStreamReader (the indexed reader sees only chunks).
struct Variant {
  std::string compression;
  bool chunked, summary;
};
const Variant kVariants[] = {{"none", true, true},  {"lz4", true, true},  {"zstd", true, true},
                             {"none", true, false}, {"lz4", true, false}, {"zstd", true, false},
                             {"none", false, true}, {"none", false, false}};
std::string Name(const Variant& v) {
  return v.compression + (v.chunked ? "_chunked" : "_unchunked") +
         (v.summary ? "_summary" : "_nosummary");
}

std::string NodeWrite(const fs::path& dir, const Variant& v) {
  const std::string out = (dir / (Name(v) + ".mcap")).string();
  Node(fmt::format("write '{}' --compression {} --chunked {} --summary {} --chunk-size 4096", out,
                   v.compression, v.chunked ? 1 : 0, v.summary ? 1 : 0));
  return out;
}

TEST(McapNodeWritten, EveryVariantReadsTheSameMessages) {
  const fs::path dir = TempDir("node_written");
  for (const Variant& v : kVariants) {
    SCOPED_TRACE(Name(v));
    const std::string f = NodeWrite(dir, v);
    auto rec = OpenMcap(f);
    ASSERT_TRUE(rec.ok()) << rec.status().message();
    EXPECT_TRUE((*rec)->warnings().empty()) << (*rec)->warnings()[0];
    const Ref ref = NodeDump({f}, !v.summary || !v.chunked);
    EXPECT_EQ(ref.messages.size(), 600u);  // 400 /sample + 200 /chatter
    ExpectMatches(**rec, ref);
    // The json channel is listed with its encodings and read as CDR under the definition
    // synthesized from its JSON Schema ({"type":"object"}: no fields).
    const int json_topic = (*rec)->FindTopic("/json_status");
    ASSERT_GE(json_topic, 0);
    const TopicInfo& jt = (*rec)->topics()[json_topic];
    EXPECT_EQ(jt.encoding, "json/jsonschema");
    EXPECT_EQ(jt.type, "json/Status");
    EXPECT_EQ(jt.undecodable, "");
    std::vector<bool> sel((*rec)->topics().size(), false);
    sel[static_cast<size_t>(json_topic)] = true;
    int json_messages = 0;
    auto r = (*rec)->Read(sel, [&](const RawMessage& m) {
      EXPECT_EQ(m.data.size(), 4u);  // the CDR header of an empty message
      EXPECT_EQ(m.sequence % 50, 0u);
      ++json_messages;
      return Status::Ok();
    });
    ASSERT_TRUE(r.ok()) << r.status().message();
    EXPECT_EQ(json_messages, 8);
    // One topic alone: only its messages, still in order.
    std::vector<bool> one((*rec)->topics().size(), false);
    one[static_cast<size_t>((*rec)->FindTopic("/chatter"))] = true;
    auto chatter = HeedRead(**rec, one);
    ASSERT_TRUE(chatter.ok());
    EXPECT_EQ(chatter->size(), 200u);
  }
}

// heed's writer: what @mcap/core reads back equals what was written, and heed reads it too.
TEST(McapWriter, NodeReferenceReadsWhatHeedWrites) {
  const fs::path dir = TempDir("heed_written");
  for (const Variant& v : kVariants) {
    SCOPED_TRACE(Name(v));
    McapWriterOptions o;
    o.compression = v.compression == "none" ? "" : v.compression;
    o.chunked = v.chunked;
    o.summary = v.summary;
    o.chunk_bytes = 2000;
    const std::string f = (dir / (Name(v) + ".mcap")).string();
    auto w = McapWriter::Create(f, o);
    ASSERT_TRUE(w.ok()) << w.status().message();
    auto s1 = (*w)->AddSchema("std_msgs/msg/String", "string data\n");
    auto s2 = (*w)->AddSchema("std_msgs/msg/Float64", "float64 data\n");
    ASSERT_TRUE(s1.ok() && s2.ok());
    auto a = (*w)->AddChannel("/text", *s1);
    auto b = (*w)->AddChannel("/value", *s2);
    ASSERT_TRUE(a.ok() && b.ok());
    std::vector<Msg> written;
    for (int i = 0; i < 300; ++i) {
      const std::string text = "message " + std::to_string(i);
      std::vector<uint8_t> d = {0, 1, 0, 0};
      const uint32_t len = static_cast<uint32_t>(text.size() + 1);
      d.insert(d.end(), reinterpret_cast<const uint8_t*>(&len),
               reinterpret_cast<const uint8_t*>(&len) + 4);
      d.insert(d.end(), text.begin(), text.end());
      d.push_back(0);
      const int64_t t = 1000000000 + int64_t{i} * 5000000 + (i % 10 == 3 ? -7000000 : 0);
      const Status ws = (*w)->Write(*a, t, d);
      ASSERT_TRUE(ws.ok()) << ws.message();
      written.push_back({"/text", t, Hex(d)});
      if (i % 3 == 0) {
        std::vector<uint8_t> f64 = {0, 1, 0, 0, 0, 0, 0, 0};
        const double x = i * 0.5;
        f64.insert(f64.end(), reinterpret_cast<const uint8_t*>(&x),
                   reinterpret_cast<const uint8_t*>(&x) + 8);
        ASSERT_TRUE((*w)->Write(*b, t + 1, f64).ok());
        written.push_back({"/value", t + 1, Hex(f64)});
      }
    }
    auto closed = (*w)->Close();
    ASSERT_TRUE(closed.ok()) << closed.status().message();
    EXPECT_EQ(closed->messages, written.size());
    EXPECT_EQ(closed->chunks > 1, v.chunked);
    std::sort(written.begin(), written.end());
    const Ref ref = NodeDump({f}, !v.summary || !v.chunked);
    EXPECT_TRUE(ref.messages == written) << "the node reference reads other messages";
    auto rec = OpenMcap(f);
    ASSERT_TRUE(rec.ok()) << rec.status().message();
    ExpectMatches(**rec, ref);
  }
  // Nothing is left behind by a writer that is not closed.
  {
    auto w = McapWriter::Create((dir / "unclosed.mcap").string(), {});
    ASSERT_TRUE(w.ok());
  }
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find("unclosed"), std::string::npos) << e.path();
  }
  McapWriterOptions bad;
  bad.compression = "bz2";
  EXPECT_NE(bad.Validate().find("bz2"), std::string::npos);
}

// Heed-written files with known time ranges, for the folder tests.
std::string WriteRange(const fs::path& p, int64_t t0, int n) {
  auto w = McapWriter::Create(p.string(), {});
  EXPECT_TRUE(w.ok());
  const uint16_t s = *(*w)->AddSchema("std_msgs/msg/UInt32", "uint32 data\n");
  const uint16_t c = *(*w)->AddChannel("/count", s);
  for (int i = 0; i < n; ++i) {
    std::vector<uint8_t> d = {0, 1, 0, 0, static_cast<uint8_t>(i), 0, 0, 0};
    EXPECT_TRUE((*w)->Write(c, t0 + i * 1000, d).ok());
  }
  EXPECT_TRUE((*w)->Close().ok());
  return p.string();
}

TEST(McapFolders, SplitFilesReadAsOneRecordingInTimeOrder) {
  const fs::path dir = TempDir("folder");
  // Names sort against time: the later file first.
  WriteRange(dir / "a_late.mcap", 5000000, 40);
  WriteRange(dir / "b_early.mcap", 1000000, 30);
  auto rec = OpenMcap(dir.string());
  ASSERT_TRUE(rec.ok()) << rec.status().message();
  ASSERT_EQ((*rec)->topics().size(), 1u);
  EXPECT_EQ((*rec)->topics()[0].message_count, 70u);
  EXPECT_EQ((*rec)->topics()[0].first_log_time_ns, 1000000);
  EXPECT_EQ((*rec)->topics()[0].last_log_time_ns, 5000000 + 39 * 1000);
  auto msgs = HeedRead(**rec);  // checks the order
  ASSERT_TRUE(msgs.ok());
  EXPECT_EQ(msgs->size(), 70u);
  // As a rosbag2 folder: metadata.yaml names the files; a wrong count there is a warning.
  WriteFile((dir / "metadata.yaml").string(),
            "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"
            "  relative_file_paths:\n    - b_early.mcap\n    - a_late.mcap\n"
            "  topics_with_message_count:\n    - topic_metadata:\n        name: /count\n"
            "        type: std_msgs/msg/UInt32\n      message_count: 71\n");
  rec = OpenMcap(dir.string());
  ASSERT_TRUE(rec.ok()) << rec.status().message();
  EXPECT_EQ((*rec)->topics()[0].message_count, 70u);
  ASSERT_EQ((*rec)->warnings().size(), 1u);
  EXPECT_NE((*rec)->warnings()[0].find("71"), std::string::npos);
  WriteFile((dir / "metadata.yaml").string(),
            "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
            "  relative_file_paths: [x.db3]\n");
  rec = OpenMcap(dir.string());
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("sqlite3"), std::string::npos);
  WriteFile((dir / "metadata.yaml").string(),
            "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
            "  relative_file_paths: [missing_0.mcap]\n");
  rec = OpenMcap(dir.string());
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("missing_0.mcap"), std::string::npos);
}

// Reads everything; returns the error, or "" and the messages.
std::string TryRead(const std::string& f, std::vector<Msg>* msgs, std::vector<std::string>* warn,
                    const McapReaderOptions& o = {}) {
  auto rec = OpenMcap(f, o);
  if (!rec.ok()) return rec.status().message();
  *warn = (*rec)->warnings();
  auto m = HeedRead(**rec);
  if (!m.ok()) return m.status().message();
  *msgs = std::move(*m);
  std::sort(msgs->begin(), msgs->end());
  return "";
}

// Writes `bytes` as dir/name and returns the error of reading it whole ("" when none).
std::string ReadError(const fs::path& dir, const std::string& name, const std::string& bytes,
                      const McapReaderOptions& o = {}) {
  const std::string f = (dir / name).string();
  WriteFile(f, bytes);
  std::vector<Msg> msgs;
  std::vector<std::string> warn;
  return TryRead(f, &msgs, &warn, o);
}

// A file cut at many offsets: a cut file has no footer and is scanned; the messages before the
// cut are delivered with a warning naming the offset (a recorder stopped by a power loss leaves
// such a file, and its complete chunks are CRC-checked). The messages are exactly those the
// node stream reader gets from the same bytes. A cut before the Header record ends is an error.
TEST(McapDamaged, CutAtManyOffsets) {
  const fs::path dir = TempDir("cut");
  for (const Variant& v : {Variant{"zstd", true, true}, Variant{"none", false, false}}) {
    SCOPED_TRACE(Name(v));
    const std::string whole = ReadFile(NodeWrite(dir, v));
    ASSERT_GT(whole.size(), 1000u);
    std::vector<size_t> cuts = {1, 7, 8, 9, 16, 20, 30, whole.size() - 1, whole.size() - 8,
                                whole.size() - 9};
    for (size_t c = 37; c < whole.size(); c += whole.size() / 29) cuts.push_back(c);
    std::vector<std::string> readable;  // by heed: compared with the node stream reader
    std::vector<std::vector<Msg>> got;
    size_t inside_record = 0;
    for (size_t cut : cuts) {
      SCOPED_TRACE(cut);
      const std::string f = (dir / ("cut_" + std::to_string(cut) + ".mcap")).string();
      WriteFile(f, whole.substr(0, cut));
      std::vector<Msg> msgs;
      std::vector<std::string> warn;
      const std::string err = TryRead(f, &msgs, &warn);
      if (!err.empty()) {
        EXPECT_NE(err.find(f), std::string::npos) << err;
        EXPECT_NE(err.find("byte"), std::string::npos) << err;
        EXPECT_LT(cut, 60u) << "only a cut inside the magic or the Header is an error: " << err;
        continue;
      }
      ASSERT_FALSE(warn.empty());
      EXPECT_NE(warn[0].find("no footer"), std::string::npos) << warn[0];
      if (warn.size() > 1) {  // cut inside a record (not at a record boundary)
        ++inside_record;
        EXPECT_NE(warn[1].find("file ends at byte " + std::to_string(cut)), std::string::npos)
            << warn[1];
      }
      readable.push_back(f);
      got.push_back(std::move(msgs));
    }
    const std::vector<Ref> refs = NodeDumpEach(readable);
    ASSERT_EQ(refs.size(), readable.size());
    for (size_t i = 0; i < refs.size(); ++i) {
      EXPECT_TRUE(got[i] == refs[i].messages) << readable[i] << ": heed " << got[i].size()
                                              << " messages, node " << refs[i].messages.size();
    }
    EXPECT_GT(readable.size(), cuts.size() - 8);
    EXPECT_GT(inside_record, cuts.size() / 2);
  }
}

// Offset of the first Chunk record (after the magic and the Header of a @mcap/core file).
size_t FirstChunk(const std::string& s) {
  uint64_t header_len;
  std::memcpy(&header_len, s.data() + 9, 8);
  const size_t at = 8 + 9 + header_len;
  EXPECT_EQ(static_cast<uint8_t>(s[at]), 0x06);
  return at;
}

TEST(McapDamaged, CorruptChunkIsNamed) {
  const fs::path dir = TempDir("corrupt");
  for (const Variant& v : {Variant{"none", true, true}, Variant{"zstd", true, true},
                           Variant{"lz4", true, false}}) {
    SCOPED_TRACE(Name(v));
    std::string s = ReadFile(NodeWrite(dir, v));
    const size_t chunk = FirstChunk(s);
    s[chunk + 120] = static_cast<char>(s[chunk + 120] ^ 0x5a);
    const std::string f = (dir / "corrupt.mcap").string();
    const std::string err = ReadError(dir, "corrupt.mcap", s);
    ASSERT_FALSE(err.empty());
    EXPECT_NE(err.find(f + ": byte " + std::to_string(chunk)), std::string::npos) << err;
    EXPECT_NE(err.find("chunk at byte " + std::to_string(chunk)), std::string::npos) << err;
    if (v.compression == "none") {
      EXPECT_NE(err.find("CRC"), std::string::npos) << err;
    }
    // Without CRC checks an uncompressed chunk's bad byte goes unseen (the option works).
    McapReaderOptions no_crc;
    no_crc.check_crc = false;
    if (v.compression == "none") {
      EXPECT_EQ(ReadError(dir, "corrupt.mcap", s, no_crc), "");
    }
  }
}

// Bytes flipped anywhere (records, lengths, indexes, summary, footer): each read ends — with
// the messages or with one error naming the file — never a crash or a hang (run under ASan).
TEST(McapDamaged, FlippedBytesAnywhereGiveAnErrorOrTheMessages) {
  const fs::path dir = TempDir("flipped");
  for (const Variant& v : {Variant{"none", true, true}, Variant{"zstd", true, false},
                           Variant{"none", false, true}}) {
    SCOPED_TRACE(Name(v));
    const std::string whole = ReadFile(NodeWrite(dir, v));
    size_t errors = 0, tries = 0;
    for (size_t at = 0; at < whole.size(); at += whole.size() / 150 + 1) {
      for (const uint8_t mask : {uint8_t{0x01}, uint8_t{0x80}, uint8_t{0xff}}) {
        std::string s = whole;
        s[at] = static_cast<char>(s[at] ^ mask);
        const std::string err = ReadError(dir, "flipped.mcap", s);
        ++tries;
        if (err.empty()) continue;
        ++errors;
        EXPECT_EQ(err.find((dir / "flipped.mcap").string()), 0u) << err;
        EXPECT_EQ(err.find('\n'), std::string::npos) << err;
      }
    }
    EXPECT_GT(errors, 0u);
    // A scan checks the data section's CRC (every byte before DataEnd); the indexed read
    // checks the summary's and the chunks' CRCs, not the message indexes nor the padding.
    if (v.summary && v.chunked) {
      EXPECT_LT(errors, tries);
    }
  }
}

TEST(McapDamaged, UnknownCompressionIsNamed) {
  const fs::path dir = TempDir("compression");
  for (const bool summary : {false, true}) {
    std::string s = ReadFile(NodeWrite(dir, {"lz4", true, summary}));
    // Every "lz4" string (chunks and chunk indexes) becomes "xz9".
    const std::string from("\x03\0\0\0lz4", 7), to("\x03\0\0\0xz9", 7);
    for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + 1)) {
      s.replace(at, from.size(), to);
    }
    if (summary) std::memset(s.data() + s.size() - 12, 0, 4);  // summary CRC 0: unchecked
    const std::string err = ReadError(dir, "xz9.mcap", s);
    EXPECT_NE(err.find("unknown compression 'xz9'"), std::string::npos) << err;
    EXPECT_NE(err.find("byte " + std::to_string(FirstChunk(s))), std::string::npos) << err;
  }
}

TEST(McapDamaged, HugeLengthFieldIsAnErrorNotAnAllocation) {
  const fs::path dir = TempDir("huge");
  const uint64_t huge = 2ull << 30;
  // A closed file without summary: the scan meets the Message record's 2 GB length.
  {
    std::string s = ReadFile(NodeWrite(dir, {"none", false, false}));
    uint64_t header_len;
    std::memcpy(&header_len, s.data() + 9, 8);
    size_t at = 8 + 9 + header_len;
    while (static_cast<uint8_t>(s[at]) != 0x05) {
      uint64_t len;
      std::memcpy(&len, s.data() + at + 1, 8);
      at += 9 + len;
    }
    std::memcpy(s.data() + at + 1, &huge, 8);
    std::string err = ReadError(dir, "huge_message.mcap", s);
    EXPECT_NE(err.find("byte " + std::to_string(at)), std::string::npos) << err;
    EXPECT_NE(err.find("2147483648"), std::string::npos) << err;
    // Cut short too (no footer): beyond max_record_bytes it is still an error, not a cut.
    err = ReadError(dir, "huge_message_cut.mcap", s.substr(0, s.size() - 100));
    EXPECT_NE(err.find("byte " + std::to_string(at)), std::string::npos) << err;
    EXPECT_NE(err.find("max_record_bytes"), std::string::npos) << err;
  }
  // An indexed file: the chunk's own length disagrees with its index.
  {
    std::string s = ReadFile(NodeWrite(dir, {"zstd", true, true}));
    const size_t chunk = FirstChunk(s);
    std::memcpy(s.data() + chunk + 1, &huge, 8);
    const std::string err = ReadError(dir, "huge_chunk.mcap", s);
    EXPECT_NE(err.find("byte " + std::to_string(chunk)), std::string::npos) << err;
    EXPECT_NE(err.find("2147483648"), std::string::npos) << err;
    // A small max_record_bytes refuses the (4 KiB) chunks themselves.
    McapReaderOptions small;
    small.max_record_bytes = 1024;
    EXPECT_NE(ReadError(dir, "small.mcap", ReadFile(NodeWrite(dir, {"zstd", true, true})), small)
                  .find("max_record_bytes"),
              std::string::npos);
  }
}

TEST(McapDamaged, EmptyAndForeignFiles) {
  const fs::path dir = TempDir("empty");
  const std::string empty = (dir / "empty.mcap").string();
  WriteFile(empty, "");
  auto rec = OpenMcap(empty);
  ASSERT_FALSE(rec.ok());
  EXPECT_EQ(rec.status().message(), empty + ": empty file (not an MCAP recording)");
  const std::string text = (dir / "text.mcap").string();
  WriteFile(text, "#ROSBAG V2.0\nnot mcap at all");
  rec = OpenMcap(text);
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("not an MCAP file"), std::string::npos);
  rec = OpenMcap((dir / "missing.mcap").string());
  ASSERT_FALSE(rec.ok());
  EXPECT_EQ(rec.status().code(), ErrorCode::kIo);
  EXPECT_FALSE(OpenMcap(dir.string()).ok());  // a folder without .mcap files
  McapReaderOptions bad;
  bad.max_record_bytes = 10;
  EXPECT_FALSE(bad.Validate().empty());
}

}  // namespace
}  // namespace heed::recording
