#include "heed/core/csv.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "src/testing/test_util.h"

namespace heed {
namespace {

using testing::ScratchDir;

TEST(CsvTest, ColumnsByNameAndFields) {
  ScratchDir dir;
  const auto p =
      dir.Write("a.csv", "t, yaw_deg ,extra\r\n1.5,2,x\r\n\r\n2.5,-3e1,\"q,\"\"z\"\"\"\n");
  auto r = CsvReader::Open(p);
  ASSERT_TRUE(r) << r.status().message();
  CsvReader& c = **r;
  EXPECT_EQ(c.Column("yaw_deg"), 1);
  EXPECT_EQ(c.Column("nope"), -1);
  ASSERT_TRUE(c.Next());
  EXPECT_EQ(*c.Double(0), 1.5);
  EXPECT_EQ(c.line(), 2u);
  ASSERT_TRUE(c.Next());  // the blank line is skipped
  EXPECT_EQ(c.line(), 4u);
  EXPECT_EQ(*c.Double(1), -30.0);
  EXPECT_EQ(c.Field(2), "q,\"z\"");
  EXPECT_FALSE(c.Next());
  EXPECT_TRUE(c.status().ok());
}

// Integers: plain, "+3", integral floats ("3.0"); beyond long long an error, never a cast of an
// out-of-range double (undefined behaviour; found by boxes_csv_fuzz under UBSan).
TEST(CsvTest, IntegersAndOutOfRange_badarg) {
  ScratchDir dir;
  const auto p = dir.Write("i.csv", "n\n42\n+3\n3.0\n99999999999999999990\n-1e19\n1.5\n");
  auto r = CsvReader::Open(p);
  ASSERT_TRUE(r) << r.status().message();
  CsvReader& c = **r;
  for (long long want : {42LL, 3LL, 3LL}) {
    ASSERT_TRUE(c.Next());
    auto v = c.Int(0);
    ASSERT_TRUE(v) << v.status().message();
    EXPECT_EQ(*v, want);
  }
  for (int line : {5, 6, 7}) {
    ASSERT_TRUE(c.Next());
    auto v = c.Int(0);
    ASSERT_FALSE(v) << "line " << line << " gave " << *v;
    EXPECT_NE(v.status().message().find(fmt::format("i.csv:{}:", line)), std::string::npos)
        << v.status().message();
    EXPECT_NE(v.status().message().find("not an integer"), std::string::npos);
  }
}

// The fast integer scanner: at most 18 digits; a longer run is not a number for it (and its
// accumulation must not overflow: signed overflow found by objects_csv_fuzz under UBSan).
TEST(CsvTest, ScanIntegerLongRuns_badarg) {
  long long v = 0;
  const std::string ok = "-123456789012345678";
  EXPECT_EQ(ScanInteger(ok.data(), ok.data() + ok.size(), &v), ok.data() + ok.size());
  EXPECT_EQ(v, -123456789012345678LL);
  const std::string long_run(90, '5');
  EXPECT_EQ(ScanInteger(long_run.data(), long_run.data() + long_run.size(), &v), nullptr);
}

TEST(CsvTest, ParseDouble) {
  double v = 0;
  EXPECT_TRUE(ParseDouble(" +4.25 ", &v));
  EXPECT_EQ(v, 4.25);
  EXPECT_TRUE(ParseDouble("nan", &v));
  EXPECT_TRUE(std::isnan(v));
  EXPECT_TRUE(ParseDouble("-inf", &v));
  EXPECT_TRUE(std::isinf(v));
  EXPECT_FALSE(ParseDouble("abc", &v));
  EXPECT_FALSE(ParseDouble("1.5x", &v));
  EXPECT_FALSE(ParseDouble("", &v));
}

TEST(CsvTest, LongFileAcrossBufferBoundaries) {
  ScratchDir dir;
  std::string s = "t,v\n";
  for (int i = 0; i < 200000; ++i) s += std::to_string(i) + "," + std::to_string(i * 0.5) + "\n";
  auto r = CsvReader::Open(dir.Write("big.csv", s));
  ASSERT_TRUE(r);
  int n = 0;
  double sum = 0;
  while ((*r)->Next()) {
    EXPECT_EQ(*(*r)->Double(0), n);
    sum += *(*r)->Double(1);
    ++n;
  }
  EXPECT_TRUE((*r)->status().ok());
  EXPECT_EQ(n, 200000);
  EXPECT_DOUBLE_EQ(sum, 0.5 * 199999.0 * 200000.0 / 2.0);
}

TEST(CsvTest, Badarg) {
  ScratchDir dir;
  auto missing = CsvReader::Open(dir.Sub("none.csv"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find("none.csv: cannot open"), std::string::npos);

  auto empty = CsvReader::Open(dir.Write("empty.csv", ""));
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.status().message().find("empty file"), std::string::npos);

  auto r = CsvReader::Open(dir.Write("trunc.csv", "a,b,c\n1,2,3\n4,5\n"));
  ASSERT_TRUE(r);
  EXPECT_TRUE((*r)->Next());
  EXPECT_FALSE((*r)->Next());
  EXPECT_NE((*r)->status().message().find("trunc.csv:3: row has 2 fields, header has 3"),
            std::string::npos)
      << (*r)->status().message();

  auto t = CsvReader::Open(dir.Write("text.csv", "a\nhello\n"));
  ASSERT_TRUE(t);
  ASSERT_TRUE((*t)->Next());
  auto v = (*t)->Double(0);
  ASSERT_FALSE(v);
  EXPECT_EQ(v.status().message(), dir.Sub("text.csv") + ":2: column 'a': 'hello' is not a number");

  auto q = CsvReader::Open(dir.Write("quote.csv", "a\n\"open\n"));
  ASSERT_TRUE(q);
  EXPECT_FALSE((*q)->Next());
  EXPECT_NE((*q)->status().message().find("unterminated"), std::string::npos);

  auto h = CsvReader::Open(dir.Write("hdr.csv", "a,,b\n"));
  ASSERT_FALSE(h);
  EXPECT_NE(h.status().message().find("header column 2 has no name"), std::string::npos);
}

}  // namespace
}  // namespace heed

