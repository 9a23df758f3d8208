#include "heed/recording/bag.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>

#include "heed/recording/bag_writer.h"

namespace heed::recording {
namespace {

namespace fs = std::filesystem;

const std::string kBags = std::string(HEED_SOURCE_DIR) + "/../shared/data/rosbags/";
const std::string kReference =
    std::string(HEED_SOURCE_DIR) + "/tools/recording/bag_reference.py";

std::string Bag(const std::string& name) {
  const std::string p = kBags + name;
  EXPECT_TRUE(fs::exists(p)) << "missing test data " << p << " (see ../shared/data/README.md)";
  return p;
}

// Runs a command and returns its standard output (the test fails on a non-zero exit).
std::string RunCommand(const std::string& cmd) {
  std::string out;
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) {
    ADD_FAILURE() << "cannot run " << cmd;
    return out;
  }
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  const int rc = ::pclose(p);
  EXPECT_EQ(rc, 0) << cmd;
  return out;
}

std::string Python(const std::string& mode, const std::string& bag) {
  return RunCommand("/usr/bin/python3 " + kReference + " " + mode + " '" + bag + "'");
}

std::string Hex(std::span<const uint8_t> d) {
  static const char* k = "0123456789abcdef";
  std::string s(d.size() * 2, '0');
  for (size_t i = 0; i < d.size(); ++i) {
    s[2 * i] = k[d[i] >> 4];
    s[2 * i + 1] = k[d[i] & 15];
  }
  return s;
}

struct Msg {
  std::string topic;
  int64_t t = 0;
  std::string bytes;
  bool operator<(const Msg& o) const {
    return std::tie(t, topic, bytes) < std::tie(o.t, o.topic, o.bytes);
  }
  bool operator==(const Msg& o) const {
    return t == o.t && topic == o.topic && bytes == o.bytes;
  }
};

std::unique_ptr<Recording> OpenOk(const std::string& path, const BagReaderOptions& o = {}) {
  auto r = OpenRosBag(path, o);
  EXPECT_TRUE(r.ok()) << r.status().message();
  return r.ok() ? std::move(r).value() : nullptr;
}

Result<std::vector<Msg>> ReadAll(Recording& rec, const std::vector<bool>& selected = {}) {
  std::vector<Msg> out;
  auto s = rec.Read(selected, [&](const RawMessage& m) {
    out.push_back({rec.topics()[m.topic].name, m.log_time_ns,
                   std::string(reinterpret_cast<const char*>(m.data.data()), m.data.size())});
    return Status::Ok();
  });
  if (!s.ok()) return s.status();
  EXPECT_EQ(s->messages, out.size());
  return out;
}

std::vector<Msg> ReadAllOk(const std::string& path) {
  auto rec = OpenOk(path);
  if (!rec) return {};
  auto m = ReadAll(*rec);
  EXPECT_TRUE(m.ok()) << m.status().message();
  return m.ok() ? *m : std::vector<Msg>{};
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string TempPath(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("heed_bag_test_" + std::to_string(getpid()));
  fs::create_directories(dir);
  return (dir / name).string();
}

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

uint32_t Le32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}
void SetLe32(std::string* s, size_t at, uint32_t v) { std::memcpy(s->data() + at, &v, 4); }

// Top-level record positions of a bag file (starting with the bag header at 13).
std::vector<size_t> RecordStarts(const std::string& b) {
  std::vector<size_t> out;
  size_t p = 13;
  while (p + 8 <= b.size()) {
    out.push_back(p);
    const size_t hlen = Le32(b, p);
    if (p + 8 + hlen > b.size()) break;
    p += 8 + hlen + Le32(b, p + 4 + hlen);
  }
  return out;
}

TEST(RosBag, EveryBagMatchesPythonRosbag) {
  int bags = 0;
  for (const auto& e : fs::directory_iterator(kBags)) {
    if (e.path().extension() != ".bag") continue;
    ++bags;
    const std::string path = e.path().string();
    SCOPED_TRACE(path);
    auto rec = OpenOk(path);
    ASSERT_TRUE(rec);
    EXPECT_TRUE(rec->warnings().empty()) << rec->warnings()[0];
    const auto ref = nlohmann::json::parse(Python("info", path))["topics"];
    size_t with_messages = 0;
    uint64_t total = 0;
    for (const TopicInfo& t : rec->topics()) {
      EXPECT_EQ(t.format, WireFormat::kRos1);
      if (t.message_count == 0) {
        EXPECT_FALSE(ref.contains(t.name)) << t.name;
        continue;
      }
      ++with_messages;
      total += t.message_count;
      ASSERT_TRUE(ref.contains(t.name)) << t.name;
      const auto& r = ref[t.name];
      EXPECT_EQ(t.type, r["type"].get<std::string>()) << t.name;
      EXPECT_EQ(t.md5sum, r["md5sum"].get<std::string>()) << t.name;
      EXPECT_EQ(t.message_count, r["count"].get<uint64_t>()) << t.name;
      EXPECT_EQ(t.first_log_time_ns, r["first_ns"].get<int64_t>()) << t.name;
      EXPECT_EQ(t.last_log_time_ns, r["last_ns"].get<int64_t>()) << t.name;
      EXPECT_FALSE(t.definition.empty()) << t.name;
    }
    EXPECT_EQ(with_messages, ref.size());
    // Reading gives every counted message, in log-time order, per topic as counted.
    auto msgs = ReadAll(*rec);
    ASSERT_TRUE(msgs.ok()) << msgs.status().message();
    EXPECT_EQ(msgs->size(), total);
    EXPECT_TRUE(std::is_sorted(msgs->begin(), msgs->end(),
                               [](const Msg& a, const Msg& b) { return a.t < b.t; }));
    std::map<std::string, uint64_t> counts;
    for (const Msg& m : *msgs) ++counts[m.topic];
    for (const TopicInfo& t : rec->topics()) EXPECT_EQ(counts[t.name], t.message_count);
  }
  EXPECT_EQ(bags, 10) << "expected the 10 bags of " << kBags;
}

// The same messages, byte for byte, as python3-rosbag reads them (its order: by time within a
// connection only, so both are compared sorted).
std::vector<Msg> PythonMessages(const std::string& path) {
  std::vector<Msg> out;
  std::istringstream in(Python("messages", path));
  std::string topic, hex;
  int64_t t;
  while (in >> topic >> t >> hex) out.push_back({topic, t, hex});
  return out;
}

void ExpectSameAsPython(const std::string& path) {
  std::vector<Msg> ours = ReadAllOk(path);
  for (Msg& m : ours) {
    m.bytes = Hex(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(m.bytes.data()),
                                           m.bytes.size()));
  }
  std::vector<Msg> ref = PythonMessages(path);
  ASSERT_FALSE(ref.empty());
  std::sort(ours.begin(), ours.end());
  std::sort(ref.begin(), ref.end());
  EXPECT_TRUE(ours == ref) << path << ": " << ours.size() << " vs " << ref.size();
}

