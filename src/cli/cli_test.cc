// End-to-end tests of the heed binary: the simulated study, determinism, model reuse and the
// bad-input contract (one line naming the file, non-zero exit, nothing written).
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <set>
#include <sstream>

#include "heed/io/drive_folder.h"
#include "heed/io/kitti.h"
#include "heed/io/output_dir.h"
#include "heed/perception/kitti_lidar.h"
#include "src/testing/test_util.h"
#include "src/testing/tiny_yolo.h"

namespace heed::cli {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::RunShell;

// The heed binary under `ulimit -v` (address space, KiB): hostile input must stay in bounds.
RunResult RunHeedLimited(long vm_kb, const std::string& args) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // A sanitizer reserves terabytes of address space for its shadow memory, so no `ulimit -v`
  // can hold it: in these builds the behaviour is checked, the bound in the release build.
  (void)vm_kb;
  return RunShell(std::string(HEED_BINARY) + " " + args);
#else
  return RunShell("ulimit -v " + std::to_string(vm_kb) + " && exec " + HEED_BINARY + " " + args);
#endif
}

size_t Lines(const std::string& s) {
  return static_cast<size_t>(std::count(s.begin(), s.end(), '\n'));
}

// One simulated study shared by the tests of this file.
class CliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    const RunResult r = RunHeed("simulate --quiet --seed 1 --out " + dir_->Sub("study"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Drives() {
    std::string s;
    for (const char* d : {"A", "B", "C", "D", "E", "F", "G"}) {
      s += dir_->Sub(std::string("study/drive_") + d) + " ";
    }
    return s;
  }
  static std::string Sites() { return dir_->Sub("study/sites.geojson"); }
  static ScratchDir* dir_;
};
ScratchDir* CliTest::dir_ = nullptr;

TEST_F(CliTest, AnalyzeTheSimulatedStudy) {
  const std::string out = dir_->Sub("out1");
  const RunResult r =
      RunHeed("analyze --quiet " + Drives() + "--sites " + Sites() + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output, "");  // --quiet
  const std::string cases = ReadFile(out + "/cases.csv");
  EXPECT_EQ(Lines(cases), 26u);  // header + 25 cases
  EXPECT_EQ(cases.rfind("case_id,drive,driver,lap,site,t_start,t_end,n_vehicle,n_pedestrian,"
                        "n_vehicle_nohead,n_pedestrian_nohead,fv_vehicle,pv_vehicle,fv_pedestrian,"
                        "pv_pedestrian,vehicle_share,head_coverage,s_vehicle,s_pedestrian,"
                        "scenario,attention\ndrive_A/lap1/junction,drive_A,A,1,junction,",
                        0),
            0u);
  const std::string drivers = ReadFile(out + "/drivers.csv");
  EXPECT_EQ(Lines(drivers), 8u);  // header + 7 drivers
  EXPECT_EQ(drivers.rfind("driver,lap_1,lap_2,lap_3,lap_4,lap_5,lap_6,lap_7\nA,", 0), 0u);
  EXPECT_NE(ReadFile(out + "/model.json").find("\"heed-attention-model\""), std::string::npos);
  // No temporary files are left behind.
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  }
  // Deterministic: a second run gives the same bytes.
  const std::string out2 = dir_->Sub("out2");
  ASSERT_EQ(RunHeed("analyze -q " + Drives() + "--sites " + Sites() + " --out " + out2).exit_code,
            0);
  EXPECT_EQ(cases, ReadFile(out2 + "/cases.csv"));
  EXPECT_EQ(ReadFile(out + "/model.json"), ReadFile(out2 + "/model.json"));
  // Applying the saved model to the same drives reproduces the labels.
  const std::string out3 = dir_->Sub("out3");
  const RunResult applied = RunHeed("analyze -q " + Drives() + "--sites " + Sites() + " --model " +
                                    out + "/model.json --out " + out3);
  ASSERT_EQ(applied.exit_code, 0) << applied.output;
  EXPECT_EQ(cases, ReadFile(out3 + "/cases.csv"));
}

