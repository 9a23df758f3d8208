// Writing a drive folder (docs/method.md M2): head.csv, objects.csv, ego.csv and drive.yaml, whole
// as {name, content} for io::StagedDir (DriveFolderFiles) or streamed row by row to disk
// (DriveFolderWriter), in a number format chosen column by column (DriveFolderFormat).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"

namespace heed::io {

// How the numbers of one column are written.
struct NumberFormat {
  enum class Style : uint8_t {
    kShortest,     // the shortest text that reads back as the same double (fmt "{}")
    kFixed,        // `digits` after the decimal point (fmt "{:.Nf}")
    kSignificant,  // `digits` significant digits (fmt "{:.Ng}", printf's %.Ng)
  };
  Style style = Style::kShortest;
  int digits = 0;
  static constexpr NumberFormat Shortest() { return {}; }
  static constexpr NumberFormat Fixed(int digits) { return {Style::kFixed, digits}; }
  static constexpr NumberFormat Significant(int digits) { return {Style::kSignificant, digits}; }
};

// The number format of a drive folder, column by column.
struct DriveFolderFormat {
  NumberFormat time;                    // t of the CSV files; the laps' start and end
  NumberFormat angle;                   // head.csv yaw_deg, pitch_deg, roll_deg
  NumberFormat confidence;              // head.csv, rows with a finite yaw
  NumberFormat confidence_without_yaw;  // head.csv, rows whose yaw is not finite (no estimate)
  NumberFormat position;                // x_m, y_m of objects.csv and ego.csv
  NumberFormat size;                    // objects.csv width_m, length_m
  NumberFormat heading;                 // ego.csv heading_rad
  NumberFormat speed;                   // ego.csv speed_mps
  NumberFormat eye_point;               // drive.yaml eye_point_m
  // The optional values (angles, width_m, length_m, speed_mps) when not finite:
  enum class NonFinite : uint8_t {
    kEmpty,      // each one an empty field (it reads back as NaN)
    kNoYawOnly,  // as fmt prints them ("nan", "inf"), except that a head row whose yaw is not
                 // finite has its three angles empty
  };
  NonFinite non_finite = NonFinite::kEmpty;

  // Every double the shortest text that reads back identical, so that analysing the folder
  // equals analysing the drive it was written from (recordings -> drive folders).
  static DriveFolderFormat Exact();
  // Fixed decimals: times 0.1 ms, positions 1 mm, angles and confidences 0.001, sizes 1 cm,
  // headings 1e-5 rad, speeds 1 mm/s; the eye point to 17 significant digits (heed simulate).
  static DriveFolderFormat Fixed();
  // heed headpose's head.csv: Fixed() with times to 1 us, and the confidence of a frame
  // without a face (0) written "0".
  static DriveFolderFormat HeadPose();
  std::string Validate() const;  // digits within [0, 17] (fixed) or [1, 17] (significant)
};

// The header lines of the three CSV files, newline included.
inline constexpr std::string_view kHeadCsvHeader = "t,yaw_deg,pitch_deg,roll_deg,confidence\n";
inline constexpr std::string_view kObjectsCsvHeader = "t,id,class,x_m,y_m,width_m,length_m\n";
inline constexpr std::string_view kEgoCsvHeader = "t,x_m,y_m,heading_rad,speed_mps\n";

// One row, newline included, appended to `out`. `class_name` is written as given (so aliases
// can be exercised).
void AppendHeadRow(const HeadSample& h, const DriveFolderFormat& format, std::string* out);
void AppendObjectRow(const Detection& d, std::string_view class_name,
                     const DriveFolderFormat& format, std::string* out);
void AppendEgoRow(const EgoPose& e, const DriveFolderFormat& format, std::string* out);
// drive.yaml's text, the final newline included (the laps only when there are any).
std::string DriveYamlText(const DriveMeta& meta, const DriveFolderFormat& format);

// Which of the CSV files DriveFolderFiles writes (drive.yaml always).
struct DriveFolderRoles {
  bool head = true;
  bool objects = true;
  bool ego = true;
};
// The files of `drive`'s folder as {name, content}, in the order head.csv, objects.csv,
// ego.csv, drive.yaml; the classes by their names (ObjectClassName).
std::vector<std::pair<std::string, std::string>> DriveFolderFiles(
    const Drive& drive, const DriveFolderFormat& format, const DriveFolderRoles& roles = {});

// Streams a drive folder to disk: rows are appended as they are produced.
class DriveFolderWriter {
 public:
  static Result<DriveFolderWriter> Create(
      const std::string& folder, const DriveFolderFormat& format = DriveFolderFormat::Fixed());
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
  void Put(std::FILE* f);  // writes line_ to f
  std::string folder_;
  DriveFolderFormat format_;
  std::string line_;
  std::FILE* head_ = nullptr;
  std::FILE* objects_ = nullptr;
  std::FILE* ego_ = nullptr;
};

}  // namespace heed::io
