// A streaming CSV reader: fixed-size buffer, fields as views, numbers via std::from_chars.
// Columns are found by name in the header row (docs/method.md M2).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/status.h"

namespace heed {

// Clinger's fast path: a plain decimal with at most 15 significant digits is an exact integer
// over an exact power of ten, so one IEEE division gives the correctly rounded double, the same
// bits as std::from_chars. Returns false for anything else (exponents, long mantissas, nan).
namespace csv_internal {
inline constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                    1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
// Eight ASCII digits at p (which must have 8 readable bytes): SWAR check and value.
inline bool EightDigits(const char* p, uint64_t* value) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  if ((((v & 0xF0F0F0F0F0F0F0F0ull) |
        (((v + 0x0606060606060606ull) & 0xF0F0F0F0F0F0F0F0ull) >> 4)) != 0x3333333333333333ull)) {
    return false;
  }
  v = (v & 0x0F0F0F0F0F0F0F0Full) * 2561 >> 8;
  v = (v & 0x00FF00FF00FF00FFull) * 6553601 >> 16;
  *value = static_cast<uint32_t>((v & 0x0000FFFF0000FFFFull) * 42949672960001ull >> 32);
  return true;
}
}  // namespace csv_internal

// Parses a plain decimal ("-12.345", at most 15 significant digits, no exponent) that starts at
// p and returns the pointer just after it, or nullptr when the text there is not one (then the
// full parser decides). Stops at the first byte that cannot continue the number.
inline const char* ScanDecimal(const char* p, const char* end, double* out) {
  bool neg = false;
  if (p < end && *p == '-') {
    neg = true;
    ++p;
  }
  uint64_t mant = 0;
  int digits = 0, frac = 0;
  uint64_t eight = 0;
  if (end - p >= 8 && csv_internal::EightDigits(p, &eight)) {  // long integer parts (times)
    mant = eight;
    digits = 8;
    p += 8;
  }
  while (p < end && static_cast<unsigned>(*p - '0') < 10u) {
    mant = mant * 10 + static_cast<unsigned>(*p - '0');
    ++digits;
    ++p;
  }
  if (p < end && *p == '.') {
    ++p;
    while (p < end && static_cast<unsigned>(*p - '0') < 10u) {
      mant = mant * 10 + static_cast<unsigned>(*p - '0');
      ++digits;
      ++frac;
      ++p;
    }
  }
  if (digits == 0 || digits > 15) return nullptr;
  double v = static_cast<double>(mant);
  if (frac > 0) v /= csv_internal::kPow10[frac];
  *out = neg ? -v : v;
  return p;
}

namespace csv_internal {
// The value of the first n (1..8) digits of x, whose bytes hold 0..9 in memory order.
inline uint64_t RunValue(uint64_t x, int n) {
  uint64_t d = x << (8 * (8 - n));  // the run right-aligned, zeros before it, the rest gone
  d = (d * 10 + (d >> 8)) & 0x00FF00FF00FF00FFull;
  d = (d * 100 + (d >> 16)) & 0x0000FFFF0000FFFFull;
  return (d * 10000 + (d >> 32)) & 0xFFFFFFFFull;
}
}  // namespace csv_internal

