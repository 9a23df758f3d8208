#include "heed/core/csv.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <fmt/format.h>

namespace heed {
namespace {

// Read buffer: small enough that a reader costs few page faults, large enough for few syscalls.
constexpr size_t kChunk = 64 << 10;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// A field as quoted in an error message: a hostile 1 MB field is cut, so the message stays one
// readable line.
std::string Shown(std::string_view f) {
  constexpr size_t kMax = 40;
  if (f.size() <= kMax) return std::string(f);
  return fmt::format("{}... ({} bytes)", f.substr(0, kMax), f.size());
}

}  // namespace

bool ParseDouble(std::string_view s, double* out) {
  if (FastDecimal(s.data(), s.data() + s.size(), out)) return true;
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(first, last, *out);
  if (ec == std::errc::result_out_of_range) return false;
  return ec == std::errc() && ptr == last;
}

Status CsvReader::OpenFile(const std::string& path) {
  path_ = path;
  file_ = std::fopen(path.c_str(), "rb");
  if (file_ == nullptr) {
    return IoError(fmt::format("{}: cannot open ({})", path, std::strerror(errno)));
  }
  buf_.resize(kChunk + kPad);
  std::fseek(file_, 0, SEEK_END);
  file_size_ = static_cast<size_t>(std::max(0L, std::ftell(file_)));
  std::fseek(file_, 0, SEEK_SET);
  return Status::Ok();
}

Result<std::unique_ptr<CsvReader>> CsvReader::Open(const std::string& path) {
  std::unique_ptr<CsvReader> r(new CsvReader());
  HEED_RETURN_IF_ERROR(r->OpenFile(path));
  std::string_view line;
  // The header is the first non-blank line.
  while (true) {
    if (!r->ReadLine(&line)) {
      if (!r->status_.ok()) return r->status_;
      return InvalidInput(fmt::format("{}: empty file (no header row)", path));
    }
    if (!Trim(line).empty()) break;
  }
  if (!r->SplitFields(line)) return r->status_;
  for (auto f : r->fields_) r->header_.emplace_back(Trim(f));
  for (size_t i = 0; i < r->header_.size(); ++i) {
    if (r->header_[i].empty()) {
      return InvalidInput(
          fmt::format("{}:{}: header column {} has no name", path, r->line_, i + 1));
    }
  }
  return r;
}

Result<std::unique_ptr<CsvReader>> CsvReader::OpenRange(const std::string& path,
                                                        std::vector<std::string> header,
                                                        size_t begin, size_t end,
                                                        size_t first_line) {
  std::unique_ptr<CsvReader> r(new CsvReader());
  HEED_RETURN_IF_ERROR(r->OpenFile(path));
  if (std::fseek(r->file_, static_cast<long>(begin), SEEK_SET) != 0) {
    return IoError(fmt::format("{}: cannot seek to byte {}", path, begin));
  }
  r->offset_ = begin;
  r->range_end_ = end;
  r->header_ = std::move(header);
  r->line_ = first_line > 0 ? first_line - 1 : 0;
  return r;
}

CsvReader::~CsvReader() {
  if (file_ != nullptr) std::fclose(file_);
}

int CsvReader::Column(std::string_view name) const {
  for (size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

Result<int> CsvReader::RequireColumn(std::string_view name) const {
  const int c = Column(name);
  if (c < 0) {
    return InvalidInput(fmt::format("{}:1: missing required column '{}'", path_, name));
  }
  return c;
}

bool CsvReader::ReadLine(std::string_view* line) {
  if (offset_ >= range_end_) return false;
  while (true) {
    const char* start = buf_.data() + begin_;
    const void* nl = std::memchr(start, '\n', end_ - begin_);
    if (nl != nullptr) {
      const size_t len = static_cast<size_t>(static_cast<const char*>(nl) - start);
      *line = std::string_view(start, len);
      begin_ += len + 1;
      offset_ += len + 1;
      ++line_;
      return true;
    }
    if (eof_) {
      if (begin_ == end_) return false;
      *line = std::string_view(start, end_ - begin_);  // last line without a newline
      offset_ += end_ - begin_;
      begin_ = end_;
      ++line_;
      return true;
    }
    if (!Refill()) return false;
  }
}

bool CsvReader::Refill() {
  // Move the partial line to the front and read on.
  const size_t rest = end_ - begin_;
  if (begin_ > 0) {
    std::memmove(buf_.data(), buf_.data() + begin_, rest);
    begin_ = 0;
    end_ = rest;
  }
  if (end_ == capacity()) {  // a very long line
    if (capacity() >= kMaxLineBytes) {
      status_ = InvalidInput(fmt::format("{}:{}: line longer than {} MiB (not a CSV file?)", path_,
                                         line_ + 1, kMaxLineBytes >> 20));
      return false;
    }
    buf_.resize(std::min(capacity() * 2, kMaxLineBytes) + kPad);
  }
  const size_t got = std::fread(buf_.data() + end_, 1, capacity() - end_, file_);
  end_ += got;
  if (got == 0) {
    if (std::ferror(file_)) {
      status_ = IoError(fmt::format("{}: read error after line {}", path_, line_));
      return false;
    }
    eof_ = true;
  }
  return true;
}

size_t CsvReader::EstimateRemainingRows() {
  const char* nl = nullptr;
  while (true) {
    nl = static_cast<const char*>(std::memchr(buf_.data() + begin_, '\n', end_ - begin_));
    if (nl != nullptr || eof_ || !Refill()) break;
  }
  if (nl == nullptr) return 0;
  const size_t len = static_cast<size_t>(nl - (buf_.data() + begin_)) + 1;
  return (std::min(file_size_, range_end_) - offset_) / len * 11 / 10 + 16;
}

bool CsvReader::SplitFields(std::string_view line) {
  fields_.clear();
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  // Fast path (no quote in the line, checked with one vectorised scan): fields as views.
  const char* p = line.data();
  const char* const end = p + line.size();
  if (std::memchr(p, '"', line.size()) == nullptr) {
    while (true) {
      const char* comma =
          static_cast<const char*>(std::memchr(p, ',', static_cast<size_t>(end - p)));
      if (comma == nullptr) {
        fields_.emplace_back(p, static_cast<size_t>(end - p));
        return true;
      }
      fields_.emplace_back(p, static_cast<size_t>(comma - p));
      p = comma + 1;
    }
  }
  // Slow path with RFC 4180 quotes: unescape into owned strings.
  unquoted_.clear();
  std::string cur;
  bool in_quotes = false;
  std::vector<std::string> parts;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (in_quotes) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur.push_back('"');
          ++i;
        } else {
          in_quotes = false;
        }
      } else {
        cur.push_back(c);
      }
    } else if (c == '"') {
      in_quotes = true;
    } else if (c == ',') {
      parts.push_back(std::move(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (in_quotes) {
    status_ = InvalidInput(fmt::format("{}:{}: unterminated quoted field", path_, line_));
    return false;
  }
  parts.push_back(std::move(cur));
  unquoted_ = std::move(parts);
  for (const auto& p : unquoted_) fields_.emplace_back(p);
  return true;
}

bool CsvReader::SplitRow(std::string_view line) {
  if (!SplitFields(line)) return false;
  if (fields_.size() != header_.size()) {
    status_ = InvalidInput(fmt::format("{}:{}: row has {} fields, header has {} (truncated row?)",
                                       path_, line_, fields_.size(), header_.size()));
    return false;
  }
  return true;
}

bool CsvReader::Next() {
  if (!status_.ok()) return false;
  std::string_view line;
  while (ReadLine(&line)) {
    if (Trim(line).empty()) continue;
    row_bytes_ = line.size() + 1;
    return SplitRow(line);
  }
  return false;
}

namespace {

// Parses field [p, e) by its plan entry; false unless the whole field is a plain value.
inline bool ParseField(RowPlan::Field f, const char* p, const char* e, PlannedRow* row) {
  switch (f.kind) {
    case RowPlan::Kind::kDouble:
      return ScanDecimalPadded(p, e, &row->d[f.slot]) == e;
    case RowPlan::Kind::kInt:
      return ScanInteger(p, e, &row->i[f.slot]) == e;
    case RowPlan::Kind::kText:
      row->s[f.slot] = std::string_view(p, static_cast<size_t>(e - p));
      return true;
    case RowPlan::Kind::kSkip:
      return true;
  }
  return false;
}

// The fields of line [p, end) whose commas are the set bits of `commas` (bit i = p[i]).
inline bool FieldsByMask(const char* p, const char* end, uint64_t commas, const RowPlan& plan,
                         PlannedRow* row) {
  const size_t n = plan.fields.size();
  if (n == 0) return false;
  const char* fs = p;
  bool ok = true;
  for (size_t k = 0; k + 1 < n; ++k) {
    if (commas == 0) return false;  // too few fields
    const char* fe = p + __builtin_ctzll(commas);
    commas &= commas - 1;
    ok &= ParseField(plan.fields[k], fs, fe, row);
    fs = fe + 1;
  }
  if (commas != 0) return false;  // too many fields
  return ok && ParseField(plan.fields[n - 1], fs, end, row);
}

#if defined(__SSE2__)
inline uint64_t ByteMask(__m128i v, char c, size_t off) {
  return static_cast<uint64_t>(
             static_cast<uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(v, _mm_set1_epi8(c)))))
         << off;
}
#endif

}  // namespace

// Lines the one-pass path of NextPlanned does not take (64 bytes or longer, or near the end of
// the buffer): the fields found byte by byte.
bool CsvReader::ParsePlanned(std::string_view line, const RowPlan& plan, PlannedRow* row) {
  const char* p = line.data();
  const char* end = p + line.size();
  if (end > p && end[-1] == '\r') --end;
  const size_t n = plan.fields.size();
  for (size_t k = 0; k < n; ++k) {
    const RowPlan::Field f = plan.fields[k];
    const char* fe = p;
    while (fe < end && *fe != ',' && *fe != '"') ++fe;
    if (fe < end && *fe == '"') return false;
    if ((k + 1 < n) != (fe < end)) return false;  // too few or too many fields
    if (!ParseField(f, p, fe, row)) return false;
    p = fe + 1;
  }
  return true;
}

bool CsvReader::NextPlanned(const RowPlan& plan, PlannedRow* row, bool* fast) {
  if (!status_.ok()) return false;
#if defined(__SSE2__)
  // The common case in one pass over the bytes: a non-blank line of less than 64 bytes without
  // quotes, whole in the buffer; its newline and commas from the same vector compares.
  if (offset_ < range_end_ && end_ - begin_ >= 64 && plan.fields.size() == header_.size()) {
    const char* p = buf_.data() + begin_;
    uint64_t commas = 0, quotes = 0, newlines = 0;
    for (size_t off = 0; off < 64; off += 16) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + off));
      commas |= ByteMask(v, ',', off);
      quotes |= ByteMask(v, '"', off);
      newlines |= ByteMask(v, '\n', off);
    }
    const size_t len = newlines != 0 ? static_cast<size_t>(__builtin_ctzll(newlines)) : 64;
    if (len > 0 && len < 64 && p[0] != ' ' && p[0] != '\t' && p[0] != '\r' &&
        (quotes & ((uint64_t{1} << len) - 1)) == 0) {
      begin_ += len + 1;
      offset_ += len + 1;
      ++line_;
      row_bytes_ = len + 1;
      const char* end = p[len - 1] == '\r' ? p + len - 1 : p + len;
      const uint64_t in_line = (uint64_t{1} << static_cast<size_t>(end - p)) - 1;
      if (FieldsByMask(p, end, commas & in_line, plan, row)) {
        *fast = true;
        return true;
      }
      *fast = false;
      return SplitRow(std::string_view(p, len));
    }
  }
