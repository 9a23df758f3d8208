// The pipeline against `heed analyze`: the same study gives the same files, a drive gives the
// same cases from a folder, a bag and an MCAP file, and bad input the same one-line errors.
#include "heed/pipeline/pipeline.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "heed/monitor/monitor.h"
#include "src/testing/test_util.h"

namespace heed::pipeline {
namespace {

using heed::testing::ReadFile;
using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

const char* const kDrives[] = {"A", "B", "C", "D", "E", "F", "G"};

// One simulated study as drive folders, ROS 1 bags and MCAP files (the same seed: the same
// drives), shared by the tests.
class PipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    for (const char* f : {"folder", "bag", "mcap"}) {
      const RunResult r = RunHeed(fmt::format("simulate --quiet --seed 5 --format {} --out {}", f,
                                              dir_->Sub(f)));
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // The study's inputs in `format`: folder, bag or mcap.
  static std::vector<std::string> Inputs(const std::string& format) {
    std::vector<std::string> v;
    const std::string ext = format == "folder" ? "" : "." + format;
    for (const char* d : kDrives) v.push_back(dir_->Sub(format + "/drive_" + d + ext));
    return v;
  }
  static std::string Joined(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += " " + x;
    return s;
  }
  // `heed analyze` with the error line it prints (or "" when it succeeds).
  static std::string AnalyzeError(const std::string& args) {
    const RunResult r = RunHeed("analyze -q " + args);
    EXPECT_NE(r.exit_code, 0) << r.output;
    return r.output;
  }
  static ScratchDir* dir_;
};
ScratchDir* PipelineTest::dir_ = nullptr;

// Every file AnalysisFiles gives equals the one `heed analyze` writes.
void ExpectSameFiles(const std::vector<std::pair<std::string, std::string>>& files,
                     const std::string& out_dir, size_t expected_files) {
  EXPECT_EQ(files.size(), expected_files);
  size_t on_disk = 0;
  for (const auto& e : fs::directory_iterator(out_dir)) on_disk += e.is_regular_file() ? 1 : 0;
  EXPECT_EQ(on_disk, files.size());
  for (const auto& [name, content] : files) {
    ASSERT_TRUE(fs::exists(out_dir + "/" + name)) << name;
    EXPECT_EQ(content, ReadFile(out_dir + "/" + name)) << name;
  }
}

TEST_F(PipelineTest, AnalyzeStudyWritesWhatHeedAnalyzeWrites) {
  const std::vector<std::string> inputs = Inputs("folder");
  InputOptions in;
  in.sites_path = dir_->Sub("folder/sites.geojson");
  for (const bool heed_method : {false, true}) {
    const std::string out = dir_->Sub(heed_method ? "out_heed" : "out_paper");
    const RunResult r =
        RunHeed("analyze -q" + Joined(inputs) + " --sites " + in.sites_path + " --out " + out +
                (heed_method ? " --method heed --detections" : ""));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    attention::AnalysisOptions options;
    if (heed_method) {
      options.method = attention::Method::kHeed;
      options.keep_detections = true;
    }
    auto study = AnalyzeStudy(inputs, in, options, nullptr);
    ASSERT_TRUE(study.ok()) << study.status().message();
    EXPECT_EQ(study->drives.size(), inputs.size());
    EXPECT_GT(study->cases.size(), 20u);
    EXPECT_TRUE(study->classification.fitted);
    ExpectSameFiles(AnalysisFiles(*study, inputs, in, options, ""), out, heed_method ? 7 : 4);
  }
}

// The fleet's route: AnalyzeInput on each input (on workers), ClassifyStudy on the client.
TEST_F(PipelineTest, AnalyzeInputEachThenClassifyStudyEqualsAnalyzeStudy) {
  const std::vector<std::string> inputs = Inputs("mcap");
  InputOptions in;
  in.topics_path = dir_->Sub("mcap/topics.yaml");
  in.sites_path = dir_->Sub("mcap/sites.geojson");
  const std::string out = dir_->Sub("out_mcap");
  const RunResult r = RunHeed("analyze -q" + Joined(inputs) + " --topics " + in.topics_path +
                              " --sites " + in.sites_path + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto study = ReadStudyInputs(in, inputs);
  ASSERT_TRUE(study.ok()) << study.status().message();
  ASSERT_TRUE(study->topics.has_value());
  const attention::AnalysisOptions options;
  std::vector<AnalyzedInput> analyzed;
  for (auto it = inputs.rbegin(); it != inputs.rend(); ++it) {  // any order of completion
    auto a = AnalyzeInput(*it, *study, options);
    ASSERT_TRUE(a.ok()) << a.status().message();
    EXPECT_EQ(a->path, *it);
    analyzed.insert(analyzed.begin(), std::move(*a));
  }
  auto result = ClassifyStudy(std::move(analyzed), *study, options, nullptr);
  ASSERT_TRUE(result.ok()) << result.status().message();
  ExpectSameFiles(AnalysisFiles(*result, inputs, in, options, ""), out, 4);
  // Applying the fitted model gives the same labels and says so.
  auto applied = AnalyzeStudy(inputs, *study, options, &result->classification.model);
  ASSERT_TRUE(applied.ok()) << applied.status().message();
  EXPECT_FALSE(applied->classification.fitted);
  ASSERT_EQ(applied->classification.labels.size(), result->classification.labels.size());
  for (size_t i = 0; i < applied->classification.labels.size(); ++i) {
    EXPECT_EQ(applied->classification.labels[i].attention,
              result->classification.labels[i].attention);
  }
}

// One drive's cases as text (ids, counts and fractions of every case).
std::string CasesText(const attention::DriveAnalysis& a) {
  return report::CasesCsv(a.cases, std::vector<attention::CaseLabels>(a.cases.size()));
}

TEST_F(PipelineTest, FolderBagAndMcapOfOneDriveGiveTheSameCases) {
  InputOptions in;
  in.sites_path = dir_->Sub("folder/sites.geojson");
  in.topics_path = dir_->Sub("bag/topics.yaml");
  const std::vector<std::string> inputs = {dir_->Sub("folder/drive_B"),
                                           dir_->Sub("bag/drive_B.bag"),
                                           dir_->Sub("mcap/drive_B.mcap")};
  auto study = ReadStudyInputs(in, inputs);
  ASSERT_TRUE(study.ok()) << study.status().message();
  std::vector<std::string> texts;
  for (const auto& path : inputs) {
    EXPECT_EQ(IsRecordingInput(path), path != inputs[0]) << path;
    auto a = AnalyzeInput(path, *study, {});
    ASSERT_TRUE(a.ok()) << path << ": " << a.status().message();
    EXPECT_EQ(a->analysis.summary.drive, "drive_B") << path;
    EXPECT_GT(a->analysis.cases.size(), 1u) << path;
    texts.push_back(CasesText(a->analysis));
    // OpenDrive gives the drive in memory, which analyses to the same cases.
    auto d = OpenDrive(path, *study);
    ASSERT_TRUE(d.ok()) << path << ": " << d.status().message();
    EXPECT_EQ(CasesText(attention::AnalyzeDrive(d->drive, study->sites, {})), texts.back())
        << path;
  }
  EXPECT_EQ(texts[1], texts[0]) << "bag";
  EXPECT_EQ(texts[2], texts[0]) << "mcap";
}

// The errors the pipeline returns are the lines `heed analyze` prints.
TEST_F(PipelineTest, BadInputGivesHeedAnalyzesOneLineErrors) {
  const std::string out = dir_->Sub("out_bad");
  // A recording without a topic map.
  {
    const std::vector<std::string> inputs = {dir_->Sub("bag/drive_A.bag")};
    auto study = ReadStudyInputs({}, inputs);
    ASSERT_FALSE(study.ok());
    EXPECT_EQ(study.status().message(),
              "analyze: recordings need --topics FILE (the topic map, docs/method.md M10)");
    EXPECT_EQ(AnalyzeError(inputs[0] + " --out " + out),
              "heed: error: " + study.status().message() + "\n");
    auto direct = AnalyzeInput(inputs[0], StudyInputs{}, {});
    ASSERT_FALSE(direct.ok());
    EXPECT_EQ(direct.status().message(),
              inputs[0] + ": a recording needs --topics FILE (the topic map, docs/method.md M10)");
  }
  // Two drives of the same name (the same folder twice).
  {
    const std::vector<std::string> inputs = {dir_->Sub("folder/drive_A"),
                                             dir_->Sub("folder/drive_C"),
                                             dir_->Sub("folder/drive_A")};
    auto r = AnalyzeStudy(inputs, InputOptions{}, {}, nullptr);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().message(),
              inputs[2] + ": drive name 'drive_A' is used by another drive folder (set 'drive' "
                          "in drive.yaml)");
    EXPECT_EQ(AnalyzeError(Joined(inputs) + " --out " + out),
              "heed: error: " + r.status().message() + "\n");
  }
  // A topic map without an objects role.
  {
    const std::string topics = dir_->Sub("head_only.yaml");
    {
      std::ofstream(topics) << "head: {pose: /head}\n";
    }
    const std::vector<std::string> inputs = {dir_->Sub("bag/drive_A.bag")};
    InputOptions in;
    in.topics_path = topics;
    auto r = AnalyzeStudy(inputs, in, {}, nullptr);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().message(),
              topics + ": names no ego objects role (analyzing " + inputs[0] +
                  " needs head, ego and objects)");
    EXPECT_EQ(AnalyzeError(inputs[0] + " --topics " + topics + " --out " + out),
              "heed: error: " + r.status().message() + "\n");
  }
  // A missing drive folder and a missing recording: one line naming the file.
  for (const std::string& missing : {dir_->Sub("no_such_drive"), dir_->Sub("no_such.bag")}) {
    InputOptions in;
    in.topics_path = dir_->Sub("bag/topics.yaml");
    auto study = ReadStudyInputs(in, {missing});
    ASSERT_TRUE(study.ok()) << study.status().message();
    auto a = AnalyzeInput(missing, *study, {});
    ASSERT_FALSE(a.ok()) << missing;
    EXPECT_NE(a.status().message().find(missing), std::string::npos) << a.status().message();
    EXPECT_EQ(a.status().message().find('\n'), std::string::npos) << a.status().message();
  }
  // Sites that no case lies in.
  {
    const std::string far = dir_->Sub("far.geojson");
    {
      std::ofstream(far) << R"({"type": "FeatureCollection", "features": [{"type": "Feature",
        "properties": {"name": "far"}, "geometry": {"type": "Polygon",
        "coordinates": [[[1e6, 1e6], [1000010, 1e6], [1000010, 1000010], [1e6, 1e6]]]}}]})";
    }
    InputOptions in;
    in.sites_path = far;
    const std::vector<std::string> inputs = {dir_->Sub("folder/drive_A")};
    auto r = AnalyzeStudy(inputs, in, {}, nullptr);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find(far + ": no site matches any case"), std::string::npos)
        << r.status().message();
    EXPECT_EQ(AnalyzeError(inputs[0] + " --sites " + far + " --out " + out),
              "heed: error: " + r.status().message() + "\n");
  }
  EXPECT_FALSE(fs::exists(out));  // nothing written by any of them
}

