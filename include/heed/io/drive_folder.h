// Drive-folder adapter (docs/method.md M2): reads head.csv, objects.csv, ego.csv and drive.yaml
// into core types. Writing one: heed/io/drive_folder_writer.h; the sites GeoJSON: heed/io/sites.h
// (included here for the callers that read a drive and its sites together).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/io/sites.h"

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
// Which keys a drive.yaml sets (the others keep their defaults).
struct DriveYamlKeys {
  bool drive = false, driver = false, eye_point_m = false, laps = false;
};
// `folder_name` is the default drive name; `keys`, when given, says which keys the file sets.
Result<DriveMeta> ReadDriveYaml(const std::string& path, const std::string& folder_name,
                                DriveYamlKeys* keys = nullptr);
// drive.yaml of a folder, or the defaults when it has none (the folder must exist).
Result<DriveMeta> ReadDriveMeta(const std::string& folder);
// Reads a whole drive folder; drive.yaml is optional, the three CSV files are required.
// objects.csv is parsed on a second thread; `while_objects_parse`, when given, runs on the
// calling thread with the head samples as soon as head.csv is read (e.g. to condition them),
// overlapping that work with the parse of objects.csv.
using HeadHook = std::function<void(const std::vector<HeadSample>&)>;
Result<Drive> ReadDriveFolder(const std::string& folder, const HeadHook& while_objects_parse = {});

}  // namespace heed::io
