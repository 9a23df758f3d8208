// A streaming CSV reader: fixed-size buffer, fields as views, numbers via std::from_chars.
// Columns are found by name in the header row (METHOD.md M2).
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstring>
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
// Eight ASCII digits at p (which must have 8 readable bytes): SWAR check and value.
inline bool EightDigits(const char* p, uint64_t* value) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  if ((((v & 0xF0F0F0F0F0F0F0F0ull) | (((v + 0x0606060606060606ull) & 0xF0F0F0F0F0F0F0F0ull) >> 4)) !=
       0x3333333333333333ull)) {
    return false;
  }
  v = (v & 0x0F0F0F0F0F0F0F0Full) * 2561 >> 8;
  v = (v & 0x00FF00FF00FF00FFull) * 6553601 >> 16;
  *value = static_cast<uint32_t>((v & 0x0000FFFF0000FFFFull) * 42949672960001ull >> 32);
  return true;
}
}  // namespace csv_internal

inline bool FastDecimal(const char* p, const char* end, double* out) {
  static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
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
  if (p != end || digits == 0 || digits > 15) return false;
  double v = static_cast<double>(mant);
  if (frac > 0) v /= kPow10[frac];
  *out = neg ? -v : v;
  return true;
}

class CsvReader {
 public:
  // Opens `path` and reads the header. Errors: missing file, empty file, empty header.
  static Result<std::unique_ptr<CsvReader>> Open(const std::string& path);
  // Opens the byte range [begin, end) of `path`, which holds whole data rows of a CSV whose
  // header is `header`; the first line of the range is numbered `first_line`.
  static Result<std::unique_ptr<CsvReader>> OpenRange(const std::string& path,
                                                      std::vector<std::string> header,
                                                      size_t begin, size_t end, size_t first_line);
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
  bool ReadLine(std::string_view* line);  // next physical line without the newline
  bool SplitFields(std::string_view line);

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
