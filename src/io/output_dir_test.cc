#include "heed/io/output_dir.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <thread>

#include "src/testing/test_util.h"

namespace heed::io {
namespace {

using heed::testing::ReadFile;
using heed::testing::ScratchDir;
namespace fs = std::filesystem;

mode_t LinkMode(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0 ? st.st_mode : 0;
}

TEST(OutputStream, ARegularFileIsReplacedWholeAndASymlinkKept) {
  ScratchDir d;
  const std::string target = d.Write("real.csv", "old\n");
  const std::string link = d.Sub("link.csv");
  fs::create_symlink(target, link);
  {
    auto out = OutputStream::Open(link);
    ASSERT_TRUE(out.ok()) << out.status().message();
    EXPECT_TRUE((*out)->atomic());
    ASSERT_TRUE((*out)->Write(std::string(100000, 'x')).ok());
    EXPECT_EQ(ReadFile(target), "old\n");  // nothing in place until Commit()
    ASSERT_TRUE((*out)->Commit().ok());
  }
  EXPECT_TRUE(S_ISLNK(LinkMode(link)));  // the symlink stays, its target is written
  EXPECT_EQ(ReadFile(target), std::string(100000, 'x'));
  {
    auto out = OutputStream::Open(target);
    ASSERT_TRUE(out.ok());
    ASSERT_TRUE((*out)->Write("half").ok());
  }  // not committed: the previous file stays, no temporary
  EXPECT_EQ(ReadFile(target), std::string(100000, 'x'));
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(d.path())) ++entries;
  EXPECT_EQ(entries, 2u);
}

TEST(OutputStream, AUnixSocketIsConnectedToAndKept) {
  ScratchDir d;
  const std::string path = d.Sub("sock");
  const int srv = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(srv, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  ASSERT_LT(path.size(), sizeof(addr.sun_path));
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(srv, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  ASSERT_EQ(::listen(srv, 1), 0);
  std::string got;
  std::thread reader([&] {
    const int c = ::accept(srv, nullptr, nullptr);
    if (c < 0) return;
    char buf[4096];
    ssize_t n = 0;
    while ((n = ::read(c, buf, sizeof(buf))) > 0) got.append(buf, static_cast<size_t>(n));
    ::close(c);
  });
  const std::string content(300000, 'y');
  const Status st = WriteFileAtomically(path, content);
  reader.join();
  ::close(srv);
  EXPECT_TRUE(st.ok()) << st.message();
  EXPECT_TRUE(S_ISSOCK(LinkMode(path)));
  EXPECT_EQ(got, content);
}

TEST(OutputStream, FoldersAndMissingFoldersAreErrors) {
  ScratchDir d;
  EXPECT_EQ(WriteOutput(d.path(), "x").code(), ErrorCode::kIo);
  const Status st = WriteOutput(d.Sub("no/such/file.csv"), "x");
  EXPECT_EQ(st.code(), ErrorCode::kIo);
  EXPECT_NE(st.message().find("does not exist"), std::string::npos) << st.message();
}

TEST(InputFiles, AnOutputThatIsAnInputByAnyNameIsRefused) {
  ScratchDir d;
  const std::string in = d.Write("a/in.csv", "x\n");
  fs::create_symlink(in, d.Sub("alias.csv"));
  ASSERT_EQ(::link(in.c_str(), d.Sub("hard.csv").c_str()), 0);
  InputFiles inputs;
  inputs.Add(in);
  inputs.Add(d.Sub("does-not-exist"));
  for (const std::string& out : {in, d.Sub("alias.csv"), d.Sub("hard.csv"), d.Sub("a/../a/in.csv")}) {
    const Status st = inputs.CheckOutput(out, "--out");
    EXPECT_EQ(st.code(), ErrorCode::kInvalidInput) << out;
    EXPECT_NE(st.message().find("is the input " + in), std::string::npos) << st.message();
  }
  EXPECT_TRUE(inputs.CheckOutput("-").ok());
  EXPECT_TRUE(inputs.CheckOutput(d.Sub("new.csv")).ok());
  // A folder that would be replaced and holds an input.
  EXPECT_EQ(inputs.Find(d.Sub("a")), in);
  EXPECT_EQ(inputs.Find(d.Sub("alias.csv")), "");  // replacing a symlink leaves its target
  // A folder's files with `with_files`.
  InputFiles folder;
  folder.Add(d.Sub("a"), true);
  EXPECT_FALSE(folder.CheckOutput(in).ok());
}

TEST(StagedDir, AnInputAmongTheReplacedEntriesIsRefusedBeforeAnythingMoves) {
  ScratchDir d;
  const std::string out = d.Sub("out");
  const std::string model = d.Write("out/model.json", "previous\n");
  d.Write("out/cases.csv", "previous cases\n");
  StagedDir staged(out, {"model.json"});
  InputFiles inputs;
  inputs.Add(model);
  staged.Protect(std::move(inputs));
  ASSERT_TRUE(staged.Add("cases.csv", "new cases\n").ok());
  const Status st = staged.Commit();
  EXPECT_EQ(st.code(), ErrorCode::kInvalidInput);
  EXPECT_EQ(ReadFile(model), "previous\n");
  EXPECT_EQ(ReadFile(out + "/cases.csv"), "previous cases\n");
}

TEST(StagedDir, BesideOtherFilesEachEntryIsSwappedAndTheRestKept) {
  ScratchDir d;
  const std::string out = d.Sub("out");
  d.Write("out/keep.txt", "mine\n");
  d.Write("out/cases.csv", "old\n");
  d.Write("out/figs/a.svg", "old svg\n");
  StagedDir staged(out);
  ASSERT_TRUE(staged.Add("cases.csv", "new\n").ok());
  ASSERT_TRUE(staged.Add("figs/b.svg", "new svg\n").ok());
  ASSERT_TRUE(staged.Add("drivers.csv", "drivers\n").ok());
  ASSERT_TRUE(staged.Commit().ok());
  EXPECT_EQ(ReadFile(out + "/keep.txt"), "mine\n");
  EXPECT_EQ(ReadFile(out + "/cases.csv"), "new\n");
  EXPECT_EQ(ReadFile(out + "/drivers.csv"), "drivers\n");
  EXPECT_FALSE(fs::exists(out + "/figs/a.svg"));  // the folder swapped as a whole
  EXPECT_EQ(ReadFile(out + "/figs/b.svg"), "new svg\n");
  for (const auto& e : fs::directory_iterator(d.path())) {
    EXPECT_EQ(e.path().filename().string(), "out") << e.path();  // no staging left
  }
}

}  // namespace
}  // namespace heed::io