TEST_F(CliTest, WithoutSitesEachLapIsOneCase) {
  const std::string out = dir_->Sub("out_all");
  const RunResult r = RunHeed("analyze -q " + Drives() + "--out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string cases = ReadFile(out + "/cases.csv");
  EXPECT_EQ(Lines(cases), 26u);
  EXPECT_NE(cases.find("drive_G/lap7/all,"), std::string::npos);
}

TEST_F(CliTest, DemoPrintsTheTable) {
  const RunResult r = RunHeed("demo --quiet --out " + dir_->Sub("demo"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("the paper's Table II"), std::string::npos);
  EXPECT_NE(r.output.find("drive_G/lap7/junction"), std::string::npos);
  EXPECT_NE(r.output.find("Agreement with the simulator's truth"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_->Sub("demo/analysis/drivers.csv")));
}

TEST_F(CliTest, HelpOnEverySubcommand) {
  for (const char* sub : {"analyze", "simulate", "demo"}) {
    const RunResult r = RunHeed(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0) << sub;
    EXPECT_NE(r.output.find("--out"), std::string::npos) << sub;
  }
  EXPECT_NE(RunHeed("").exit_code, 0);
}

// Every command-line mistake is bad input: exit 2 with one line (README), not CLI11's own codes
// (105 for a missing folder, 106 for an unknown option); --help and --version stay 0.
TEST(CliExitCodes, CommandLineMistakesExitTwoWithOneLine) {
  ScratchDir dir;
  const std::string missing = dir.Sub("no_such_drive");
  for (const std::string& args :
       {std::string("analyze ") + missing + " --out " + dir.Sub("o"),
        std::string("analyze --no-such-option"), std::string("no-such-command"), std::string(""),
        std::string("simulate --seed notanumber --out ") + dir.Sub("s"),
        std::string("headpose --no-such-option")}) {
    const RunResult r = RunHeed(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_EQ(Lines(r.output), 1u) << args << "\n" << r.output;
    EXPECT_EQ(r.output.rfind("heed: error: ", 0), 0u) << args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(dir.Sub("o")));
  // A missing input that the command itself opens (not a CLI11 check) is an I/O error: 4.
  EXPECT_EQ(RunHeed("track " + missing + " --out " + dir.Sub("t.csv")).exit_code, 4);
  EXPECT_EQ(RunHeed("report " + missing + " --out " + dir.Sub("r.html")).exit_code, 4);
  EXPECT_EQ(RunHeed("--help").exit_code, 0);
  EXPECT_EQ(RunHeed("analyze --help").exit_code, 0);
  EXPECT_EQ(RunHeed("--version").exit_code, 0);
}

// Copies drive A of the study into a folder and replaces one of its files.
std::string BrokenDrive(const ScratchDir& dir, const std::string& src, const std::string& file,
                        const std::string& content) {
  const std::string d = dir.Sub("broken");
  fs::copy(src, d, fs::copy_options::recursive);
  std::ofstream(d + "/" + file, std::ios::binary) << content;
  return d;
}

TEST_F(CliTest, BadInputGivesOneLineAndWritesNothing) {
  struct Case {
    std::string file, content, expected;
  };
  const std::vector<Case> cases = {
      {"head.csv", "t,yaw\n0,1\n", "head.csv:1: missing required column 'yaw_deg'"},
      {"head.csv", "", "head.csv: empty file (no header row)"},
      {"objects.csv", "t,class,x_m,y_m\n1600000000.0,car,abc,1\n",
       "objects.csv:2: column 'x_m': 'abc' is not a number"},
      {"ego.csv", "t,x_m,y_m,heading_rad\n1,0,0,0\n1,0,0,0\n",
       "ego.csv:3: column 't': duplicate time"},
      {"drive.yaml", "laps: [\n", "drive.yaml:2: malformed YAML"},
  };
  for (const auto& c : cases) {
    ScratchDir dir;
    const std::string drive = BrokenDrive(dir, dir_->Sub("study/drive_A"), c.file, c.content);
    const std::string out = dir.Sub("out");
    const RunResult r = RunHeed("analyze " + drive + " --sites " + Sites() + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("heed: error: " + drive + "/" + c.expected), std::string::npos)
        << r.output;
    // Progress lines aside, the error is one line.
    EXPECT_EQ(r.output.substr(r.output.find("heed: error:")).find('\n'),
              r.output.substr(r.output.find("heed: error:")).size() - 1);
    EXPECT_FALSE(fs::exists(out + "/cases.csv")) << c.file;
  }
}

TEST_F(CliTest, SitesThatMatchNoCase) {
  ScratchDir dir;
  const std::string far = dir.Write(
      "far.geojson",
      R"({"type": "FeatureCollection", "features": [{"type": "Feature", "properties": {"name": "x"},
      "geometry": {"type": "Polygon", "coordinates": [[[5000,5000],[5010,5000],[5010,5010]]]}}]})");
  const RunResult r =
      RunHeed("analyze -q " + Drives() + "--sites " + far + " --out " + dir.Sub("o"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(far + ": no site matches any case"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("o/cases.csv")));
  const std::string bad = dir.Write("bad.geojson", "{\"type\": ");
  const RunResult b =
      RunHeed("analyze -q " + Drives() + "--sites " + bad + " --out " + dir.Sub("o"));
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.output.find(bad + ":1: malformed GeoJSON"), std::string::npos) << b.output;
}

