#include "heed/core/config_file.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "heed/io/drive_folder.h"
#include "heed/io/model_json.h"
#include "heed/tracking/config.h"
#include "src/testing/bounded.h"
#include "src/testing/test_util.h"

namespace heed {
namespace {

using heed::testing::ScratchDir;

TEST(ConfigFile, ReadsAFileWithinTheCap) {
  ScratchDir dir;
  const std::string p = dir.Write("a.yaml", "vehicle: {}\n");
  auto t = ReadConfigFile(p, "tracker config", ConfigSyntax::kYaml);
  ASSERT_TRUE(t.ok()) << t.status().message();
  EXPECT_EQ(*t, "vehicle: {}\n");
  ConfigFileOptions o;
  o.max_yaml_bytes = 12;  // exactly the size
  EXPECT_TRUE(ReadConfigFile(p, "tracker config", ConfigSyntax::kYaml, o).ok());
}

TEST(ConfigFile, OverTheCapNamesTheFileAndTheCap_badarg) {
  ScratchDir dir;
  const std::string p = dir.Write("big.yaml", std::string(100, 'x'));
  ConfigFileOptions o;
  o.max_yaml_bytes = 99;
  auto t = ReadConfigFile(p, "topic map", ConfigSyntax::kYaml, o);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), ErrorCode::kInvalidInput);
  EXPECT_EQ(t.status().message(),
            p + ": topic map of 100 bytes is over the 99-byte (0 MiB) cap on YAML configuration "
                "files (ConfigFileOptions::max_yaml_bytes)");
  o.max_json_bytes = 50;
  auto j = ReadConfigFile(p, "model", ConfigSyntax::kJson, o);
  ASSERT_FALSE(j.ok());
  EXPECT_NE(j.status().message().find("max_json_bytes"), std::string::npos);
  auto missing = ReadConfigFile(dir.Sub("none.yaml"), "topic map", ConfigSyntax::kYaml);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), ErrorCode::kIo);
  o.max_yaml_bytes = 0;
  EXPECT_FALSE(ReadConfigFile(p, "topic map", ConfigSyntax::kYaml, o).ok());
}

TEST(ConfigFile, APipeIsCutAtTheCap_badarg) {
  ScratchDir dir;
  const std::string fifo = dir.Sub("pipe.yaml");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // An endless writer: the reader must stop at the cap, not at the end of the stream. (The
  // writer sees EPIPE once the reader has given up: SIGPIPE ignored for that.)
  signal(SIGPIPE, SIG_IGN);
  std::thread writer([&] {
    FILE* f = std::fopen(fifo.c_str(), "wb");
    if (f == nullptr) return;
    const std::string block(4096, 'a');
    for (int i = 0; i < 64; ++i) {
      if (std::fwrite(block.data(), 1, block.size(), f) != block.size()) break;
    }
    std::fclose(f);
  });
  ConfigFileOptions o;
  o.max_yaml_bytes = 10000;
  auto t = ReadConfigFile(fifo, "topic map", ConfigSyntax::kYaml, o);
  writer.join();
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("of more than 10000 bytes is over the cap"),
            std::string::npos)
      << t.status().message();
}

// Every configuration reader goes through the cap (default 4 MiB for YAML, 64 MiB for JSON):
// a 5 MB file of each YAML kind is refused before yaml-cpp sees it, in a child bounded to 10 s
// of CPU and 1 GB (a 50 MB class map parsed in 15 s at 2.4 GB before).
TEST(ConfigFile, EveryYamlReaderIsCapped_badarg) {
  ScratchDir dir;
  std::string big = "vehicle: {sigma_a_mps2: 2.0}\nx: [";
  while (big.size() < (size_t{5} << 20)) big += "1, ";
  big += "1]\n";
  const std::string yaml = dir.Write("big.yaml", big);
  const std::string drive = dir.Write("drive/drive.yaml", big);
  const auto r = heed::testing::RunBounded(
      [&] {
        auto t = tracking::LoadTrackerConfig(yaml);
        if (t.ok() || t.status().message().find("max_yaml_bytes") == std::string::npos) return 1;
        auto d = io::ReadDriveYaml(drive, "drive");
        if (d.ok() || d.status().message().find("max_yaml_bytes") == std::string::npos) return 2;
        return 0;
      },
      10);
  EXPECT_TRUE(r.finished && r.exit_code == 0) << r.Describe();
}

TEST(ConfigFile, JsonReadersAreCapped_badarg) {
  ScratchDir dir;
  // Sparse files over the caps (65 MiB, 257 MiB) without writing them.
  for (const auto& [name, mib] : {std::pair{"model.json", 65}, std::pair{"sites.geojson", 257}}) {
    const std::string p = dir.Write(name, "{");
    ASSERT_EQ(truncate(p.c_str(), off_t{mib} << 20), 0);
  }
  auto m = io::ReadModelJson(dir.Sub("model.json"));
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("max_json_bytes"), std::string::npos)
      << m.status().message();
  auto s = io::ReadSitesGeoJson(dir.Sub("sites.geojson"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("max_geojson_bytes"), std::string::npos)
      << s.status().message();
}

}  // namespace
}  // namespace heed