namespace heed {
namespace {

// The fast path must give the same bits as std::from_chars wherever it answers.
TEST(CsvTest, FastDecimalMatchesFromChars) {
  std::mt19937_64 rng(3);
  std::vector<std::string> inputs = {"0",         "-0",  "1600000000.0333", "12345678",
                                     "123456789", "0.1", "-24.054",         "999999999999999",
                                     "1.",        ".5",  "00000000.25",     "1234567812345678"};
  for (int i = 0; i < 20000; ++i) {
    const double v = std::uniform_real_distribution<double>(-1e9, 2e9)(rng);
    inputs.push_back(fmt::format("{:.{}f}", v, static_cast<int>(rng() % 7)));
  }
  size_t fast = 0;
  for (const std::string& s : inputs) {
    double a = 0, b = 0;
    const bool ok = FastDecimal(s.data(), s.data() + s.size(), &a);
    ASSERT_TRUE(ParseDouble(s, &b) || !ok) << s;
    if (ok) {
      ++fast;
      EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0) << s << " " << a << " " << b;
    }
  }
  EXPECT_GT(fast, inputs.size() * 9 / 10);
  double x = 0;
  EXPECT_FALSE(FastDecimal("1e5", "1e5" + 3, &x));  // exponents: slow path
  EXPECT_FALSE(FastDecimal("1234567812345678", "1234567812345678" + 16, &x));  // 16 digits
}

}  // namespace
}  // namespace heed