TEST_F(CliTest, ClassifierThatCannotSplit) {
  // A single drive with one lap: fewer than two eligible cases cannot be fitted.
  ScratchDir dir;
  const std::string d = dir.Sub("one");
  fs::copy(dir_->Sub("study/drive_A"), d, fs::copy_options::recursive);
  std::ofstream(d + "/drive.yaml") << "driver: A\n";
  const RunResult r = RunHeed("analyze -q " + d + " --sites " + Sites() + " --out " + dir.Sub("o"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("cannot classify"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("o/cases.csv")));
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

// --world-set replaces drawn parameters of a world (stress variants of the tuning families);
// without it the study is the family's draw, and a bad NAME=VALUE is one clear error.
TEST(CliWorldSetTest, ReplacesDrawnParametersAndRejectsBadOnes_badarg) {
  ScratchDir dir;
  ASSERT_EQ(RunHeed("simulate -q --world junction --seed 2 --out " + dir.Sub("a")).exit_code, 0);
  RunResult r = RunHeed(
      "simulate -q --world junction --seed 2 --world-set head_noise_deg=4.5 "
      "--world-set head_hz=15 --world-set p_detect=0.7 --out " +
      dir.Sub("b"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string a = ReadFile(dir.Sub("a/world.txt")), b = ReadFile(dir.Sub("b/world.txt"));
  EXPECT_NE(b.find("head_noise_deg: 4.50\n"), std::string::npos) << b;
  EXPECT_NE(b.find("head_hz: 15.0\n"), std::string::npos) << b;
  EXPECT_NE(b.find("p_detect: 0.700\n"), std::string::npos) << b;
  EXPECT_EQ(a.find("head_noise_deg: 4.50\n"), std::string::npos) << a;
  // Everything else is the same draw: the site and the drivers' failure modes.
  EXPECT_EQ(a.substr(0, a.find("perception_hz")), b.substr(0, b.find("perception_hz")));
  EXPECT_EQ(ReadFile(dir.Sub("a/truth.csv")), ReadFile(dir.Sub("b/truth.csv")));
  EXPECT_NE(ReadFile(dir.Sub("a/drive_A/head.csv")), ReadFile(dir.Sub("b/drive_A/head.csv")));
  // Traffic: fewer road users (a sparse variant of the family).
  r = RunHeed(
      "simulate -q --world junction --seed 2 --world-set parked_density=0.05 "
      "--world-set pedestrians=1 --world-set traffic_headway_s=20 --out " +
      dir.Sub("e"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string e = ReadFile(dir.Sub("e/world.txt"));
  EXPECT_NE(e.find("parked_density: 0.050\n"), std::string::npos) << e;
  EXPECT_NE(e.find("pedestrians: 1\n"), std::string::npos) << e;
  EXPECT_LT(ReadFile(dir.Sub("e/drive_A/objects.csv")).size(),
            ReadFile(dir.Sub("a/drive_A/objects.csv")).size() / 2);
  for (const char* bad : {"head_noise", "head_noise_deg=", "head_noise_deg=x", "head_noise_deg=-1",
                          "nosuch=1", "pedestrians=1.5", "pedestrians=-1"}) {
    r = RunHeed(std::string("simulate -q --world junction --world-set ") + bad + " --out " +
                dir.Sub("c"));
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("--world-set"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir.Sub("c"))) << bad;
  }
  r = RunHeed("simulate -q --world-set head_hz=15 --out " + dir.Sub("d"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("d")));
}

TEST(CliHeedMethodTest, EvidenceOutputsModelAndNoLabelLeak) {
  ScratchDir dir;
  const std::string study = dir.Sub("hard");
  ASSERT_EQ(RunHeed("simulate -q --hard --seed 3 --out " + study).exit_code, 0);
  std::string drives;
  for (const char* d : {"A", "B", "C", "D", "E", "F", "G"}) drives += study + "/drive_" + d + " ";
  const std::string sites = study + "/sites.geojson";
  const std::string out = dir.Sub("out");
  const RunResult r =
      RunHeed("analyze -q " + drives + "--sites " + sites + " --method heed --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string ev = ReadFile(out + "/cases_evidence.csv");
  EXPECT_EQ(Lines(ev), 26u);
  EXPECT_EQ(ev.rfind("case_id,evidence,evidence_left,", 0), 0u);
  const std::string objects = ReadFile(out + "/objects_attention.csv");
  EXPECT_GT(Lines(objects), 100u);
  EXPECT_NE(objects.find(",time_to_first_glance_s,"), std::string::npos);
  const std::string model = ReadFile(out + "/model.json");
  EXPECT_NE(model.find("\"method\": \"heed\""), std::string::npos);
  // The analysis never reads the simulator's truth: without it, the same bytes come out.
  fs::remove(study + "/truth.csv");
  const std::string out2 = dir.Sub("out2");
  ASSERT_EQ(RunHeed("analyze -q " + drives + "--sites " + sites + " --method heed --out " + out2)
                .exit_code,
            0);
  EXPECT_EQ(ReadFile(out + "/cases.csv"), ReadFile(out2 + "/cases.csv"));
  EXPECT_EQ(objects, ReadFile(out2 + "/objects_attention.csv"));
  // The saved model applies; a model of the other method is refused.
  const std::string out3 = dir.Sub("out3");
  ASSERT_EQ(RunHeed("analyze -q " + drives + "--sites " + sites + " --method heed --model " + out +
                    "/model.json --out " + out3)
                .exit_code,
            0);
  EXPECT_EQ(ReadFile(out + "/cases.csv"), ReadFile(out3 + "/cases.csv"));
  const RunResult wrong = RunHeed("analyze -q " + drives + "--sites " + sites + " --model " + out +
                                  "/model.json --out " + dir.Sub("out4"));
  EXPECT_EQ(wrong.exit_code, 2) << wrong.output;
  EXPECT_NE(wrong.output.find("fitted with --method heed"), std::string::npos) << wrong.output;
  EXPECT_NE(RunHeed("analyze -q " + drives + "--method nonsense --out " + dir.Sub("o5")).exit_code,
            0);
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

TEST_F(CliTest, ReportBadInputWritesNothing) {
  ScratchDir dir;
  const std::string html = dir.Sub("r.html");
  RunResult r = RunHeed("report " + dir.Sub("nothing") + " --out " + html);
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_NE(r.output.find("not an analysis folder"), std::string::npos) << r.output;
  // A half-written analysis: only a temporary file is there.
  dir.Write("half/.cases.csv.tmp-123", "case_id\n");
  r = RunHeed("report " + dir.Sub("half") + " --out " + html);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("cases.csv is missing (a half-written analysis was interrupted)"),
            std::string::npos)
      << r.output;
  // cases.csv without the M9 columns.
  dir.Write("bad/cases.csv", "case_id,drive\nx,y\n");
  dir.Write("bad/drivers.csv", "driver,lap_1\nA,low\n");
  dir.Write("bad/model.json", "{}");
  r = RunHeed("report " + dir.Sub("bad") + " --out " + html);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("cases.csv:1: missing required column 'driver'"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(html));
  EXPECT_FALSE(fs::exists(dir.Sub("r_figures")));
}

TEST_F(CliTest, ReportOfTheStudy) {
  const std::string out = dir_->Sub("rep_analysis");
  ASSERT_EQ(RunHeed("analyze -q " + Drives() + "--sites " + Sites() + " --out " + out).exit_code,
            0);
  const std::string html = dir_->Sub("rep.html");
  const RunResult r = RunHeed("report " + out + " --out " + html);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string page = ReadFile(html);
  EXPECT_EQ(page.rfind("<!DOCTYPE html>", 0), 0u);
  for (const char* out_link : {"href=\"http", "src=\"http", "url(http", "src=\"//"}) {
    EXPECT_EQ(page.find(out_link), std::string::npos) << out_link;  // opens offline
  }
  EXPECT_EQ(page.find("<script"), std::string::npos);
  for (const char* kind : {"fig-breakdown", "fig-route", "fig-head", "fig-topdown", "fig-angles"}) {
    EXPECT_NE(page.find(kind), std::string::npos) << kind;
  }
  EXPECT_NE(page.find("id=\"case-25\""), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_->Sub("rep_figures/case-breakdown.svg")));
  EXPECT_TRUE(fs::exists(dir_->Sub("rep_figures/case-25-angles.svg")));
  // Only the analysis folder and --drives: fewer drives, fewer figures.
  const RunResult r2 = RunHeed("report " + out + " --drives " + dir_->Sub("study/drive_A") +
                               " --out " + dir_->Sub("repA.html"));
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_NE(ReadFile(dir_->Sub("repA.html")).find("id=\"fig-head-1\""), std::string::npos);
  EXPECT_EQ(ReadFile(dir_->Sub("repA.html")).find("id=\"fig-head-2\""), std::string::npos);
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

TEST(CliEvalTest, VoMaWritesTheFigures) {
  ScratchDir dir;
  const std::string json = dir.Sub("voma.json");
  const RunResult r = RunHeed("eval vo-ma --runs 3 --seed 2 --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("mean OSPA"), std::string::npos);
  const std::string j = ReadFile(json);
  for (const char* key : {"\"mean_ospa_m\"", "\"mean_abs_cardinality_error\"",
                          "\"seconds_per_scan\"", "\"mean_cardinality\""}) {
    EXPECT_NE(j.find(key), std::string::npos) << key;
  }
  EXPECT_NE(RunHeed("eval vo-ma --runs 0").exit_code, 0);
  EXPECT_NE(RunHeed("eval").exit_code, 0);
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

TEST(CliTrackTest, TracksTwoObjectsAndRejectsBadInput) {
  ScratchDir dir;
  std::string det = "t,class,x_m,y_m\n";
  for (int k = 0; k < 30; ++k) {
    const double t = 100.0 + 0.1 * k;
    det += fmt::format("{:.1f},car,{:.2f},2.0\n", t, 20.0 - 0.5 * k);     // approaching car
    det += fmt::format("{:.1f},person,8.0,{:.2f}\n", t, -4.0 + 0.1 * k);  // crossing pedestrian
    if (k % 10 == 0) det += fmt::format("{:.1f},sign,5.0,5.0\n", t);
  }
  const std::string in = dir.Write("det.csv", det);
  const std::string out = dir.Sub("objects.csv");
  const RunResult r = RunHeed("track " + in + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 of unknown class ignored"), std::string::npos) << r.output;
  // The output is a valid objects.csv with stable ids: one per object after confirmation.
  auto rows = ReadFile(out);
  EXPECT_EQ(rows.rfind("t,id,class,x_m,y_m\n", 0), 0u);
  std::set<std::string> car_ids, ped_ids;
  std::istringstream ss(rows);
  std::string line;
  std::getline(ss, line);
  size_t n = 0;
  while (std::getline(ss, line)) {
    ++n;
    std::vector<std::string> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x);
    ASSERT_EQ(f.size(), 5u);
    (f[2] == "vehicle" ? car_ids : ped_ids).insert(f[1]);
  }
  EXPECT_GT(n, 40u);
  EXPECT_EQ(car_ids.size(), 1u);
  EXPECT_EQ(ped_ids.size(), 1u);
  // Bad input: unsorted times, NaN, missing column, empty.
  const std::string bad1 = dir.Write("b1.csv", "t,class,x_m,y_m\n2,car,1,1\n1,car,1,1\n");
  RunResult b = RunHeed("track " + bad1 + " --out " + dir.Sub("o1.csv"));
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.output.find("b1.csv:3: column 't': time goes backwards"), std::string::npos)
      << b.output;
  const std::string bad2 = dir.Write("b2.csv", "t,class,x_m,y_m\n1,car,nan,1\n");
  b = RunHeed("track " + bad2 + " --out " + dir.Sub("o2.csv"));
  EXPECT_EQ(b.exit_code, 2);
  EXPECT_NE(b.output.find("b2.csv:2: position is not finite"), std::string::npos) << b.output;
  const std::string bad3 = dir.Write("b3.csv", "t,class,x_m\n1,car,1\n");
  b = RunHeed("track " + bad3 + " --out " + dir.Sub("o3.csv"));
  EXPECT_NE(b.output.find("missing required column 'y_m'"), std::string::npos) << b.output;
  const std::string bad4 = dir.Write("b4.csv", "t,class,x_m,y_m\n");
  b = RunHeed("track " + bad4 + " --out " + dir.Sub("o4.csv"));
  EXPECT_NE(b.output.find("no detections"), std::string::npos) << b.output;
  for (const char* o : {"o1.csv", "o2.csv", "o3.csv", "o4.csv"})
    EXPECT_FALSE(fs::exists(dir.Sub(o)));
}

// With --ego the filters run in the map frame: a parked car seen from a car driving past keeps
// one id while its vehicle-frame position sweeps by; --config changes the class parameters.
TEST(CliTrackTest, EgoFrameAndConfig) {
  ScratchDir dir;
  std::string ego = "t,x_m,y_m,heading_rad,speed_mps\n", det = "t,class,x_m,y_m\n";
  for (int k = 0; k < 40; ++k) {
    const double t = 0.1 * k, ex = 100.0 + 1.0 * k;  // 10 m/s east in the map
    ego += fmt::format("{:.1f},{:.2f},50,0,10\n", t, ex);
    det += fmt::format("{:.1f},car,{:.2f},3.0\n", t, 130.0 - ex);  // parked at map (130, 53)
  }
  const std::string e = dir.Write("ego.csv", ego), d = dir.Write("det.csv", det);
  const std::string out = dir.Sub("objects.csv");
  RunResult r = RunHeed("track -q " + d + " --ego " + e + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::istringstream ss(ReadFile(out));
  std::string line;
  std::getline(ss, line);
  std::set<std::string> ids;
  double first_x = 0, last_x = 0, last_t = 0;
  size_t n = 0;
  while (std::getline(ss, line)) {
    double t = 0, x = 0, y = 0;
    char id[32] = {0}, cls[32] = {0};
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%31[^,],%31[^,],%lf,%lf", &t, id, cls, &x, &y), 5)
        << line;
    ids.insert(id);
    if (n++ == 0) first_x = x;
    last_x = x;
    last_t = t;
    EXPECT_NEAR(y, 3.0, 0.5);
    EXPECT_NEAR(x, 130.0 - (100.0 + 10.0 * t), 0.6) << line;  // vehicle frame, moving past
  }
  EXPECT_GT(n, 30u);
  EXPECT_EQ(ids.size(), 1u);
  EXPECT_GT(first_x, last_x + 25.0);
  EXPECT_NEAR(last_t, 3.9, 1e-9);
  // A config whose extraction threshold no weight can reach gives no tracked states; a bad
  // config is an error naming its key.
  const std::string strict = dir.Write("strict.yaml", "vehicle: {extract_threshold: 5.0}\n");
  r = RunHeed("track " + d + " --ego " + e + " --config " + strict + " --out " + dir.Sub("w.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Lines(ReadFile(dir.Sub("w.csv"))), 1u) << r.output;
  const std::string bad = dir.Write("bad.yaml", "vehicle: {gate: 3}\n");
  r = RunHeed("track " + d + " --config " + bad + " --out " + dir.Sub("b.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("bad.yaml: key 'vehicle.gate': unknown key"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("b.csv")));
}

}  // namespace
}  // namespace heed::cli

namespace heed::cli {
namespace {

const std::string kFaces = std::string(HEED_SOURCE_DIR) + "/../shared/data/aflw2000_dev";

// heed headpose on a folder: a real face, a corrupt file and an image without a face. Every
// frame is a row; frames without a face have empty angles and confidence 0.
TEST(CliHeadpose, ImageFolderToHeadCsv) {
  ASSERT_TRUE(fs::is_directory(kFaces)) << "../shared/data/aflw2000_dev is missing";
  ScratchDir dir;
  fs::create_directories(dir.Sub("cam"));
  fs::copy_file(kFaces + "/images/image00067.jpg", dir.Sub("cam/000.jpg"));
  dir.Write("cam/001.jpg", "garbage");
  std::string pgm = "P5 64 64 255\n" + std::string(64 * 64, '\x80');
  dir.Write("cam/002.pgm", pgm);
  const std::string out = dir.Sub("head.csv");
  const RunResult r = RunHeed("headpose -q " + dir.Sub("cam") + " --out " + out + " --fps 30");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string csv = ReadFile(out);
  std::istringstream in(csv);
  std::string header, a, b, c;
  std::getline(in, header);
  std::getline(in, a);
  std::getline(in, b);
  std::getline(in, c);
  EXPECT_EQ(header, "t,yaw_deg,pitch_deg,roll_deg,confidence");
  // image00067 is turned to the subject's left (label yaw -19.3): positive vehicle yaw.
  double t = 0, yaw = 0;
  ASSERT_EQ(std::sscanf(a.c_str(), "%lf,%lf", &t, &yaw), 2) << a;
  EXPECT_GT(yaw, 5.0);
  EXPECT_LT(yaw, 35.0);
  EXPECT_EQ(b, "0.033333,,,,0");
  EXPECT_EQ(c, "0.066667,,,,0");
}

TEST(CliHeadpose, EvalWritesTheJsonContract) {
  ASSERT_TRUE(fs::is_directory(kFaces)) << "../shared/data/aflw2000_dev is missing";
  ScratchDir dir;
  const std::string labels =
      dir.Write("labels.csv",
                "image,pitch_deg,yaw_deg,roll_deg\nimage00057,-2.601,-4.623,4.586\n"
                "image00067,-8.614,-19.336,12.304\nimage00020,-9.785,21.996,-25.030\n"
                "image00022,13.548,71.623,9.571\n");
  const std::string json = dir.Sub("eval.json");
  const RunResult r = RunHeed("headpose eval -q --folds 0 --images " + kFaces +
                              "/images --labels " + labels + " --json " + json);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("|yaw| <= 45"), std::string::npos) << r.output;
  const std::string j = ReadFile(json);
  for (const char* key :
       {"\"abs_yaw_le_45\"", "\"all\"", "\"bins\"", "\"detection_rate\"", "\"yaw_mae_deg\"",
        "\"lo_deg\"", "\"hi_deg\"", "\"samples\"", "\"detected\""}) {
    EXPECT_NE(j.find(key), std::string::npos) << key;
  }
  // Crop mode on the crops folder works too.
  EXPECT_EQ(RunHeed("headpose eval -q --folds 0 --mode crop --images " + kFaces +
                    "/crops --labels " + labels)
                .exit_code,
            0);
}

TEST(CliHeadpose, MissingPluginIsAClearError) {
  const RunResult r = RunHeed("headpose --help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--solver"), std::string::npos);
  const std::string cmd = "HEED_VISION_PLUGIN=/nonexistent/libheed_vision.so " +
                          std::string(HEED_BINARY) + " headpose --help 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 512> buf{};
  size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  EXPECT_EQ(WEXITSTATUS(status), 4);
  EXPECT_NE(
      out.find("/nonexistent/libheed_vision.so: cannot load the vision plugin (headpose, detect)"),
      std::string::npos)
      << out;
}

TEST(CliHeadpose, badarg) {
  ScratchDir dir;
  fs::create_directories(dir.Sub("empty"));
  const std::string out = dir.Sub("head.csv");
  RunResult r = RunHeed("headpose -q " + dir.Sub("empty") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no images"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  r = RunHeed("headpose -q " + dir.Sub("missing.mp4") + " --out " + out);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("missing.mp4"), std::string::npos) << r.output;
  r = RunHeed("headpose -q " + dir.Sub("empty") + " --out " + out + " --neutral-yaw auto");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--ego"), std::string::npos) << r.output;
  r = RunHeed("headpose -q " + dir.Sub("empty") + " --out " + out + " --solver pnp");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("unknown solver"), std::string::npos) << r.output;
  r = RunHeed("headpose eval -q --images " + dir.Sub("empty") + " --labels " + dir.Sub("no.csv"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no.csv"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}

// heed localise on real KITTI geometry: scans ray-cast from the labels of sequence 0013 (frames
// 0-29) written as velodyne .bin files, the label boxes as BOXES.csv; the detections come back
// near the box centres and feed heed track. Bad scans are errors naming the file.
TEST(CliLocaliseTest, KittiScansToDetectionsToTracks) {
  const std::string kitti = std::string(HEED_SOURCE_DIR) + "/../shared/data/kitti_tracking";
  ASSERT_TRUE(fs::is_directory(kitti)) << "../shared/data/kitti_tracking is missing";
  const std::string calib_path = kitti + "/calib/0013.txt";
  auto calib = io::ReadKittiCalib(calib_path);
  ASSERT_TRUE(calib.ok());
  auto labels = io::ReadKittiLabels(kitti + "/label_02/0013.txt");
  ASSERT_TRUE(labels.ok());
  ScratchDir dir;
  fs::create_directories(dir.Sub("velodyne"));
  std::string boxes = "t,frame,class,x1,y1,x2,y2,score\n";
  struct Truth {
    int frame;
    double x, y;
    bool scored;
  };
  std::vector<Truth> truth;
  const int frames = 30;
  for (int f = 0; f < frames; ++f) {
    std::vector<io::KittiObject> objects;
    for (const io::KittiObject& o : *labels) {
      if (o.frame == f) objects.push_back(o);
    }
    const auto cloud = perception::SynthesiseScan(objects, *calib, 1.65, {}, 11 + f);
    std::string bin;
    for (const Eigen::Vector3d& p : cloud) {
      const float v[4] = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()), 0.5f};
      bin.append(reinterpret_cast<const char*>(v), sizeof(v));
    }
    dir.Write(fmt::format("velodyne/{:06d}.bin", f), bin);
    for (const io::KittiObject& o : objects) {
      boxes +=
          fmt::format("{:.1f},{},{},{},{},{},{},0.9\n", 0.1 * f, f, o.type, o.x1, o.y1, o.x2, o.y2);
      truth.push_back(
          {f, o.Z, -o.X, o.occluded == 0 && o.truncated == 0 && std::hypot(o.X, o.Z) < 30});
    }
  }
  const std::string in = dir.Write("boxes.csv", boxes);
  const std::string out = dir.Sub("detections.csv");
  RunResult r = RunHeed("localise " + in + " --calib " + calib_path + " --clouds " +
                        dir.Sub("velodyne") + " --out " + out + " --ground-z -1.65");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("30 frames"), std::string::npos) << r.output;
  // Each scored truth has a detection of its frame within 0.3 m (a few may miss).
  std::vector<std::array<double, 3>> det;  // frame, x, y
  {
    std::istringstream ss(ReadFile(out));
    std::string line;
    std::getline(ss, line);
    EXPECT_EQ(line, "t,class,x_m,y_m,frame,points");
    while (std::getline(ss, line)) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      std::string x;
      while (std::getline(ls, x, ',')) f.push_back(x);
      ASSERT_EQ(f.size(), 6u) << line;
      det.push_back({std::stod(f[4]), std::stod(f[2]), std::stod(f[3])});
    }
  }
  size_t scored = 0, near = 0;
  for (const Truth& t : truth) {
    if (!t.scored) continue;
    ++scored;
    double best = 1e9;
    for (const auto& d : det) {
      if (static_cast<int>(d[0]) == t.frame)
        best = std::min(best, std::hypot(d[1] - t.x, d[2] - t.y));
    }
    near += best <= 0.3 ? 1 : 0;
  }
  ASSERT_GT(scored, 50u);
  EXPECT_GE(static_cast<double>(near) / static_cast<double>(scored), 0.9) << near << "/" << scored;
  // The detections are heed track's input.
  r = RunHeed("track -q " + out + " --out " + dir.Sub("objects.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GT(Lines(ReadFile(dir.Sub("objects.csv"))), 30u);

  // A truncated scan: the error names the file and the frame; nothing is written.
  const std::string cut = dir.Sub("velodyne/000007.bin");
  const std::string whole = ReadFile(cut);
  dir.Write("velodyne/000007.bin", whole.substr(0, whole.size() - 5));
  const std::string out2 = dir.Sub("d2.csv");
  r = RunHeed("localise " + in + " --calib " + calib_path + " --clouds " + dir.Sub("velodyne") +
              " --out " + out2);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("000007.bin: truncated"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("frame 7"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out2));
  // A missing scan, a missing folder, a bad boxes file.
  fs::remove(cut);
  r = RunHeed("localise " + in + " --calib " + calib_path + " --clouds " + dir.Sub("velodyne") +
              " --out " + out2);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("000007.bin: cannot open (no such file)"), std::string::npos) << r.output;
  r = RunHeed("localise " + in + " --calib " + calib_path + " --clouds " + dir.Sub("nowhere") +
              " --out " + out2);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no such folder"), std::string::npos) << r.output;
  const std::string bad = dir.Write("bad.csv", "t,frame,class,x1,y1,x2,y2\n0,0,car,5,1,nan,9\n");
  r = RunHeed("localise " + bad + " --calib " + calib_path + " --clouds " + dir.Sub("velodyne") +
              " --out " + out2);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.csv:2"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out2));
}

// heed detect with a tiny real Darknet model (every cell a car, src/testing/tiny_yolo.h) on two
// KITTI-named images: BOXES.csv with the known boxes, frames from the file names; bad input.
TEST(CliDetectTest, TinyModelOnImagesToBoxesCsv) {
  ScratchDir dir;
  const auto [cfg, weights] = heed::testing::WriteTinyYolo(dir);
  std::string ppm = "P6\n128 64\n255\n";
  ppm.append(128 * 64 * 3, '\x50');
  dir.Write("img/000003.ppm", ppm);
  dir.Write("img/000005.ppm", ppm);
  dir.Write("img/notes.txt", "not an image");
  const std::string model =
      " --yolo-cfg " + cfg + " --yolo-weights " + weights + " --input-size 32";
  const std::string out = dir.Sub("boxes.csv");
  RunResult r = RunHeed("detect " + dir.Sub("img") + model + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 images"), std::string::npos) << r.output;
  const std::string csv = ReadFile(out);
  EXPECT_EQ(csv.rfind("t,frame,class,x1,y1,x2,y2,score\n", 0), 0u) << csv;
  EXPECT_NE(csv.find("\n0.300000,3,car,0.0,0.0,36.0,44.0,1.000\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n0.500000,5,car,28.0,0.0,68.0,44.0,1.000\n"), std::string::npos) << csv;
  EXPECT_EQ(csv.find(",person,"), std::string::npos);
  // --names: the model's class 2 needs a third name.
  const std::string names = dir.Write("two.names", "person\nbicycle\n");
  r = RunHeed("detect " + dir.Sub("img") + model + " --names " + names + " --out " +
              dir.Sub("n.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("class id 2 but " + names + " has 2 names"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("n.csv")));
  // An unreadable image: named, nothing written.
  dir.Write("img/000004.png", "garbage, not a PNG");
  r = RunHeed("detect " + dir.Sub("img") + model + " --out " + dir.Sub("b.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("000004.png: cannot read the image"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("b.csv")));
  // No model; a folder without images; a missing folder.
  r = RunHeed("detect " + dir.Sub("img") + " --out " + dir.Sub("b.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no 2D detector model configured"), std::string::npos) << r.output;
  fs::create_directories(dir.Sub("empty"));
  r = RunHeed("detect " + dir.Sub("empty") + model + " --out " + dir.Sub("b.csv"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no images"), std::string::npos) << r.output;
  r = RunHeed("detect " + dir.Sub("nowhere") + model + " --out " + dir.Sub("b.csv"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no such folder"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("b.csv")));
}

// --- Hostile sizes (issue #14): clear errors or correct results, in bounded memory ----------
// Each run is the heed binary under `ulimit -v`: kHostileVmKb of address space (measured: one
// simulated drive's analysis runs in 100 MB of it, with a 40 MB GeoJSON of 10^6 vertices in
// 300 MB; docs/evaluation.md, Reliability).
constexpr long kHostileVmKb = 512L << 10;  // 512 MiB

// Drive A with `file` replaced by `content`, analysed with the study's model; the run's result.
class CliHostileTest : public CliTest {
 protected:
  RunResult AnalyzeWith(const ScratchDir& dir, const std::string& file, const std::string& content,
                        const std::string& extra = "") {
    fs::remove_all(dir.Sub("broken"));
    fs::remove_all(dir.Sub("out"));
    const std::string drive = BrokenDrive(dir, dir_->Sub("study/drive_A"), file, content);
    return RunHeedLimited(kHostileVmKb, "analyze -q " + drive + " --sites " + Sites() +
                                            " --model " + Model() + " --out " + dir.Sub("out") +
                                            " " + extra);
  }
  static std::string Model() {
    static const std::string path = [] {
      const std::string out = dir_->Sub("hostile_model");
      const RunResult r =
          RunHeed("analyze -q " + Drives() + "--sites " + Sites() + " --out " + out);
      EXPECT_EQ(r.exit_code, 0) << r.output;
      return out + "/model.json";
    }();
    return path;
  }
};

TEST_F(CliHostileTest, LongLinesAndAMillionColumns) {
  ScratchDir dir;
  const std::string head = ReadFile(dir_->Sub("study/drive_A/head.csv"));
  const size_t l2 = head.find('\n', head.find('\n') + 1) + 1;  // start of line 3
  // A 1 MB number in line 3: a clear one-line error quoting only its start.
  std::string text = head.substr(0, l2) + "1" + std::string(1 << 20, '7') + head.substr(l2);
  RunResult r = AnalyzeWith(dir, "head.csv", text);
  EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 500);
  EXPECT_EQ(Lines(r.output), 1u) << r.output.substr(0, 500);
  EXPECT_NE(r.output.find("head.csv:3: column 't': '1" + std::string(39, '7') + "... ("),
            std::string::npos)
      << r.output.substr(0, 500);
  EXPECT_NE(r.output.find(" bytes)' is not a number"), std::string::npos)
      << r.output.substr(0, 500);
  // A 20 MB line: over the reader's 16 MiB line limit.
  text = head.substr(0, l2) + std::string(20 << 20, '1') + "\n" + head.substr(l2);
  r = AnalyzeWith(dir, "head.csv", text);
  EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 500);
  EXPECT_NE(r.output.find("head.csv:3: line longer than 16 MiB"), std::string::npos)
      << r.output.substr(0, 500);
  EXPECT_FALSE(fs::exists(dir.Sub("out")));
  // A million extra columns in objects.csv (header and every row of the first 200): the same
  // cases as the same 200 rows without them.
  const std::string objects = ReadFile(dir_->Sub("study/drive_A/objects.csv"));
  size_t end = 0;
  for (int i = 0; i < 201; ++i) end = objects.find('\n', end) + 1;
  const std::string few = objects.substr(0, end);
  r = AnalyzeWith(dir, "objects.csv", few);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string expected = ReadFile(dir.Sub("out/cases.csv"));
  std::string extra_header, extra_row(1000000, ',');
  for (int i = 0; i < 1000000; ++i) extra_header += ",c" + std::to_string(i);
  std::string wide;
  for (size_t b = 0; b < few.size();) {
    const size_t e = few.find('\n', b);
    wide += few.substr(b, e - b) + (b == 0 ? extra_header : extra_row) + "\n";
    b = e + 1;
  }
  r = AnalyzeWith(dir, "objects.csv", wide);
  ASSERT_EQ(r.exit_code, 0) << r.output.substr(0, 500);
  EXPECT_EQ(ReadFile(dir.Sub("out/cases.csv")), expected);
}

TEST_F(CliHostileTest, DeepNestingIsAnErrorNotAStackOverflow) {
  ScratchDir dir;
  // drive.yaml and the tracker YAML (yaml-cpp recurses per level), model.json and the sites
  // GeoJSON (nlohmann parses iteratively) nested 100 000 deep.
  const std::string deep_flow = std::string(100000, '[') + std::string(100000, ']') + "\n";
  std::string deep_block;
  for (int i = 0; i < 3000; ++i) deep_block += std::string(static_cast<size_t>(i), ' ') + "- \n";
  for (const std::string& yaml : {deep_flow, "drive: " + deep_flow, "- " + deep_block}) {
    RunResult r = AnalyzeWith(dir, "drive.yaml", yaml);
    EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 300);
    EXPECT_EQ(Lines(r.output), 1u) << r.output.substr(0, 300);
    EXPECT_NE(r.output.find("drive.yaml"), std::string::npos) << r.output.substr(0, 300);
    const std::string cfg = dir.Write("tracker.yaml", "vehicle: " + yaml);
    r = RunHeedLimited(kHostileVmKb, "track -q " + dir_->Sub("study/drive_A/objects.csv") +
                                         " --config " + cfg + " --out " + dir.Sub("t.csv"));
    EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 300);
    EXPECT_NE(r.output.find("tracker.yaml"), std::string::npos) << r.output.substr(0, 300);
  }
  const std::string deep_json = std::string(1000000, '[') + std::string(1000000, ']');
  const std::string model = dir.Write("model.json", "{\"format\": " + deep_json + "}");
  RunResult r =
      RunHeedLimited(kHostileVmKb, "analyze -q " + dir_->Sub("study/drive_A") + " --sites " +
                                       Sites() + " --model " + model + " --out " + dir.Sub("o"));
  EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 300);
  EXPECT_NE(r.output.find("model.json"), std::string::npos) << r.output.substr(0, 300);
  const std::string sites = dir.Write("sites.geojson", deep_json);
  r = RunHeedLimited(kHostileVmKb, "analyze -q " + dir_->Sub("study/drive_A") + " --sites " +
                                       sites + " --model " + Model() + " --out " + dir.Sub("o"));
  EXPECT_EQ(r.exit_code, 2) << r.output.substr(0, 300);
  EXPECT_NE(r.output.find("sites.geojson"), std::string::npos) << r.output.substr(0, 300);
  EXPECT_FALSE(fs::exists(dir.Sub("o")));
}

TEST_F(CliHostileTest, SitePolygonWithAMillionVertices) {
  ScratchDir dir;
  // The study's sites plus a far-away site (no case there) whose ring has 10^6 vertices: the
  // same cases as with the study's sites alone, in bounded memory.
  auto sites = io::ReadSitesGeoJson(Sites());
  ASSERT_TRUE(sites) << sites.status().message();
  Site far;
  far.name = "far_away";
  Polygon ring;
  for (int i = 0; i < 1000000; ++i) {
    const double a = 2 * std::numbers::pi * i / 1000000.0;
    ring.vertices.push_back({1e6 + 100 * std::cos(a), 1e6 + 100 * std::sin(a)});
  }
  far.rings.push_back(std::move(ring));
  sites->push_back(std::move(far));
  const std::string big = dir.Sub("big.geojson");
  ASSERT_TRUE(io::WriteSitesGeoJson(big, *sites).ok());
  ASSERT_GT(fs::file_size(big), 20u << 20);
  const std::string args = "analyze -q " + dir_->Sub("study/drive_A") + " --model " + Model();
  RunResult r =
      RunHeedLimited(kHostileVmKb, args + " --sites " + Sites() + " --out " + dir.Sub("small"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The bound (docs/evaluation.md): the file (40 MB) + ~36 B per vertex, parsed into compact
  // tokens, not nlohmann's tree: 200 MiB of address space suffice (peak RSS measured 122 MB).
  r = RunHeedLimited(200L << 10, args + " --sites " + big + " --out " + dir.Sub("big"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadFile(dir.Sub("big/cases.csv")), ReadFile(dir.Sub("small/cases.csv")));
#if !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  // Below what the file needs: one line naming it (std::bad_alloc caught at the parser), exit 2,
  // nothing written; not an abort.
  r = RunHeedLimited(80L << 10, args + " --sites " + big + " --out " + dir.Sub("tight"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  const std::string prefix = "heed: error: " + big + ": too large to ";  // read or parse
  EXPECT_EQ(r.output.substr(0, prefix.size()), prefix) << r.output;
  EXPECT_NE(r.output.find(" in the memory available (" + std::to_string(fs::file_size(big)) +
                          " bytes)\n"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(Lines(r.output), 1u) << r.output;
  EXPECT_FALSE(fs::exists(dir.Sub("tight")));
#endif
}

// A folder staged whole (io::StagedDir, `heed ingest`): it appears in one step, replaces a
// previous one of the same names in one step (exchange), keeps files it does not write, and
// the next commit removes a staging folder a killed run left (its PID no longer runs).
TEST(OutputDirTest, StagedDirAppearsAndReplacesInOneStep) {
  ScratchDir dir;
  const std::string out = dir.Sub("drive");
  dir.Write(".drive.tmp-999999999/head.csv", "half");  // a killed run's staging folder
  {
    io::StagedDir s(out);
    ASSERT_TRUE(s.Add("head.csv", "h1\n").ok());
    ASSERT_TRUE(s.Add("sub/objects.csv", "o1\n").ok());
    EXPECT_FALSE(fs::exists(out));
    ASSERT_TRUE(s.Commit().ok());
  }
  EXPECT_EQ(ReadFile(out + "/head.csv"), "h1\n");
  EXPECT_EQ(ReadFile(out + "/sub/objects.csv"), "o1\n");
  EXPECT_FALSE(fs::exists(dir.Sub(".drive.tmp-999999999")));
  dir.Write("drive/.head.csv.tmp-999999999", "half");  // a temporary: not a foreign file
  {
    io::StagedDir s(out + "/");  // a trailing slash names the same folder
    ASSERT_TRUE(s.Add("head.csv", "h2\n").ok());
    ASSERT_TRUE(s.Add("sub/objects.csv", "o2\n").ok());
    ASSERT_TRUE(s.Commit().ok());
  }
  EXPECT_EQ(ReadFile(out + "/head.csv"), "h2\n");
  EXPECT_EQ(ReadFile(out + "/sub/objects.csv"), "o2\n");
  // The whole previous folder was swapped out (its temporary went with it).
  EXPECT_FALSE(fs::exists(out + "/.head.csv.tmp-999999999"));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.push_back(e.path().filename());
  EXPECT_EQ(names, std::vector<std::string>{"drive"});  // no staging folder left
  // A foreign file in the folder: kept, ours renamed in beside it.
  dir.Write("drive/run.bag", "recording");
  {
    io::StagedDir s(out);
    ASSERT_TRUE(s.Add("head.csv", "h3\n").ok());
    ASSERT_TRUE(s.Commit().ok());
  }
  EXPECT_EQ(ReadFile(out + "/head.csv"), "h3\n");
  EXPECT_EQ(ReadFile(out + "/run.bag"), "recording");
  // Not committed: nothing of it stays.
  {
    io::StagedDir s(dir.Sub("never"));
    ASSERT_TRUE(s.Add("head.csv", "x").ok());
  }
  EXPECT_FALSE(fs::exists(dir.Sub("never")));
  EXPECT_FALSE(fs::exists(dir.Sub(".never.tmp-" + std::to_string(::getpid()))));
  // A file where the folder should be: an error, the file untouched.
  dir.Write("file", "keep");
  io::StagedDir s(dir.Sub("file"));
  ASSERT_TRUE(s.Add("head.csv", "x").ok());
  EXPECT_FALSE(s.Commit().ok());
  EXPECT_EQ(ReadFile(dir.Sub("file")), "keep");
}

// `replaces`: files an earlier run of the same command left (analyze's detections.csv without
// --detections this time) do not stop the one-step swap; the new folder replaces the old whole.
// Without them such a file is foreign: kept, and the new files renamed in beside it.
TEST(OutputDirTest, StagedDirReplacesAnEarlierRunsFilesInOneStep) {
  ScratchDir dir;
  const std::string out = dir.Sub("analysis");
  dir.Write("analysis/cases.csv", "old\n");
  dir.Write("analysis/detections.csv", "old\n");
  struct stat before {};
  ASSERT_EQ(::stat(out.c_str(), &before), 0);
  {
    io::StagedDir s(out, {"cases.csv", "detections.csv"});
    ASSERT_TRUE(s.Add("cases.csv", "new\n").ok());
    ASSERT_TRUE(s.Commit().ok());
  }
  struct stat after {};
  ASSERT_EQ(::stat(out.c_str(), &after), 0);
  EXPECT_NE(before.st_ino, after.st_ino);  // a new folder, swapped in
  EXPECT_EQ(ReadFile(out + "/cases.csv"), "new\n");
  EXPECT_FALSE(fs::exists(out + "/detections.csv"));
  dir.Write("analysis/detections.csv", "old\n");
  {
    io::StagedDir s(out);
    ASSERT_TRUE(s.Add("cases.csv", "newer\n").ok());
    ASSERT_TRUE(s.Commit().ok());
  }
  struct stat kept {};
  ASSERT_EQ(::stat(out.c_str(), &kept), 0);
  EXPECT_EQ(kept.st_ino, after.st_ino);  // renamed in file by file
  EXPECT_EQ(ReadFile(out + "/cases.csv"), "newer\n");
  EXPECT_EQ(ReadFile(out + "/detections.csv"), "old\n");
}

// A run killed before its rename leaves `.NAME.tmp-PID`; the next complete write of NAME removes
// those whose PID no longer runs (999999999 is above any pid_max), not a live one's (PID 1).
TEST(OutputDirTest, StaleTemporariesOfKilledRunsAreRemoved) {
  ScratchDir dir;
  const std::string dead = dir.Write(".f.csv.tmp-999999999", "half");
  const std::string live = dir.Write(".f.csv.tmp-1", "half");
  ASSERT_TRUE(io::WriteFileAtomically(dir.Sub("f.csv"), "a\n").ok());
  EXPECT_EQ(ReadFile(dir.Sub("f.csv")), "a\n");
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  const std::string dead2 = dir.Write("out/.cases.csv.tmp-999999999", "half");
  io::StagedDir out(dir.Sub("out"));
  ASSERT_TRUE(out.Add("cases.csv", "b\n").ok());
  ASSERT_TRUE(out.Commit().ok());
  EXPECT_FALSE(fs::exists(dead2));
  EXPECT_EQ(ReadFile(dir.Sub("out/cases.csv")), "b\n");
}

}  // namespace
}  // namespace heed::cli