TEST(RosBag, MessagesByteForByteAsPythonRosbag) {
  ExpectSameAsPython(Bag("example.bag"));
  ExpectSameAsPython(Bag("robot_localization_test1.bag"));  // bz2
  ExpectSameAsPython(Bag("evo_tf_example.bag"));            // lz4
}

TEST(RosBag, NoneBz2Lz4GiveTheSameMessages) {
  const auto plain = ReadAllOk(Bag("example.bag"));
  EXPECT_EQ(plain.size(), 8647u);  // python3-rosbag's count, 9 topics
  EXPECT_TRUE(plain == ReadAllOk(Bag("example-bz2.bag")));
  EXPECT_TRUE(plain == ReadAllOk(Bag("example-lz4.bag")));
}

TEST(RosBag, UnsortedChunksComeInTimeOrder) {
  const auto msgs = ReadAllOk(Bag("example-unsorted-chunks.bag"));
  ASSERT_EQ(msgs.size(), 3u);
  // python3-rosbag gives them in file order (2 s, 3 s, 1 s); the merge in time order.
  EXPECT_EQ(msgs[0].t, 1000000000);
  EXPECT_EQ(msgs[1].t, 2000000000);
  EXPECT_EQ(msgs[2].t, 3000000000);
  EXPECT_EQ(msgs[0].bytes.substr(4), "1");
  EXPECT_EQ(msgs[2].bytes.substr(4), "3");
}

TEST(RosBag, NoMessagesIsEmptyButValid) {
  auto rec = OpenOk(Bag("no-messages.bag"));
  ASSERT_TRUE(rec);
  EXPECT_TRUE(rec->warnings().empty());
  for (const TopicInfo& t : rec->topics()) EXPECT_EQ(t.message_count, 0u);
  auto m = ReadAll(*rec);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_TRUE(m->empty());
}

