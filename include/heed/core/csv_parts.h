// Reading one CSV in consecutive parts on several threads (the drive-folder readers, docs/method.md
// M2): the data rows are split into parts of about equal size at line starts, each part is parsed
// by its own CsvReader on a thread of its own, and the time order across the part boundaries is
// checked afterwards, so that errors come out as the first one in file order, with its line.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <limits>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "heed/core/csv.h"
#include "heed/core/status.h"

namespace heed {

struct CsvPart {
  size_t begin = 0, end = 0;  // byte range of whole rows
};

// What a part saw, for the checks across part boundaries.
struct alignas(64) CsvPartInfo {  // one per thread: not sharing cache lines
  size_t rows = 0;
  size_t flagged = 0;  // rows the parser counted apart (objects.csv: unknown class)
  double first_t = std::numeric_limits<double>::quiet_NaN();
  double last_t = std::numeric_limits<double>::quiet_NaN();
};

// Splits the data rows after the header into up to `n` parts of about equal size, each
// starting at the beginning of a line. Small files (under 2 x csv_internal::min_part_bytes of
// data) stay one part.
std::vector<CsvPart> SplitCsvRows(const CsvReader& header_reader, size_t n);

// Number of the line that starts at byte `offset` of `path` (1-based), counted on demand (error
// paths).
size_t CsvLineAt(const std::string& path, size_t offset);

// Time order (column `time_col`, non-decreasing or, when `strictly`, increasing) across the
// boundary between each part and the one before it; the error names the line.
Status CheckCsvPartOrder(const CsvReader& header_reader, const std::vector<CsvPart>& parts,
                         const std::vector<CsvPartInfo>& infos, int time_col, bool strictly);

// The time in column `time_col` of the first data row of `part`, when it parses and is finite.
bool CsvPartFirstTime(const CsvReader& header_reader, const CsvPart& part, int time_col, double* t);

// Parts for a reader that did not ask for a number: one per core, at most 8.
size_t DefaultCsvParts();

// Runs `parse(reader, part, info)` over every part, part 0 on the calling thread and the others
// on threads of their own, then checks the time order (column `time_col`) across the part
// boundaries, and returns the first error in file order with correct line numbers (a later part
// that failed is parsed again once its first line number is known; an order error at its first
// row, against the part before it, comes before its own errors).
template <typename ParseFn>
Status ParseCsvParts(const CsvReader& header_reader, const std::vector<CsvPart>& parts,
                     std::vector<CsvPartInfo>* infos, int time_col, bool strictly,
                     ParseFn&& parse) {
  const size_t n = parts.size();
  infos->assign(n, CsvPartInfo{});
  std::vector<Status> status(n);
  auto run = [&](size_t k, size_t first_line) -> Status {
    auto r = CsvReader::OpenRange(header_reader.path(), header_reader.header(), parts[k].begin,
                                  parts[k].end, first_line);
    if (!r) return r.status();
    (*infos)[k] = CsvPartInfo{};
    HEED_RETURN_IF_ERROR(parse(**r, k, &(*infos)[k]));
    return (*r)->status();
  };
  std::vector<std::thread> threads;
  std::vector<size_t> here;  // parts read on this thread: no thread could be started for them
  for (size_t k = 1; k < n; ++k) {
    try {
      threads.emplace_back([&, k] { status[k] = run(k, 0); });
    } catch (const std::system_error&) {  // e.g. under `ulimit -v`: not an abort
      here.push_back(k);
    }
  }
  status[0] = run(0, header_reader.line() + 1);
  for (size_t k : here) status[k] = run(k, 0);
  for (auto& t : threads) t.join();
  for (size_t k = 0; k < n; ++k) {
    if (status[k].ok()) continue;
    if (k == 0) return status[0];
    // Parts 0..k-1 are whole; part k's first row may still be out of order against them.
    std::vector<CsvPartInfo> upto(infos->begin(), infos->begin() + static_cast<long>(k));
    CsvPartInfo first_row;
    if (CsvPartFirstTime(header_reader, parts[k], time_col, &first_row.first_t)) {
      first_row.rows = 1;
      upto.push_back(first_row);
    }
    HEED_RETURN_IF_ERROR(CheckCsvPartOrder(header_reader, parts, upto, time_col, strictly));
    return run(k, CsvLineAt(header_reader.path(), parts[k].begin));
  }
  return CheckCsvPartOrder(header_reader, parts, *infos, time_col, strictly);
}

namespace csv_internal {
// The smallest part SplitCsvRows splits a CSV into (256 KiB): smaller files stay one part. The
// fuzz targets lower it so that every small input is read in parts on threads.
extern std::atomic<size_t> min_part_bytes;
}  // namespace csv_internal

}  // namespace heed
