#include "heed/core/csv_parts.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "src/testing/test_util.h"

namespace heed {
namespace {

using heed::testing::ScratchDir;

// "t,v" rows with times 0.5, 1.5, 2.5, ... in a fixed width, so that a row replaced by one of
// the same length leaves the parts where they were (`bad_line` holds `bad_row` instead).
std::string Row(double t) { return fmt::format("{:06.1f},7", t); }
std::string Rows(size_t rows, size_t bad_line = 0, const std::string& bad_row = "") {
  std::string s = "t,v\n";
  for (size_t i = 0; i < rows; ++i) {
    s += (i + 2 == bad_line ? bad_row : Row(static_cast<double>(i) + 0.5)) + "\n";
  }
  return s;
}

// Lowers the smallest part for the test, so that small files are split.
class SmallParts {
 public:
  explicit SmallParts(size_t bytes) : saved_(csv_internal::min_part_bytes) {
    csv_internal::min_part_bytes = bytes;
  }
  ~SmallParts() { csv_internal::min_part_bytes = saved_; }

 private:
  size_t saved_;
};

// Parses column t of every row into `times[part]`, as the drive-folder readers do.
Status ParseAll(const std::string& path, size_t n, std::vector<std::vector<double>>* times,
                bool strictly = true) {
  auto opened = CsvReader::Open(path);
  if (!opened) return opened.status();
  const std::vector<CsvPart> parts = SplitCsvRows(**opened, n);
  times->assign(parts.size(), {});
  std::vector<CsvPartInfo> infos;
  return ParseCsvParts(**opened, parts, &infos, 0, strictly,
                       [&](CsvReader& r, size_t k, CsvPartInfo* info) -> Status {
                         while (r.Next()) {
                           auto t = r.Double(0);
                           if (!t) return t.status();
                           if (info->rows > 0 && !(*t > info->last_t)) {
                             return r.RowError(0, "out of order within a part");
                           }
                           if (info->rows == 0) info->first_t = *t;
                           info->last_t = *t;
                           ++info->rows;
                           (*times)[k].push_back(*t);
                         }
                         return Status::Ok();
                       });
}

TEST(CsvPartsTest, PartsStartAtLinesAndCoverTheRows) {
  ScratchDir dir;
  const SmallParts small(64);
  const std::string text = Rows(500);
  const std::string path = dir.Write("a.csv", text);
  auto r = CsvReader::Open(path);
  ASSERT_TRUE(r) << r.status().message();
  const std::vector<CsvPart> parts = SplitCsvRows(**r, 4);
  ASSERT_EQ(parts.size(), 4u);
  EXPECT_EQ(parts.front().begin, std::string("t,v\n").size());
  EXPECT_EQ(parts.back().end, text.size());
  for (size_t k = 0; k < parts.size(); ++k) {
    EXPECT_LT(parts[k].begin, parts[k].end);
    EXPECT_EQ(text[parts[k].begin - 1], '\n') << k;
    if (k > 0) {
      EXPECT_EQ(parts[k].begin, parts[k - 1].end);
    }
  }
  EXPECT_EQ(CsvLineAt(path, parts[0].begin), 2u);
  EXPECT_EQ(CsvLineAt(path, text.size()), 502u);
  // Every row once, in order.
  std::vector<std::vector<double>> times;
  ASSERT_TRUE(ParseAll(path, 4, &times).ok());
  std::vector<double> all;
  for (const auto& p : times) all.insert(all.end(), p.begin(), p.end());
  ASSERT_EQ(all.size(), 500u);
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i], static_cast<double>(i) + 0.5);
}

TEST(CsvPartsTest, SmallFilesStayOnePart) {
  ScratchDir dir;
  const std::string path = dir.Write("a.csv", Rows(500));
  auto r = CsvReader::Open(path);
  ASSERT_TRUE(r);
  EXPECT_EQ(SplitCsvRows(**r, 8).size(), 1u);  // ~3 KB < 2 x 256 KiB
  const SmallParts small(64);
  EXPECT_EQ(SplitCsvRows(**r, 1).size(), 1u);
  EXPECT_GE(DefaultCsvParts(), 1u);
  EXPECT_LE(DefaultCsvParts(), 8u);
}

// Errors come out as the first in file order, with the line of the whole file: an order error
// at a part boundary, a bad field in a later part.
TEST(CsvPartsTest, ErrorsNameTheLineOfTheFile) {
  ScratchDir dir;
  const SmallParts small(64);
  std::vector<std::vector<double>> times;
  // Find where part 2 starts and put a time there that goes backwards.
  const std::string ok = dir.Write("ok.csv", Rows(500));
  auto r = CsvReader::Open(ok);
  ASSERT_TRUE(r);
  const std::vector<CsvPart> parts = SplitCsvRows(**r, 4);
  ASSERT_EQ(parts.size(), 4u);
  const size_t boundary = CsvLineAt(ok, parts[2].begin);
  const std::string back = dir.Write("back.csv", Rows(500, boundary, Row(1.0)));
  Status st = ParseAll(back, 4, &times);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), fmt::format("{}:{}: column 't': time goes backwards (1.000000 after "
                                      "{:.6f}); rows must be sorted by time",
                                      back, boundary, static_cast<double>(boundary) - 2.5));
  // The same time on both sides of the boundary: an error only when strictly increasing.
  const std::string dup =
      dir.Write("dup.csv", Rows(500, boundary, Row(static_cast<double>(boundary) - 2.5)));
  st = ParseAll(dup, 4, &times);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find(fmt::format(":{}: column 't': duplicate time", boundary)),
            std::string::npos)
      << st.message();
  EXPECT_TRUE(ParseAll(dup, 4, &times, false).ok());
  // A bad number inside the last part.
  const std::string bad = dir.Write("bad.csv", Rows(500, 480, "x,7"));
  st = ParseAll(bad, 4, &times);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), bad + ":480: column 't': 'x' is not a number");
}

}  // namespace
}  // namespace heed