TEST(RosBag, TopicSelectionAndSinkStop) {
  auto rec = OpenOk(Bag("example.bag"));
  ASSERT_TRUE(rec);
  const int tf = rec->FindTopic("/tf");
  ASSERT_GE(tf, 0);
  std::vector<bool> sel(rec->topics().size(), false);
  sel[tf] = true;
  auto m = ReadAll(*rec, sel);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->size(), 2688u);
  for (const Msg& x : *m) EXPECT_EQ(x.topic, "/tf");
  EXPECT_FALSE(ReadAll(*rec, std::vector<bool>(rec->topics().size() + 1, true)).ok());
  int seen = 0;
  auto s = rec->Read({}, [&](const RawMessage&) {
    return ++seen == 5 ? InvalidInput("enough") : Status::Ok();
  });
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().message(), "enough");
  EXPECT_EQ(seen, 5);
}

// A bag cut short at many offsets either fails naming the offset or (index lost) gives the
// messages before the cut with a warning; never a crash or a hang.
// min_partial: how many cuts must give some but not all messages (a bag of one compressed
// chunk gives all or none).
void CheckCuts(const std::string& src, int min_partial) {
  const std::string name = fs::path(src).filename().string();
  const std::string bytes = ReadFile(src);
  const auto full = ReadAllOk(src);
  ASSERT_FALSE(full.empty());
  // Messages as sorted (time, hash of topic and bytes): cheap to compare for every cut.
  auto keys = [](const std::vector<Msg>& msgs) {
    std::vector<std::pair<int64_t, size_t>> k;
    for (const Msg& m : msgs) k.emplace_back(m.t, std::hash<std::string>()(m.topic + m.bytes));
    std::sort(k.begin(), k.end());
    return k;
  };
  const auto full_keys = keys(full);
  std::vector<size_t> cuts;
  for (int i = 0; i < 50; ++i) cuts.push_back(bytes.size() * i / 50);
  const std::vector<size_t> records = RecordStarts(bytes);
  const size_t step = std::max<size_t>(1, records.size() / 60);  // at most ~60 records
  for (size_t i = 0; i < records.size(); i += (i < 3 ? 1 : step)) {
    for (int d : {-1, 0, 1, 5}) {
      if (static_cast<int64_t>(records[i]) + d > 0) cuts.push_back(records[i] + d);
    }
  }
  cuts.push_back(bytes.size() - 1);
  const std::string path = TempPath("cut_" + name);
  int errors = 0, scanned = 0, partial_reads = 0;
  for (size_t cut : cuts) {
    if (cut >= bytes.size()) continue;
    SCOPED_TRACE("cut at " + std::to_string(cut));
    WriteFile(path, bytes.substr(0, cut));
    auto rec = OpenRosBag(path);
    if (!rec.ok()) {
      ++errors;
      const std::string& m = rec.status().message();
      EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;
      EXPECT_TRUE(m.find("byte ") != std::string::npos || m.find("empty file") != std::string::npos)
          << m;
      continue;
    }
    ++scanned;
    ASSERT_FALSE((*rec)->warnings().empty());
    EXPECT_NE((*rec)->warnings()[0].find("read by scanning; cut at byte "), std::string::npos)
        << (*rec)->warnings()[0];
    auto got = ReadAll(**rec);
    ASSERT_TRUE(got.ok()) << got.status().message();
    uint64_t counted = 0;
    for (const TopicInfo& t : (*rec)->topics()) counted += t.message_count;
    EXPECT_EQ(got->size(), counted);
    EXPECT_LE(got->size(), full.size());
    if (!got->empty() && got->size() < full.size()) ++partial_reads;
    // Every message delivered is one of the bag's, unchanged.
    const auto got_keys = keys(*got);
    EXPECT_TRUE(std::includes(full_keys.begin(), full_keys.end(), got_keys.begin(),
                              got_keys.end()));
  }
  EXPECT_GT(errors, 0);  // cuts inside the bag header
  EXPECT_GT(scanned, 40);
  EXPECT_GE(partial_reads, min_partial);
}

BagWriteSummary CopyBag(const std::string& src, const std::string& dst,
                        const BagWriterOptions& o);

TEST(RosBag, CutShortNeverCrashes) {
  CheckCuts(Bag("example.bag"), 40);      // 1 chunk, uncompressed
  CheckCuts(Bag("example-lz4.bag"), 0);   // 1 chunk
  CheckCuts(Bag("example-bz2.bag"), 0);   // 1 chunk
  // Many lz4 chunks (written by BagWriter): a cut keeps the chunks before it.
  const std::string many = TempPath("many_lz4.bag");
  BagWriterOptions o;
  o.compression = "lz4";
  o.chunk_bytes = 32 * 1024;
  EXPECT_GT(CopyBag(Bag("example.bag"), many, o).chunks, 20u);
  CheckCuts(many, 40);
}