TEST_F(PipelineTest, IngestRecordingsGivesOneFolderOrOnePerDrive) {
  InputOptions in;
  in.topics_path = dir_->Sub("mcap/topics.yaml");
  in.require_topics = true;
  const std::vector<std::string> inputs = {dir_->Sub("mcap/drive_A.mcap"),
                                           dir_->Sub("mcap/drive_D.mcap")};
  auto study = ReadStudyInputs(in, inputs);
  ASSERT_TRUE(study.ok()) << study.status().message();
  auto ingest = IngestRecordings(inputs, *study);
  ASSERT_TRUE(ingest.ok()) << ingest.status().message();
  ASSERT_EQ(ingest->drives.size(), 2u);
  bool saw_head = false;
  for (const auto& [name, content] : IngestFiles(*ingest, 1)) {
    EXPECT_EQ(name.rfind("drive_D/", 0), 0u) << name;
    saw_head = saw_head || name == "drive_D/head.csv";
  }
  EXPECT_TRUE(saw_head);
  auto one = IngestRecordings({inputs[0]}, *study);
  ASSERT_TRUE(one.ok()) << one.status().message();
  for (const auto& [name, content] : IngestFiles(*one, 0)) {
    EXPECT_EQ(name.find('/'), std::string::npos) << name;
  }
  auto twice = IngestRecordings({inputs[0], inputs[0]}, *study);
  ASSERT_FALSE(twice.ok());
  EXPECT_EQ(twice.status().message(),
            inputs[0] + ": drive name 'drive_A' is used by another recording (set 'drive' in "
                        "its STEM.yaml)");
  // No recording among the inputs and no require_topics: the topic map is left unread.
  InputOptions folders;
  folders.topics_path = dir_->Sub("no_such_topics.yaml");
  auto unread = ReadStudyInputs(folders, {dir_->Sub("folder/drive_A")});
  ASSERT_TRUE(unread.ok()) << unread.status().message();
  EXPECT_FALSE(unread->topics.has_value());
  folders.require_topics = true;
  EXPECT_FALSE(ReadStudyInputs(folders, {dir_->Sub("folder/drive_A")}).ok());
}

