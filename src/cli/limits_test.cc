// The limit flags (heed/cli/limits.h): each fills its options field, the defaults are the
// structs' own and appear in --help, and out-of-range values are command-line errors.
#include "heed/cli/limits.h"

#include <gtest/gtest.h>

#include <filesystem>

#include <string>
#include <vector>

#include "src/testing/test_util.h"

namespace heed::cli {
namespace {

// Parses `args` (after the subcommand name) into fresh limits; returns "" or CLI11's error.
std::string Parse(const std::vector<std::string>& args, RecordingLimits* limits,
                  std::vector<std::string>* hosts = nullptr) {
  CLI::App app("heed");
  CLI::App* sub = app.add_subcommand("inspect", "");
  AddRecordingLimitFlags(sub, limits);
  std::vector<std::string> ignored;
  AddAllowedHostFlag(sub, hosts ? hosts : &ignored);
  std::vector<std::string> argv = {"inspect"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<std::string> reversed(argv.rbegin(), argv.rend());
  try {
    app.parse(reversed);
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

TEST(LimitFlags, WithoutFlagsTheStructDefaultsStay) {
  RecordingLimits limits;
  ASSERT_EQ(Parse({}, &limits), "");
  const RecordingLimits defaults;
  EXPECT_EQ(limits.mcap.max_held_chunk_bytes, defaults.mcap.max_held_chunk_bytes);
  EXPECT_EQ(limits.mcap.max_held_chunk_bytes, uint64_t{1} << 30);
  EXPECT_EQ(limits.mcap.max_record_bytes, uint64_t{1} << 30);
  EXPECT_EQ(limits.bag.max_record_bytes, uint64_t{1} << 30);
  EXPECT_EQ(limits.decode.max_elements, uint64_t{1} << 22);
}

TEST(LimitFlags, EachFlagFillsItsField) {
  RecordingLimits limits;
  std::vector<std::string> hosts;
  ASSERT_EQ(Parse({"--max-chunk-mib", "64", "--max-record-mib", "2", "--max-message-elements",
                   "1000", "--allowed-host", "car.local", "--allowed-host", "10.0.0.7.nip.io"},
                  &limits, &hosts),
            "");
  EXPECT_EQ(limits.mcap.max_held_chunk_bytes, uint64_t{64} << 20);
  EXPECT_EQ(limits.mcap.max_record_bytes, uint64_t{2} << 20);
  EXPECT_EQ(limits.bag.max_record_bytes, uint64_t{2} << 20);
  EXPECT_EQ(limits.decode.max_elements, 1000u);
  EXPECT_EQ(hosts, (std::vector<std::string>{"car.local", "10.0.0.7.nip.io"}));
  EXPECT_EQ(limits.mcap.Validate(), "");
  EXPECT_EQ(limits.bag.Validate(), "");
  EXPECT_EQ(limits.decode.Validate(), "");
}

TEST(LimitFlags, OutOfRangeValuesAreCommandLineErrors_badarg) {
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--max-chunk-mib", "0"}, {"--max-chunk-mib", "-3"},
        {"--max-chunk-mib", "lots"}, {"--max-record-mib", "0"},
        {"--max-message-elements", "0"}, {"--max-chunk-mib", "2000000"}}) {
    RecordingLimits limits;
    const std::string err = Parse(args, &limits);
    EXPECT_FALSE(err.empty()) << args[0] << " " << args[1];
    EXPECT_EQ(limits.mcap.max_held_chunk_bytes, uint64_t{1} << 30);  // untouched
  }
}

TEST(LimitFlags, HelpShowsTheDefaults) {
  CLI::App app("heed");
  CLI::App* sub = app.add_subcommand("ingest", "");
  RecordingLimits limits;
  std::vector<std::string> hosts;
  AddRecordingLimitFlags(sub, &limits);
  AddAllowedHostFlag(sub, &hosts);
  const std::string help = sub->help();
  for (const char* s : {"--max-chunk-mib", "1024", "--max-record-mib", "--max-message-elements",
                        "4194304", "--allowed-host"}) {
    EXPECT_NE(help.find(s), std::string::npos) << s << "\n" << help;
  }
}

// End to end: `heed inspect` obeys the flags. A simulated MCAP drive decodes with the default
// limits; --max-message-elements 3 refuses its first message, naming the topic and message.
TEST(LimitFlagsCli, InspectObeysMessageElementLimit) {
  heed::testing::ScratchDir dir;
  auto r = heed::testing::RunHeed("simulate -q --seed 2 --format mcap --out " + dir.Sub("s"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string mcap = dir.Sub("s/drive_A.mcap");
  r = heed::testing::RunHeed("inspect -q " + mcap + " --topic /perception/tracks --jsonl " +
                             dir.Sub("ok.jsonl"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = heed::testing::RunHeed("inspect -q " + mcap + " --max-message-elements 3 --jsonl " +
                             dir.Sub("bad.jsonl"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("message 0"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir.Sub("bad.jsonl")));
}

// analyze, ingest and monitor pass --max-chunk-mib to the reader (through the pipeline): a
// simulated MCAP study whose chunks need more than 1 MiB is refused, naming the flag.
TEST(LimitFlagsCli, AnalyzeIngestMonitorPassTheChunkBudget) {
  heed::testing::ScratchDir dir;
  auto r = heed::testing::RunHeed("simulate -q --seed 2 --format mcap --out " + dir.Sub("s"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string mcap = dir.Sub("s/drive_A.mcap"), topics = dir.Sub("s/topics.yaml");
  for (const std::string& cmd :
       {"analyze -q " + mcap + " --topics " + topics + " --out " + dir.Sub("a"),
        "ingest -q " + mcap + " --topics " + topics + " --out " + dir.Sub("i"),
        "monitor -q " + mcap + " --topics " + topics + " --events " + dir.Sub("e.csv")}) {
    SCOPED_TRACE(cmd);
    r = heed::testing::RunHeed(cmd + " --max-chunk-mib 1");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("--max-chunk-mib"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.Sub("a")));
  EXPECT_FALSE(std::filesystem::exists(dir.Sub("i")));
  EXPECT_FALSE(std::filesystem::exists(dir.Sub("e.csv")));
  r = heed::testing::RunHeed("analyze -q " + mcap + " --topics " + topics + " --out " +
                             dir.Sub("a"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

}  // namespace
}  // namespace heed::cli