TEST(RosBag, CutUncompressedChunkGivesItsCompleteMessages) {
  // Cut example.bag in the middle of its first chunk: the messages whose records are whole
  // come out (as rosbag's reindex would give them).
  const std::string bytes = ReadFile(Bag("example.bag"));
  const size_t chunk = RecordStarts(bytes)[1];
  const std::string path = TempPath("cut_mid_chunk.bag");
  WriteFile(path, bytes.substr(0, chunk + 100000));
  auto rec = OpenOk(path);
  ASSERT_TRUE(rec);
  auto got = ReadAll(*rec);
  ASSERT_TRUE(got.ok());
  EXPECT_GT(got->size(), 100u);
  const auto full = ReadAllOk(Bag("example.bag"));
  // The first chunk is in time order: the delivered messages are the first ones.
  ASSERT_LE(got->size(), full.size());
  EXPECT_TRUE(std::equal(got->begin(), got->end(), full.begin()));
}

TEST(RosBag, ZeroIndexPosIsScanned) {
  std::string bytes = ReadFile(Bag("example-lz4.bag"));
  // index_pos is the first field of the bag header: op=..., index_pos=...
  const size_t at = bytes.find("index_pos=");
  ASSERT_NE(at, std::string::npos);
  std::memset(bytes.data() + at + 10, 0, 8);
  const std::string path = TempPath("unindexed.bag");
  WriteFile(path, bytes);
  auto rec = OpenOk(path);
  ASSERT_TRUE(rec);
  ASSERT_EQ(rec->warnings().size(), 1u);
  EXPECT_EQ(rec->warnings()[0], "no index (the bag was not closed): read by scanning");
  EXPECT_TRUE(ReadAllOk(path) == ReadAllOk(Bag("example-lz4.bag")));
  auto indexed = OpenOk(Bag("example-lz4.bag"));
  ASSERT_EQ(rec->topics().size(), indexed->topics().size());
  for (size_t i = 0; i < rec->topics().size(); ++i) {
    EXPECT_EQ(rec->topics()[i].name, indexed->topics()[i].name);
    EXPECT_EQ(rec->topics()[i].message_count, indexed->topics()[i].message_count);
    EXPECT_EQ(rec->topics()[i].first_log_time_ns, indexed->topics()[i].first_log_time_ns);
    EXPECT_EQ(rec->topics()[i].last_log_time_ns, indexed->topics()[i].last_log_time_ns);
  }
}

// Flips bytes in the middle of the first chunk's compressed data.
void CheckCorruptChunk(const std::string& name) {
  std::string bytes = ReadFile(Bag(name));
  const size_t chunk = RecordStarts(bytes)[1];
  const size_t data = chunk + 8 + Le32(bytes, chunk);
  const size_t len = Le32(bytes, data - 4);
  for (size_t i = 0; i < 16; ++i) bytes[data + len / 2 + i] ^= 0x5a;
  const std::string path = TempPath("corrupt_" + name);
  WriteFile(path, bytes);
  auto rec = OpenOk(path);
  ASSERT_TRUE(rec);
  auto got = ReadAll(*rec);
  ASSERT_FALSE(got.ok()) << name;
  EXPECT_NE(got.status().message().find(path + ": chunk 0 at byte " + std::to_string(chunk)),
            std::string::npos)
      << got.status().message();
}

TEST(RosBag, CorruptChunkNamesTheChunk) {
  CheckCorruptChunk("example-bz2.bag");
  CheckCorruptChunk("example-lz4.bag");
}

TEST(RosBag, UnknownCompressionIsNamed) {
  std::string bytes = ReadFile(Bag("example-lz4.bag"));
  const size_t at = bytes.find("compression=lz4");
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at + 12, 3, "zst");
  const std::string path = TempPath("zst.bag");
  WriteFile(path, bytes);
  auto rec = OpenRosBag(path);
  ASSERT_FALSE(rec.ok());
  EXPECT_NE(rec.status().message().find("chunk 0 at byte 4117: unknown compression 'zst'"),
            std::string::npos)
      << rec.status().message();
}

