#include "heed/core/csv_parts.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>

namespace heed {

namespace csv_internal {
std::atomic<size_t> min_part_bytes{256 << 10};
}  // namespace csv_internal

std::vector<CsvPart> SplitCsvRows(const CsvReader& header_reader, size_t n) {
  const size_t begin = header_reader.offset(), end = header_reader.file_size();
  std::vector<CsvPart> parts;
  const size_t min_part = csv_internal::min_part_bytes.load(std::memory_order_relaxed);
  if (n <= 1 || end <= begin || end - begin < 2 * min_part) return {{begin, end}};
  std::FILE* f = std::fopen(header_reader.path().c_str(), "rb");
  if (f == nullptr) return {{begin, end}};
  std::vector<size_t> cuts = {begin};
  std::vector<char> buf(64 << 10);
  for (size_t k = 1; k < n; ++k) {
    size_t pos = begin + (end - begin) * k / n;
    if (pos <= cuts.back()) continue;
    std::fseek(f, static_cast<long>(pos), SEEK_SET);
    size_t found = end;
    while (pos < end) {
      const size_t got = std::fread(buf.data(), 1, buf.size(), f);
      if (got == 0) break;
      const void* nl = std::memchr(buf.data(), '\n', got);
      if (nl != nullptr) {
        found = pos + static_cast<size_t>(static_cast<const char*>(nl) - buf.data()) + 1;
        break;
      }
      pos += got;
    }
    if (found >= end) break;
    cuts.push_back(found);
  }
  std::fclose(f);
  cuts.push_back(end);
  for (size_t k = 0; k + 1 < cuts.size(); ++k) parts.push_back({cuts[k], cuts[k + 1]});
  return parts;
}

size_t CsvLineAt(const std::string& path, size_t offset) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return 0;
  std::vector<char> buf(1 << 20);
  size_t line = 1, pos = 0;
  while (pos < offset) {
    const size_t got = std::fread(buf.data(), 1, std::min(buf.size(), offset - pos), f);
    if (got == 0) break;
    line += static_cast<size_t>(std::count(buf.data(), buf.data() + got, '\n'));
    pos += got;
  }
  std::fclose(f);
  return line;
}

Status CheckCsvPartOrder(const CsvReader& header_reader, const std::vector<CsvPart>& parts,
                         const std::vector<CsvPartInfo>& infos, int time_col, bool strictly) {
  double last = std::numeric_limits<double>::quiet_NaN();
  for (size_t k = 0; k < infos.size(); ++k) {
    if (infos[k].rows == 0) continue;
    if (!std::isnan(last) && (infos[k].first_t < last || (strictly && infos[k].first_t == last))) {
      // Find the exact line: the first data row of part k.
      size_t line = CsvLineAt(header_reader.path(), parts[k].begin);
      auto r = CsvReader::OpenRange(header_reader.path(), header_reader.header(), parts[k].begin,
                                    parts[k].end, line);
      if (r && (*r)->Next()) line = (*r)->line();
      const std::string col = header_reader.header()[static_cast<size_t>(time_col)];
      if (infos[k].first_t == last) {
        return InvalidInput(fmt::format("{}:{}: column '{}': duplicate time {:.6f}",
                                        header_reader.path(), line, col, last));
      }
      return InvalidInput(
          fmt::format("{}:{}: column '{}': time goes backwards ({:.6f} after "
                      "{:.6f}); rows must be sorted by time",
                      header_reader.path(), line, col, infos[k].first_t, last));
    }
    last = infos[k].last_t;
  }
  return Status::Ok();
}

bool CsvPartFirstTime(const CsvReader& header_reader, const CsvPart& part, int time_col,
                      double* t) {
  auto r =
      CsvReader::OpenRange(header_reader.path(), header_reader.header(), part.begin, part.end, 0);
  if (!r || !(*r)->Next()) return false;
  if (!(*r)->TryDouble(time_col, t)) {
    auto v = (*r)->Double(time_col);
    if (!v) return false;
    *t = *v;
  }
  return std::isfinite(*t);
}

size_t DefaultCsvParts() {
  const unsigned hc = std::thread::hardware_concurrency();
  return hc == 0 ? 1 : std::min<size_t>(hc, 8);
}

}  // namespace heed
