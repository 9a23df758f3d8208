// A streaming CSV reader: fixed-size buffer, fields as views, numbers via std::from_chars.
// Columns are found by name in the header row (METHOD.md M2).
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "heed/core/status.h"

namespace heed {

class CsvReader {
 public:
  // Opens `path` and reads the header. Errors: missing file, empty file, empty header.
  static Result<std::unique_ptr<CsvReader>> Open(const std::string& path);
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
  Status status_;
};

// Parses a double with std::from_chars, accepting a leading '+', "nan", "inf".
bool ParseDouble(std::string_view s, double* out);

}  // namespace heed