TEST(RosBag, HugeLengthFieldIsAnErrorNotAnAllocation_badarg) {
  const std::string orig = ReadFile(Bag("example.bag"));
  const size_t chunk = RecordStarts(orig)[1];
  const std::string path = TempPath("huge.bag");
  {
    std::string b = orig;  // the chunk's data length claims 2 GB
    SetLe32(&b, chunk + 4 + Le32(b, chunk), 0x80000000u);
    WriteFile(path, b);
    auto rec = OpenRosBag(path);
    ASSERT_FALSE(rec.ok());
    EXPECT_EQ(rec.status().message(),
              path + ": byte " + std::to_string(chunk) +
                  ": record data length 2147483648 exceeds the limit of 1073741824 bytes");
  }
  {
    std::string b = orig;  // the chunk's header length claims 2 GB
    SetLe32(&b, chunk, 0x80000000u);
    WriteFile(path, b);
    auto rec = OpenRosBag(path);
    ASSERT_FALSE(rec.ok());
    EXPECT_NE(rec.status().message().find("byte " + std::to_string(chunk) +
                                          ": record header length 2147483648"),
              std::string::npos)
        << rec.status().message();
  }
  {
    std::string b = orig;  // the same without an index: scanning meets it
    std::memset(b.data() + b.find("index_pos=") + 10, 0, 8);
    SetLe32(&b, chunk + 4 + Le32(b, chunk), 0x80000000u);
    WriteFile(path, b);
    EXPECT_FALSE(OpenRosBag(path).ok());
  }
  {
    // Within the file but over the caller's limit.
    BagReaderOptions o;
    o.max_record_bytes = 4096;
    auto rec = OpenRosBag(Bag("example.bag"), o);
    ASSERT_FALSE(rec.ok());
    EXPECT_NE(rec.status().message().find("exceeds the limit of 4096 bytes"), std::string::npos);
  }
}

TEST(RosBag, NotABag_badarg) {
  auto missing = OpenRosBag(TempPath("missing.bag"));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kIo);
  const std::string path = TempPath("text.bag");
  WriteFile(path, "hello\n");
  auto text = OpenRosBag(path);
  ASSERT_FALSE(text.ok());
  EXPECT_EQ(text.status().code(), ErrorCode::kInvalidInput);
  EXPECT_EQ(text.status().message(), path + ": byte 0: not a ROS bag (no \"#ROSBAG V2.0\" line)");
  WriteFile(path, "#ROSBAG V1.2\n");
  EXPECT_NE(OpenRosBag(path).status().message().find("version 1.2 is not supported"),
            std::string::npos);
  WriteFile(path, "");
  EXPECT_EQ(OpenRosBag(path).status().message(), path + ": empty file");
  BagReaderOptions o;
  o.max_record_bytes = 10;
  EXPECT_FALSE(o.Validate().empty());
  EXPECT_FALSE(OpenRosBag(Bag("example.bag"), o).ok());
}

// Copies a bag through BagWriter.
BagWriteSummary CopyBag(const std::string& src, const std::string& dst,
                        const BagWriterOptions& o) {
  auto rec = OpenOk(src);
  auto w = BagWriter::Create(dst, o);
  EXPECT_TRUE(w.ok()) << w.status().message();
  std::vector<uint32_t> conn;
  for (const TopicInfo& t : rec->topics()) {
    auto c = (*w)->AddConnection({t.name, t.type, t.md5sum, t.definition, "/heed", false});
    EXPECT_TRUE(c.ok());
    conn.push_back(*c);
  }
  auto s = rec->Read({}, [&](const RawMessage& m) {
    return (*w)->Write(conn[m.topic], m.log_time_ns, m.data);
  });
  EXPECT_TRUE(s.ok()) << s.status().message();
  auto sum = (*w)->Close();
  EXPECT_TRUE(sum.ok()) << sum.status().message();
  return sum.ok() ? *sum : BagWriteSummary{};
}