TEST_F(PipelineTest, ReplaySourceOfAFolderAndOfItsRecordingGiveTheSameEvents) {
  InputOptions in;
  in.topics_path = dir_->Sub("bag/topics.yaml");
  std::vector<std::string> events;
  for (const std::string& path : {dir_->Sub("folder/drive_E"), dir_->Sub("bag/drive_E.bag")}) {
    auto study = ReadStudyInputs(in, {path});
    ASSERT_TRUE(study.ok()) << study.status().message();
    auto source = OpenReplaySource(path, *study);
    ASSERT_TRUE(source.ok()) << source.status().message();
    EXPECT_EQ(source->drive.has_value(), IsRecordingInput(path));
    std::string text;
    auto summary = Replay(*source, {}, study->sites, {},
                          [&](const std::vector<monitor::MonitorEvent>& batch) {
                            for (const auto& e : batch) text += monitor::FormatEvent(e) + "\n";
                            return Status::Ok();
                          });
    ASSERT_TRUE(summary.ok()) << summary.status().message();
    EXPECT_GT(summary->messages, 1000u);
    events.push_back(text);
  }
  EXPECT_FALSE(events[0].empty());
  EXPECT_EQ(events[1], events[0]);
  auto missing = OpenReplaySource(dir_->Sub("nowhere"), StudyInputs{});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().message(), dir_->Sub("nowhere") + ": no such drive folder");
}

}  // namespace
}  // namespace heed::pipeline
