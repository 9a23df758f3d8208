// End-to-end tests of where heed writes (issues #22 items 6-7, #23): `-` streams to stdout, a
// FIFO or a device node is written in place and never replaced, a reader closing the pipe is a
// quiet exit, no output may be an input, an output folder that cannot be fully replaced is left
// exactly as it was, a symlinked --out is resolved and said so.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

#include "src/testing/test_util.h"

namespace heed::cli {
namespace {

using heed::testing::ReadFile;
using heed::testing::RunHeed;
using heed::testing::RunResult;
using heed::testing::RunShell;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

mode_t ModeOf(const std::string& path, bool follow = false) {
  struct stat st {};
  if ((follow ? ::stat(path.c_str(), &st) : ::lstat(path.c_str(), &st)) != 0) return 0;
  return st.st_mode;
}

// Every file under `dir` (relative name -> content), for "left exactly as it was".
std::map<std::string, std::string> Snapshot(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    m[rel] = e.is_regular_file() ? ReadFile(e.path().string()) : std::string("<folder>");
  }
  return m;
}

// A small simulated study: drive folders (study/) and the same as ROS 1 bags (bags/).
class OutputsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir();
    RunResult r = RunHeed("simulate --quiet --seed 1 --out " + dir_->Sub("study"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunHeed("simulate --quiet --seed 1 --format bag --out " + dir_->Sub("bags"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    // The reference: --jsonl to a regular file.
    r = RunHeed("inspect -q " + Bag() + " --jsonl " + dir_->Sub("ref.jsonl"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    ASSERT_GT(ReadFile(dir_->Sub("ref.jsonl")).size(), size_t{1} << 20);  // more than a pipe holds
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Bag() { return dir_->Sub("bags/drive_A.bag"); }
  static std::string Drive() { return dir_->Sub("study/drive_A"); }
  // All seven drives but A (analyze needs several to fit its classifier).
  static std::string OtherDrives() {
    std::string s;
    for (const char* d : {"B", "C", "D", "E", "F", "G"}) {
      s += " " + dir_->Sub(std::string("study/drive_") + d);
    }
    return s;
  }
  static std::string Reference() { return ReadFile(dir_->Sub("ref.jsonl")); }
  static ScratchDir* dir_;
};
ScratchDir* OutputsTest::dir_ = nullptr;

TEST_F(OutputsTest, DashStreamsToStdoutByteForByteWithMessagesOnStderr) {
  ScratchDir d;
  const std::string out = d.Sub("stdout"), err = d.Sub("stderr");
  RunResult r = RunShell(fmt::format("(cd {} && {} inspect {} --jsonl - >{} 2>{})", d.path(),
                                     HEED_BINARY, Bag(), out, err));
  ASSERT_EQ(r.exit_code, 0) << ReadFile(err);
  EXPECT_EQ(ReadFile(out), Reference());
  EXPECT_NE(ReadFile(err).find("wrote "), std::string::npos) << ReadFile(err);  // on stderr
  EXPECT_FALSE(fs::exists(d.Sub("-")));  // no file named "-"
  // monitor --events - and track --out - the same as their files.
  const std::string ev = d.Sub("events.csv");
  r = RunHeed("monitor -q " + Drive() + " --events " + ev);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunShell(fmt::format("({} monitor -q {} --events - >{} 2>{})", HEED_BINARY, Drive(), out,
                           err));
  ASSERT_EQ(r.exit_code, 0) << ReadFile(err);
  EXPECT_EQ(ReadFile(out), ReadFile(ev));
  EXPECT_GT(ReadFile(ev).size(), 40u);
  const std::string dets = d.Write("dets.csv", "t,class,x_m,y_m\n0,car,10,2\n0.1,car,10.5,2\n"
                                               "0.2,car,11,2\n0.3,car,11.5,2\n");
  r = RunHeed("track -q " + dets + " --out " + d.Sub("objects.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunShell(fmt::format("({} track {} --out - >{} 2>{})", HEED_BINARY, dets, out, err));
  ASSERT_EQ(r.exit_code, 0) << ReadFile(err);
  EXPECT_EQ(ReadFile(out), ReadFile(d.Sub("objects.csv")));
  EXPECT_NE(ReadFile(err).find("tracked states"), std::string::npos) << ReadFile(err);
  // Two outputs cannot both be stdout.
  r = RunHeed("monitor -q " + Drive() + " --events - --stats -");
  EXPECT_EQ(r.exit_code, 2) << r.output;
}

TEST_F(OutputsTest, AFifoReadByAnotherProcessReceivesTheStream) {
  ScratchDir d;
  const std::string fifo = d.Sub("fifo"), got = d.Sub("got");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // The reader gives up after 60 s (what a heed that replaces the FIFO leaves it doing).
  const RunResult r = RunShell(fmt::format(
      "timeout 60 cat {0} >{1} & {2} inspect -q {3} --jsonl {0}; s=$?; wait; exit $s", fifo, got,
      HEED_BINARY, Bag()));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(S_ISFIFO(ModeOf(fifo))) << "the FIFO was replaced";
  EXPECT_EQ(ReadFile(got), Reference());
}

TEST_F(OutputsTest, ACharacterDeviceSurvivesAsADevice) {
  ScratchDir d;
  // A node of /dev/null's numbers under a temporary folder (root), else /dev/null itself.
  std::string node = d.Sub("null");
  if (::mknod(node.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) node = "/dev/null";
  const std::string link = d.Sub("link");
  fs::create_symlink(node, link);
  for (const std::string& args :
       {fmt::format("inspect -q {} --jsonl {}", Bag(), node),
        fmt::format("inspect -q {} --jsonl {}", Bag(), link),
        fmt::format("monitor -q {} --events {} --stats {}", Drive(), node, link),
        fmt::format("track -q {} --out {}",
                    d.Write("dets.csv", "t,class,x_m,y_m\n0,car,10,2\n"), node)}) {
    const RunResult r = RunHeed(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.output;
    struct stat st {};
    ASSERT_EQ(::lstat(node.c_str(), &st), 0) << args;
    EXPECT_TRUE(S_ISCHR(st.st_mode)) << args << ": the device node was replaced";
    EXPECT_EQ(st.st_rdev, makedev(1, 3)) << args;
    EXPECT_TRUE(S_ISLNK(ModeOf(link))) << args << ": the symlink was replaced";
  }
  // No temporaries beside the node.
  for (const auto& e : fs::directory_iterator(d.path())) {
    EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
  }
  // A report is a page with a figures folder: refused onto a device, not written there.
  const RunResult r = RunHeed("report -q " + d.path() + " --out " + node);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(S_ISCHR(ModeOf(node)));
}

TEST_F(OutputsTest, HeadClosingThePipeIsAQuietExit) {
  ScratchDir d;
  const std::string first = d.Sub("first"), err = d.Sub("err");
  const RunResult r = RunShell(fmt::format(
      "bash -c 'set -o pipefail; {} inspect -q {} --jsonl - 2>{} | head -1 >{}; echo \"status "
      "${{PIPESTATUS[0]}}\"'",
      HEED_BINARY, Bag(), err, first));
  EXPECT_EQ(r.output, "status 0\n");  // heed's own exit status
  EXPECT_EQ(ReadFile(err), "");       // no message, no sanitizer report
  const std::string ref = Reference();
  EXPECT_EQ(ReadFile(first), ref.substr(0, ref.find('\n') + 1));
  // The table to a closed pipe, too.
  const RunResult t = RunShell(fmt::format(
      "bash -c '{} inspect {} 2>{} | head -c 10 >/dev/null; echo \"status ${{PIPESTATUS[0]}}\"'",
      HEED_BINARY, Bag(), err));
  EXPECT_EQ(t.output, "status 0\n");
  EXPECT_EQ(ReadFile(err), "");
}

TEST_F(OutputsTest, AnOutputOverItsOwnInputIsRefusedAndTheInputKept) {
  ScratchDir d;
  const std::string bag = d.Sub("r.bag");
  fs::copy_file(Bag(), bag);
  const std::string before = ReadFile(bag);
  fs::create_symlink(bag, d.Sub("alias.bag"));
  ASSERT_EQ(::link(bag.c_str(), d.Sub("hard.bag").c_str()), 0);
  const std::string drive = d.Sub("drive");
  fs::copy(Drive(), drive, fs::copy_options::recursive);
  const std::string head = ReadFile(drive + "/head.csv");
  const std::string dets = d.Write("dets.csv", "t,class,x_m,y_m\n0,car,10,2\n");
  for (const std::string& args : {
           fmt::format("inspect {} --jsonl {}", bag, bag),
           fmt::format("inspect {} --jsonl {}", bag, d.Sub("alias.bag")),
           fmt::format("inspect {} --jsonl {}", bag, d.Sub("hard.bag")),
           fmt::format("inspect {} --jsonl {}/./r.bag", bag, d.path()),
           fmt::format("ingest {} --topics {}/bags/topics.yaml --out {}", bag, dir_->path(), bag),
           fmt::format("track {} --out {}", dets, dets),
           fmt::format("monitor {} --events {}/head.csv", drive, drive),
           fmt::format("monitor {} --events {}/e.csv --stats {}/ego.csv", drive, d.path(), drive),
       }) {
    const RunResult r = RunHeed(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_NE(r.output.find("is the input"), std::string::npos) << r.output;
  }
  EXPECT_EQ(ReadFile(bag), before);
  EXPECT_TRUE(S_ISLNK(ModeOf(d.Sub("alias.bag"))));
  EXPECT_EQ(ReadFile(dets), "t,class,x_m,y_m\n0,car,10,2\n");
  EXPECT_EQ(ReadFile(drive + "/head.csv"), head);
  // analyze --model OUT/model.json --out OUT would replace the model it reads.
  const std::string out = d.Sub("analysis");
  RunResult r = RunHeed("analyze -q " + drive + OtherDrives() + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto analysis = Snapshot(out);
  r = RunHeed("analyze -q " + drive + OtherDrives() + " --model " + out + "/model.json --out " +
              out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("would replace the input"), std::string::npos) << r.output;
  EXPECT_EQ(Snapshot(out), analysis);
  // Beside the inputs is fine: an output folder that holds a drive keeps it.
  r = RunHeed("analyze -q " + drive + OtherDrives() + " --out " + drive);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadFile(drive + "/head.csv"), head);
  EXPECT_TRUE(fs::exists(drive + "/cases.csv"));
}

// Issue #22 item 6: a shared sticky (1777) folder with another user's file and a root-owned
// model.json, analysed into by an unprivileged user. model.json cannot be replaced, so nothing
// may be: the folder stays exactly as it was (today's main: exit 4 with the new cases.csv,
// drivers.csv, analysis.json beside the old model.json).
TEST_F(OutputsTest, AStickyFolderThatCannotBeFullyReplacedIsLeftAsItWas) {
  if (::geteuid() != 0) {
    GTEST_SKIP() << "needs root to make another user's files and run heed as nobody (CI is root)";
  }
  ScratchDir d;
  const std::string pub = d.Sub("pub"), shared = pub + "/shared";
  fs::create_directories(shared);
  fs::permissions(pub, fs::perms::all | fs::perms::sticky_bit);
  fs::permissions(shared, fs::perms::all | fs::perms::sticky_bit);
  d.Write("pub/shared/model.json", "{\"method\": \"paper\"}\n");  // root's
  d.Write("pub/shared/notes.txt", "another user's\n");
  ASSERT_EQ(::chown((shared + "/notes.txt").c_str(), 12345, 12345), 0);
  const auto before = Snapshot(shared);
  const RunResult r = RunShell(fmt::format(
      "setpriv --reuid=65534 --regid=65534 --clear-groups {} analyze -q {}{} --out {}",
      HEED_BINARY, Drive(), OtherDrives(), shared));
  EXPECT_EQ(r.exit_code, 4) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_NE(r.output.find("left as it was"), std::string::npos) << r.output;
  EXPECT_EQ(Snapshot(shared), before);
  // No staging folder left beside it.
  for (const auto& e : fs::directory_iterator(pub)) {
    EXPECT_EQ(e.path().filename().string(), "shared") << e.path();
  }
  // The same user into a folder of its own: written.
  const std::string own = pub + "/own";
  const RunResult ok = RunShell(fmt::format(
      "setpriv --reuid=65534 --regid=65534 --clear-groups {} analyze -q {}{} --out {}",
      HEED_BINARY, Drive(), OtherDrives(), own));
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_TRUE(fs::exists(own + "/cases.csv"));
}

TEST_F(OutputsTest, ASymlinkedOutIsResolvedAndSaidSo) {
  ScratchDir d;
  const std::string real = d.Sub("real"), link = d.Sub("link");
  fs::create_directories(real);
  fs::create_symlink(real, link);
  RunResult r = RunHeed("analyze " + Drive() + OtherDrives() + " --out " + link);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("is a symlink: writing to " + fs::canonical(real).string()),
            std::string::npos)
      << r.output;
  EXPECT_TRUE(S_ISLNK(ModeOf(link)));
  EXPECT_TRUE(fs::exists(real + "/cases.csv"));
  // Again (a previous analysis there, swapped): still the symlink, still the target.
  r = RunHeed("analyze -q " + Drive() + OtherDrives() + " --out " + link);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(S_ISLNK(ModeOf(link)));
  EXPECT_TRUE(fs::exists(real + "/cases.csv"));
  // A dangling symlink is refused.
  fs::create_symlink(d.Sub("nowhere"), d.Sub("dangling"));
  r = RunHeed("analyze -q " + Drive() + OtherDrives() + " --out " + d.Sub("dangling"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(S_ISLNK(ModeOf(d.Sub("dangling"))));
}

}  // namespace
}  // namespace heed::cli