namespace heed {
namespace {

// The SWAR parser reads past `end` (into padding): it must ignore whatever lies there and give
// exactly ScanDecimal's answer (value bits and stop position) for every input.
TEST(CsvTest, ScanDecimalPaddedMatchesScanDecimal) {
  std::mt19937_64 rng(5);
  std::vector<std::string> inputs = {"",
                                     "-",
                                     ".",
                                     "1.",
                                     ".5",
                                     "-0",
                                     "0",
                                     "12345678",
                                     "1234567",
                                     "-1.760",
                                     "123456789.5",
                                     "1600000000.0333",
                                     "999999999999999",
                                     "1234567812345678",
                                     "1.2.3",
                                     "1e5",
                                     " 1",
                                     "+1",
                                     "-.5",
                                     "00000000.25",
                                     "7.",
                                     "-12345678.1234567",
                                     "0.000000000000001"};
  const char alphabet[] = "0123456789.-,e ";
  for (int i = 0; i < 50000; ++i) {
    std::string s;
    const int len = static_cast<int>(rng() % 20);
    for (int k = 0; k < len; ++k) s.push_back(alphabet[rng() % (i % 2 == 0 ? 11 : 15)]);
    inputs.push_back(s);
    const double v = std::uniform_real_distribution<double>(-1e6, 2e9)(rng);
    inputs.push_back(fmt::format("{:.{}f}", v, static_cast<int>(rng() % 8)));
  }
  for (const std::string& s : inputs) {
    for (const char* tail : {"", ",", "99999999", "\n123", ".5"}) {
      std::string buf = s + tail + std::string(16, '7');  // digits in the padding, too
      const char* p = buf.data();
      const char* end = p + s.size();
      double a = -1, b = -1;
      const char* ra = ScanDecimal(p, end, &a);
      const char* rb = ScanDecimalPadded(p, end, &b);
      ASSERT_EQ(ra == nullptr, rb == nullptr) << "'" << s << "' + '" << tail << "'";
      if (ra == nullptr) continue;
      EXPECT_EQ(ra - p, rb - p) << s;
      EXPECT_EQ(std::memcmp(&a, &b, sizeof a), 0) << s << " " << a << " " << b;
    }
  }
}

// NextPlanned: plain rows in one pass; anything else through the general path with the same
// values and the same errors as Next().
TEST(CsvTest, NextPlannedFastAndGeneralPaths) {
  ScratchDir dir;
  const std::string long_row = "9," + std::string(70, '1') + ",x,1.5\n";  // > 64 bytes
  const auto path = dir.Write("p.csv",
                              "t,v,name,w\n"
                              "1.5,-2.25,car,3\n"
                              "2,1e1,bus,4\n"                   // exponent: general path
                              "\r\n"                            // blank: skipped
                              "3,\"4\",\"a,b\",5\r\n"           // quoted: general path
                              "4,,van,6\n"                      // empty number: general path
                                  + long_row + "5,6.5,ped,7");  // last line without a newline
  auto r = CsvReader::Open(path);
  ASSERT_TRUE(r) << r.status().message();
  CsvReader& c = **r;
  RowPlan plan(c.header().size());
  plan.Set(0, RowPlan::Kind::kDouble, 0);
  plan.Set(1, RowPlan::Kind::kDouble, 1);
  plan.Set(2, RowPlan::Kind::kText, 0);
  plan.Set(3, RowPlan::Kind::kInt, 0);
  PlannedRow row;
  bool fast = false;
  struct Want {
    bool fast;
    size_t line;
    double t;
  };
  const Want want[] = {{true, 2, 1.5}, {false, 3, 2}, {false, 5, 3},
                       {false, 6, 4},  {false, 7, 9}, {true, 8, 5}};
  for (const Want& w : want) {
    ASSERT_TRUE(c.NextPlanned(plan, &row, &fast)) << c.status().message();
    EXPECT_EQ(fast, w.fast) << w.line;
    EXPECT_EQ(c.line(), w.line);
    if (fast) {
      EXPECT_EQ(row.d[0], w.t);
    } else {
      EXPECT_EQ(*c.Double(0), w.t);
    }
  }
  // The first row's values and the last row's.
  EXPECT_EQ(row.d[1], 6.5);
  EXPECT_EQ(row.s[0], "ped");
  EXPECT_EQ(row.i[0], 7);
  EXPECT_FALSE(c.NextPlanned(plan, &row, &fast));
  EXPECT_TRUE(c.status().ok());

  // Too few and too many fields: the same message as Next().
  for (const char* bad : {"t,v\n1,2\n3\n", "t,v\n1,2\n3,4,5\n"}) {
    const auto p2 = dir.Write("bad.csv", bad);
    auto a = CsvReader::Open(p2);
    auto b = CsvReader::Open(p2);
    ASSERT_TRUE(a && b);
    RowPlan pl((*a)->header().size());
    pl.Set(0, RowPlan::Kind::kDouble, 0);
    pl.Set(1, RowPlan::Kind::kDouble, 1);
    ASSERT_TRUE((*a)->NextPlanned(pl, &row, &fast));
    EXPECT_TRUE(fast);
    ASSERT_TRUE((*b)->Next());
    EXPECT_FALSE((*a)->NextPlanned(pl, &row, &fast));
    EXPECT_FALSE((*b)->Next());
    EXPECT_FALSE((*a)->status().ok());
    EXPECT_EQ((*a)->status().message(), (*b)->status().message());
    EXPECT_NE((*a)->status().message().find("bad.csv:3:"), std::string::npos)
        << (*a)->status().message();
  }
}

}  // namespace
}  // namespace heed

namespace heed {
namespace {

// The row estimate for reserving: close to the truth, and it reads ahead without consuming.
TEST(CsvTest, EstimateRemainingRowsConsumesNothing) {
  ScratchDir dir;
  std::string s = "t,v\n";
  // Rows of one length (the estimate is from the next line's length).
  for (int i = 0; i < 50000; ++i) s += fmt::format("{:.4f},{:09.3f}\n", 1.6e9 + i, 0.5 * i);
  const auto path = dir.Write("rows.csv", s);
  auto r = CsvReader::Open(path);
  ASSERT_TRUE(r);
  const size_t est = (*r)->EstimateRemainingRows();
  EXPECT_GE(est, 50000u);
  EXPECT_LE(est, 50000u * 12 / 10 + 16);
  ASSERT_TRUE((*r)->Next());
  EXPECT_EQ(*(*r)->Double(0), 1.6e9);
  EXPECT_EQ((*r)->line(), 2u);
  // A part of the file: the estimate is of the part, and a fresh range reader reads ahead.
  const size_t half = s.find('\n', s.size() / 2) + 1;
  auto part = CsvReader::OpenRange(path, (*r)->header(), half, s.size(), 0);
  ASSERT_TRUE(part);
  const size_t rows_after = static_cast<size_t>(std::count(s.begin() + half, s.end(), '\n'));
  const size_t pe = (*part)->EstimateRemainingRows();
  EXPECT_GE(pe, rows_after * 9 / 10);
  EXPECT_LE(pe, rows_after * 12 / 10 + 16);
  ASSERT_TRUE((*part)->Next());
  EXPECT_NE((*part)->Field(0), "");
  while ((*r)->Next()) {
  }
  EXPECT_EQ((*r)->EstimateRemainingRows(), 0u);  // at the end
}

}  // namespace
}  // namespace heed