// ScanDecimal for a buffer with 8 readable bytes after `end` (CsvReader pads its buffer): eight
// bytes at a time (SWAR), a short number with its decimal point in one step; bytes from `end`
// on are ignored. Same answers as ScanDecimal.
inline const char* ScanDecimalPadded(const char* p, const char* end, double* out) {
  static constexpr uint64_t kIntPow10[] = {1,      10,      100,      1000,     10000,
                                           100000, 1000000, 10000000, 100000000};
  constexpr uint64_t kHigh = 0x8080808080808080ull;
  bool neg = false;
  if (p < end && *p == '-') {
    neg = true;
    ++p;
  }
  uint64_t mant = 0;
  int digits = 0, frac = 0;
  bool dot = false;
  while (true) {
    uint64_t w;
    std::memcpy(&w, p, 8);
    const uint64_t x = w ^ 0x3030303030303030ull;  // '0'..'9' -> 0..9
    uint64_t nd = (((x & 0x7F7F7F7F7F7F7F7Full) + 0x7676767676767676ull) | x) & kHigh;
    const ptrdiff_t avail = end - p;
    if (avail < 8) nd |= kHigh << (8 * avail);  // bytes from `end` on do not count
    if (nd == 0) {                              // eight digits, the number goes on
      if (digits + 8 > 15) return nullptr;
      mant = mant * kIntPow10[8] + csv_internal::RunValue(x, 8);
      digits += 8;
      if (dot) frac += 8;
      p += 8;
      continue;
    }
    const int n = __builtin_ctzll(nd) >> 3;  // digits before the first non-digit
    if (!dot && n < avail && p[n] == '.') {  // a point inside the field
      dot = true;
      const uint64_t nd2 = nd & (nd - 1);
      if (nd2 != 0) {  // the number ends in this window: drop the point, one conversion
        const int m = __builtin_ctzll(nd2) >> 3;
        const uint64_t low = n > 0 ? ~0ull >> (64 - 8 * n) : 0;
        const uint64_t y = (x & low) | ((x >> 8) & ~low);
        const int total = m - 1;
        if (digits + total > 15) return nullptr;
        if (total > 0) mant = mant * kIntPow10[total] + csv_internal::RunValue(y, total);
        digits += total;
        frac += m - n - 1;
        p += m;
        break;
      }
      if (n > 0) {
        if (digits + n > 15) return nullptr;
        mant = mant * kIntPow10[n] + csv_internal::RunValue(x, n);
        digits += n;
      }
      p += n + 1;
      continue;
    }
    if (n > 0) {
      if (digits + n > 15) return nullptr;
      mant = mant * kIntPow10[n] + csv_internal::RunValue(x, n);
      digits += n;
      if (dot) frac += n;
      p += n;
    }
    break;
  }
  if (digits == 0) return nullptr;
  double v = static_cast<double>(mant);
  if (frac > 0) v /= csv_internal::kPow10[frac];
  *out = neg ? -v : v;
  return p;
}

inline bool FastDecimal(const char* p, const char* end, double* out) {
  return ScanDecimal(p, end, out) == end;
}

// Parses a plain integer ("-123", at most 18 digits) at p; pointer after it, or nullptr.
inline const char* ScanInteger(const char* p, const char* end, long long* out) {
  bool neg = false;
  if (p < end && *p == '-') {
    neg = true;
    ++p;
  }
  const char* first = p;
  uint64_t v = 0;  // unsigned: a long run of digits wraps (defined) and is rejected below
  while (p < end && static_cast<unsigned>(*p - '0') < 10u) {
    v = v * 10 + static_cast<unsigned>(*p - '0');
    ++p;
  }
  if (p == first || p - first > 18) return nullptr;
  *out = neg ? -static_cast<long long>(v) : static_cast<long long>(v);
  return p;
}

// What to do with each column of a row when parsing it in one pass (CsvReader::NextPlanned).
struct RowPlan {
  enum class Kind : uint8_t { kSkip, kDouble, kInt, kText };
  struct Field {
    Kind kind = Kind::kSkip;
    uint8_t slot = 0;
  };
  static constexpr int kSlots = 8;
  explicit RowPlan(size_t columns) : fields(columns) {}
  // A plan of doubles: columns[i] (ignored when negative) into slot i.
  static RowPlan Doubles(size_t columns, std::initializer_list<int> doubles) {
    RowPlan plan(columns);
    uint8_t slot = 0;
    for (int col : doubles) plan.Set(col, Kind::kDouble, slot++);
    return plan;
  }
  // Column `col` (ignored when negative) is parsed as `kind` into output slot `slot`.
  void Set(int col, Kind kind, uint8_t slot) {
    if (col >= 0) fields[static_cast<size_t>(col)] = {kind, slot};
  }
  std::vector<Field> fields;  // one per header column
};

// The values of one row parsed by a RowPlan, by slot.
struct PlannedRow {
  double d[RowPlan::kSlots] = {};
  long long i[RowPlan::kSlots] = {};
  std::string_view s[RowPlan::kSlots];
};

// Cache-line aligned: readers of consecutive parts of a file run on different threads and must
// not share lines (false sharing; see CacheLinePadded in core/memory.h).
class alignas(64) CsvReader {
 public:
  // Opens `path` and reads the header. Errors: missing file, empty file, empty header.
  static Result<std::unique_ptr<CsvReader>> Open(const std::string& path);
  // Opens the byte range [begin, end) of `path`, which holds whole data rows of a CSV whose
  // header is `header`; the first line of the range is numbered `first_line`.
  static Result<std::unique_ptr<CsvReader>> OpenRange(const std::string& path,
                                                      std::vector<std::string> header, size_t begin,
                                                      size_t end, size_t first_line);
  // Byte offset just after the last line read (after the header once Open() returns).
  size_t offset() const { return offset_; }
  ~CsvReader();
  CsvReader(const CsvReader&) = delete;
  CsvReader& operator=(const CsvReader&) = delete;