TEST(BagWriter, PythonRosbagReadsWhatItWrites) {
  for (const std::string compression : {"none", "lz4"}) {
    for (const std::string name : {"example.bag", "robot_localization_test1.bag"}) {
      SCOPED_TRACE(compression + " " + name);
      const std::string src = Bag(name);
      const std::string dst = TempPath("copy_" + compression + "_" + name);
      BagWriterOptions o;
      o.compression = compression;
      o.chunk_bytes = 64 * 1024;  // many chunks
      const BagWriteSummary sum = CopyBag(src, dst, o);
      EXPECT_GT(sum.chunks, 5u);
      EXPECT_EQ(sum.bytes, fs::file_size(dst));
      // python3-rosbag: the same topics, counts, spans and messages.
      EXPECT_EQ(nlohmann::json::parse(Python("info", dst)),
                nlohmann::json::parse(Python("info", src)));
      std::vector<Msg> a = PythonMessages(dst), b = PythonMessages(src);
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      EXPECT_EQ(a.size(), sum.messages);
      EXPECT_TRUE(a == b);
      const auto decoded = nlohmann::json::parse(Python("decode", dst));
      EXPECT_EQ(decoded["decoded"].get<uint64_t>(), sum.messages);
      // `rosbag info` reads it too.
      const std::string info = RunCommand("rosbag info '" + dst + "' 2>&1");
      EXPECT_TRUE(std::regex_search(
          info, std::regex("\nmessages: +" + std::to_string(sum.messages) + "\n")))
          << info;
      if (compression == "lz4") {
        EXPECT_NE(info.find("lz4"), std::string::npos) << info;
      }
      // And our reader gives back what it read.
      EXPECT_TRUE(ReadAllOk(dst) == ReadAllOk(src));
    }
  }
}

TEST(BagWriter, NothingHalfWrittenAndBadArgs_badarg) {
  const std::string path = TempPath("abandoned.bag");
  fs::remove(path);
  {
    auto w = BagWriter::Create(path);
    ASSERT_TRUE(w.ok());
    auto c = (*w)->AddConnection({"/a", "std_msgs/String", "*", "string data\n", "", false});
    ASSERT_TRUE(c.ok());
    const uint8_t d[5] = {1, 0, 0, 0, 'x'};
    EXPECT_TRUE((*w)->Write(*c, 1000, d).ok());
    EXPECT_FALSE((*w)->Write(*c, -1, d).ok());
    EXPECT_FALSE((*w)->Write(*c, (int64_t{1} << 32) * 1000000000, d).ok());
    EXPECT_FALSE((*w)->Write(*c + 1, 1000, d).ok());
    EXPECT_FALSE((*w)->AddConnection({"", "std_msgs/String", "*", "", "", false}).ok());
  }  // no Close()
  EXPECT_FALSE(fs::exists(path));
  EXPECT_TRUE(fs::is_empty(fs::path(path).parent_path()) ||
              !fs::exists(fs::path(path).parent_path() / ".abandoned.bag.partial"));
  BagWriterOptions o;
  o.compression = "bz2";
  EXPECT_FALSE(o.Validate().empty());
  EXPECT_FALSE(BagWriter::Create(path, o).ok());
  EXPECT_FALSE(BagWriter::Create("/nonexistent-dir/x.bag").ok());
}

TEST(BagWriter, ChunksAtEveryTimeOverlapMergeInOrder) {
  // Two connections written with interleaved, overlapping chunk time ranges (tiny chunks,
  // times going back and forth): the reader's merge still gives time order, ties in file order.
  const std::string path = TempPath("overlap.bag");
  BagWriterOptions o;
  o.chunk_bytes = 1024;
  auto w = BagWriter::Create(path, o);
  ASSERT_TRUE(w.ok());
  auto a = (*w)->AddConnection({"/a", "std_msgs/UInt32", "*", "uint32 data\n", "", false});
  auto b = (*w)->AddConnection({"/b", "std_msgs/UInt32", "*", "uint32 data\n", "", false});
  std::vector<std::pair<int64_t, uint32_t>> written;
  for (uint32_t i = 0; i < 3000; ++i) {
    const int64_t t = 1000000000 + static_cast<int64_t>((i * 7919) % 1000) * 1000000;
    const uint8_t d[4] = {static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8), 0, 0};
    ASSERT_TRUE((*w)->Write(i % 2 ? *b : *a, t, d).ok());
    written.emplace_back(t, i);
  }
  auto sum = (*w)->Close();
  ASSERT_TRUE(sum.ok());
  EXPECT_GT(sum->chunks, 50u);
  std::stable_sort(written.begin(), written.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  auto rec = OpenOk(path);
  ASSERT_TRUE(rec);
  size_t k = 0;
  auto s = rec->Read({}, [&](const RawMessage& m) {
    EXPECT_LT(k, written.size());
    if (k >= written.size()) return InvalidInput("too many");
    EXPECT_EQ(m.log_time_ns, written[k].first);
    EXPECT_EQ(m.data[0] | (m.data[1] << 8), static_cast<int>(written[k].second & 0xffff));
    ++k;
    return Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.status().message();
  EXPECT_EQ(k, written.size());
}

}  // namespace
}  // namespace heed::recording