#endif
  std::string_view line;
  while (ReadLine(&line)) {
    if (line.empty() || ((line.front() == ' ' || line.front() == '\t' || line.front() == '\r') &&
                         Trim(line).empty())) {
      continue;
    }
    row_bytes_ = line.size() + 1;
    if (plan.fields.size() == header_.size() && ParsePlanned(line, plan, row)) {
      *fast = true;
      return true;
    }
    *fast = false;
    return SplitRow(line);
  }
  return false;
}

Status CsvReader::RowError(int col, const std::string& message) const {
  return InvalidInput(fmt::format("{}:{}: column '{}': {}", path_, line_,
                                  header_[static_cast<size_t>(col)], message));
}

Status CsvReader::RowError(const std::string& message) const {
  return InvalidInput(fmt::format("{}:{}: {}", path_, line_, message));
}

Result<double> CsvReader::Double(int col, const double* empty_value) const {
  const std::string_view f = Field(col);
  if (empty_value != nullptr && Trim(f).empty()) return *empty_value;
  double v = 0.0;
  if (!ParseDouble(f, &v)) {
    if (Trim(f).empty()) return RowError(col, "empty value");
    return RowError(col, fmt::format("'{}' is not a number", Shown(f)));
  }
  return v;
}

Result<long long> CsvReader::Int(int col, const long long* empty_value) const {
  std::string_view f = Trim(Field(col));
  if (empty_value != nullptr && f.empty()) return *empty_value;
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  long long v = 0;
  auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
  if (f.empty() || ec != std::errc() || ptr != f.data() + f.size()) {
    // Accept integral floats such as "3.0" written by some tools.
    double d = 0.0;
    // (within long long's range: casting a larger double is undefined behaviour)
    if (ParseDouble(f, &d) && d >= -9223372036854775808.0 && d < 9223372036854775808.0 &&
        d == std::trunc(d)) {
      return static_cast<long long>(d);
    }
    return RowError(col, fmt::format("'{}' is not an integer", Shown(Field(col))));
  }
  return v;
}

}  // namespace heed
