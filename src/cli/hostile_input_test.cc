// Issue #22, crafted files against the heed binary: each case must end within a few seconds of
// CPU (ulimit -t: a bound that does not depend on the machine's load; the wall clock is bounded
// too, generously), under 1 GB of address space (ulimit -v; not under sanitizers, which
// reserve terabytes), with exit 2 and one line naming the file and the problem -- or succeed
// within its budget.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include "heed/recording/bag_writer.h"
#include "src/testing/bounded.h"
#include "src/testing/test_util.h"

namespace heed::cli {
namespace {

using heed::testing::RunResult;
using heed::testing::ScratchDir;

// heed with `args`: at most `cpu_seconds` of CPU, its address space capped at 1 GB.
RunResult RunHeedBounded(const std::string& args, int cpu_seconds) {
  const std::string cap = heed::testing::kCapAddressSpace ? "ulimit -v 1048576; " : "";
  const int wall = static_cast<int>(heed::testing::WallBound(cpu_seconds));
  return heed::testing::RunShell("bash -c '" + cap + "ulimit -t " + std::to_string(cpu_seconds) +
                                 "; exec timeout -s KILL " + std::to_string(wall) + " " +
                                 HEED_BINARY + " " + args + "'");
}

// A bag with one message of `data` on /t of type p/Root with `definition`.
std::string WriteBag(const ScratchDir& dir, const std::string& name, const std::string& definition,
                     const std::vector<uint8_t>& data) {
  const std::string path = dir.Sub(name);
  auto w = recording::BagWriter::Create(path);
  EXPECT_TRUE(w.ok()) << w.status().message();
  if (!w.ok()) return path;
  auto c = (*w)->AddConnection({"/t", "p/Root", "*", definition, "", false});
  EXPECT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE((*w)->Write(*c, 1'000'000'000, data).ok());
  EXPECT_TRUE((*w)->Close().ok());
  return path;
}

TEST(HostileInput, DefinitionOfThreeHundredThousandSectionsIsLinear) {
  ScratchDir dir;
  std::string def = "int32 x\n";
  for (int i = 0; i < 300000; ++i) def += "MSG: p/T" + std::to_string(i) + "\n";  // 4.8 MB
  const std::string bag = WriteBag(dir, "sections.bag", def, {7, 0, 0, 0});
  const RunResult r =
      RunHeedBounded("inspect -q " + bag + " --topic /t --jsonl " + dir.Sub("out.jsonl"), 10);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(heed::testing::ReadFile(dir.Sub("out.jsonl")).find("\"x\":7"), std::string::npos);
}

TEST(HostileInput, HundredThousandDeepChainIsRejectedQuickly) {
  ScratchDir dir;
  std::string def = "p/T1 next\n";
  for (int i = 1; i < 100000; ++i) {
    def += "MSG: p/T" + std::to_string(i) + "\np/T" + std::to_string(i + 1) + " next\n";
  }
  def += "MSG: p/T100000\nint32 end\n";
  const std::string bag = WriteBag(dir, "chain.bag", def, {0, 0, 0, 0});
  const RunResult r =
      RunHeedBounded("inspect -q " + bag + " --topic /t --jsonl " + dir.Sub("out.jsonl"), 10);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("types nested more than 100 deep"), std::string::npos) << r.output;
}

TEST(HostileInput, EmptyTypeFanOutEndsWithExit2) {
  ScratchDir dir;
  const std::string def =
      "E1[1000000] pad\n"
      "================================================================================\n"
      "MSG: p/E1\nE2[1000000] x\n"
      "================================================================================\n"
      "MSG: p/E2\n";
  const std::string bag = WriteBag(dir, "fanout.bag", def, {});
  const RunResult r =
      RunHeedBounded("inspect -q " + bag + " --topic /t --jsonl " + dir.Sub("out.jsonl"), 10);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("DecodeOptions::max_elements"), std::string::npos) << r.output;
  EXPECT_FALSE(std::ifstream(dir.Sub("out.jsonl")).good());  // nothing half-written
}

// A 50 MB topics.yaml (one long flow sequence) took > 4 GB; the cap refuses it unread.
TEST(HostileInput, FiftyMegabyteTopicMapIsRefusedByTheCap) {
  ScratchDir dir;
  {
    std::ofstream y(dir.Sub("topics.yaml"), std::ios::binary);
    y << "head: {topic: /h}\nobjects:\n  class_map: {";
    const std::string entry = "k0000000: car, ";
    for (size_t n = 0; n < (size_t{50} << 20) / entry.size(); ++n) y << entry;
    y << "}\n";
  }
  const std::string bag = WriteBag(dir, "any.bag", "int32 x\n", {0, 0, 0, 0});
  const RunResult r = RunHeedBounded("ingest -q " + bag + " --topics " + dir.Sub("topics.yaml") +
                                         " --out " + dir.Sub("drive"),
                                     10);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(dir.Sub("topics.yaml")), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("4194304-byte (4 MiB) cap"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace heed::cli
