#include "heed/core/csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include <fmt/format.h>

#include "src/testing/test_util.h"

namespace heed {
namespace {

using testing::ScratchDir;

TEST(CsvTest, ColumnsByNameAndFields) {
  ScratchDir dir;
  const auto p = dir.Write("a.csv", "t, yaw_deg ,extra\r\n1.5,2,x\r\n\r\n2.5,-3e1,\"q,\"\"z\"\"\"\n");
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
  std::vector<std::string> inputs = {"0",         "-0",      "1600000000.0333", "12345678",
                                     "123456789", "0.1",     "-24.054",         "999999999999999",
                                     "1.",        ".5",      "00000000.25",     "1234567812345678"};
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
  EXPECT_FALSE(FastDecimal("1e5", "1e5" + 3, &x));          // exponents: slow path
  EXPECT_FALSE(FastDecimal("1234567812345678", "1234567812345678" + 16, &x));  // 16 digits
}

}  // namespace
}  // namespace heed
