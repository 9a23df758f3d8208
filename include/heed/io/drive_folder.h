// Drive-folder adapter (METHOD.md M2): reads head.csv, objects.csv, ego.csv, drive.yaml and
// the sites GeoJSON into core types, and writes drive folders (used by the simulator).
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::io {

Result<std::vector<HeadSample>> ReadHeadCsv(const std::string& path);
// `unknown_rows` receives the number of rows whose class is not a known name or alias.
Result<std::vector<Detection>> ReadObjectsCsv(const std::string& path, size_t* unknown_rows);
Result<std::vector<EgoPose>> ReadEgoCsv(const std::string& path);

// Streams objects.csv without keeping it: the rows are split into up to `parts` consecutive
// parts (0 = one per core), each parsed on its own thread; sink(part, detection, row) gets the
// rows of a part in file order (row counts from 0 within the part). Errors name the file and
// the line, as the first error in file order.
struct StreamSummary {
  std::vector<size_t> rows_per_part;
  size_t unknown_rows = 0;  // objects.csv: rows of unknown class
};
using ObjectSink = std::function<void(size_t part, const Detection& d, uint32_t row)>;
Result<StreamSummary> StreamObjectsCsv(const std::string& path, size_t parts,
                                       const ObjectSink& sink);
// The same for head.csv (an error when it has no data rows). `on_rows_estimate`, when given, is
// called once before the parts start with about how many rows the file has (for reserving).
using HeadSink = std::function<void(size_t part, const HeadSample& h, uint32_t row)>;
Result<StreamSummary> StreamHeadCsv(const std::string& path, size_t parts, const HeadSink& sink,
                                    const std::function<void(size_t)>& on_rows_estimate = {});
// `folder_name` is the default drive name.
Result<DriveMeta> ReadDriveYaml(const std::string& path, const std::string& folder_name);
// drive.yaml of a folder, or the defaults when it has none (the folder must exist).
Result<DriveMeta> ReadDriveMeta(const std::string& folder);
// Reads a whole drive folder; drive.yaml is optional, the three CSV files are required.
// objects.csv is parsed on a second thread; `while_objects_parse`, when given, runs on the
// calling thread with the head samples as soon as head.csv is read (e.g. to condition them),
// overlapping that work with the parse of objects.csv.
using HeadHook = std::function<void(const std::vector<HeadSample>&)>;
Result<Drive> ReadDriveFolder(const std::string& folder, const HeadHook& while_objects_parse = {});

// Sites: a GeoJSON FeatureCollection of Polygon (or MultiPolygon) features with
// properties.name, in the map frame. Parsed in bounded memory: the coordinates go straight into
// compact tokens (~20 B per vertex; the rest of the file into nlohmann's tree), so the peak is
// about the file's size + 36 B per vertex; beyond `max_vertices` (counted as coordinate
// numbers / 2) it is an error, and running out of memory is an error too, not an abort.
struct SitesOptions {
  uint64_t max_vertices = 4'000'000;  // all polygons together
  std::string Validate() const;
};
Result<std::vector<Site>> ReadSitesGeoJson(const std::string& path,
                                           const SitesOptions& options = {});
Result<std::vector<Site>> ParseSitesGeoJson(const std::string& text, const std::string& path,
                                            const SitesOptions& options = {});

// Streams a drive folder to disk: rows are appended as they are produced.
class DriveFolderWriter {
 public:
  static Result<DriveFolderWriter> Create(const std::string& folder);
  DriveFolderWriter(DriveFolderWriter&& other) noexcept;
  DriveFolderWriter& operator=(DriveFolderWriter&&) = delete;
  DriveFolderWriter(const DriveFolderWriter&) = delete;
  ~DriveFolderWriter();

  void Write(const HeadSample& h);
  // `class_name` is written as given (so aliases can be exercised).
  void Write(const Detection& d, const char* class_name);
  void Write(const EgoPose& e);
  // Writes drive.yaml and closes the CSV files.
  Status Finish(const DriveMeta& meta);

 private:
  DriveFolderWriter() = default;
  std::string folder_;
  std::FILE* head_ = nullptr;
  std::FILE* objects_ = nullptr;
  std::FILE* ego_ = nullptr;
};

Status WriteSitesGeoJson(const std::string& path, const std::vector<Site>& sites);

namespace internal {
// The smallest part the streaming readers split a CSV into (256 KiB): smaller files stay one
// part. The fuzz targets lower it so that every small input is read in parts on threads.
extern std::atomic<size_t> min_part_bytes;
}  // namespace internal

}  // namespace heed::io