  const std::string& path() const { return path_; }
  const std::vector<std::string>& header() const { return header_; }
  // Index of the column named `name` (exact, after trimming spaces), or -1.
  int Column(std::string_view name) const;
  // Index of a required column, or an error naming the file and the column.
  Result<int> RequireColumn(std::string_view name) const;

  // Advances to the next data row. Returns false at the end of the file or on an error
  // (then status() is not ok). Blank lines are skipped.
  bool Next();
  // Advances to the next data row like Next(), parsing it by `plan` in one pass. *fast is true
  // when every field was plain (numbers without spaces, exponents or quotes; no empty planned
  // field): the values are in `row` and Field() is NOT valid for this row. Otherwise *fast is
  // false and the row is split as by Next(): read it with Field()/Double()/Int(), which also
  // word the errors.
  bool NextPlanned(const RowPlan& plan, PlannedRow* row, bool* fast);
  const Status& status() const { return status_; }
  // 1-based line number of the current row in the file.
  size_t line() const { return line_; }
  size_t num_fields() const { return fields_.size(); }
  // Field `col` of the current row; valid until the next call to Next().
  std::string_view Field(int col) const { return fields_[static_cast<size_t>(col)]; }

  // Fast path for the common plain decimal ("-12.345"): true with the value, false when the
  // field needs the full parser (exponent, nan, spaces, empty, an error) -- call Double() then.
  bool TryDouble(int col, double* out) const {
    const std::string_view f = Field(col);
    return FastDecimal(f.data(), f.data() + f.size(), out);
  }
  // File size in bytes and the length of the current row: a row count estimate for reserve().
  size_t file_size() const { return file_size_; }
  size_t row_bytes() const { return row_bytes_; }
  // About how many rows follow (the bytes left over the length of the next line, plus 10 %),
  // for reserving memory once; reads ahead into the buffer but consumes nothing. 0 at the end.
  size_t EstimateRemainingRows();
  // Parses field `col` as a finite or non-finite double. Empty fields are an error unless
  // `empty_value` is given (pass a pointer to the value to use).
  Result<double> Double(int col, const double* empty_value = nullptr) const;
  // Parses field `col` as a 64-bit integer; empty gives `empty_value` when given.
  Result<long long> Int(int col, const long long* empty_value = nullptr) const;
  // An error at the current row, "FILE:LINE: column 'NAME': MESSAGE".
  Status RowError(int col, const std::string& message) const;
  Status RowError(const std::string& message) const;

 private:
  CsvReader() = default;
  Status OpenFile(const std::string& path);  // opens, sizes, allocates the buffer
  bool ReadLine(std::string_view* line);     // next physical line without the newline
  bool Refill();  // reads on behind the unread bytes; false on a read error
  bool SplitFields(std::string_view line);
  // SplitFields plus the field-count check of a data row.
  bool SplitRow(std::string_view line);
  // Parses a line of the buffer (which is padded: 8 readable bytes after any line) by `plan`.
  static bool ParsePlanned(std::string_view line, const RowPlan& plan, PlannedRow* row);
  size_t capacity() const { return buf_.size() - kPad; }  // usable bytes of buf_
  static constexpr size_t kPad = 16;

 public:
  // The longest line read (a longer one is an error naming the file and line): with it the
  // reader's memory stays under ~2 x this plus 16 bytes per field of the current line.
  static constexpr size_t kMaxLineBytes = size_t{16} << 20;

 private:

  std::string path_;
  std::FILE* file_ = nullptr;
  std::vector<char> buf_;
  size_t begin_ = 0, end_ = 0;  // unread bytes are buf_[begin_, end_)
  bool eof_ = false;
  std::vector<std::string> unquoted_;
  std::vector<std::string> header_;
  std::vector<std::string_view> fields_;
  size_t line_ = 0;
  size_t file_size_ = 0;
  size_t row_bytes_ = 0;
  size_t offset_ = 0;  // absolute file offset of the next unread byte
  size_t range_end_ = static_cast<size_t>(-1);
  Status status_;
};

// Parses a double with std::from_chars, accepting a leading '+', "nan", "inf".
bool ParseDouble(std::string_view s, double* out);

}  // namespace heed
