// 2D detection boxes per lidar frame, the input of `heed localise`: BOXES.csv with columns
// t,frame,class,x1,y1,x2,y2 (pixels of the camera image) and an optional score.
#pragma once

#include <string>
#include <vector>

#include "heed/core/camera.h"
#include "heed/core/status.h"

namespace heed::io {

struct FrameBoxes {
  double t = 0.0;       // seconds
  long long frame = 0;  // names the point cloud
  std::vector<Box2D> boxes;
};

struct BoxesCsvSummary {
  std::vector<FrameBoxes> frames;  // in file order (time order)
  size_t rows = 0;                 // data rows read
  size_t unknown_class = 0;        // rows skipped: a class heed does not track
  size_t below_score = 0;          // rows skipped: score < min_score
};

// Rows sorted by time; the rows of a frame together and with one time. A row with a bad number,
// a non-finite or empty box, or a frame out of order is an error naming the file and line.
Result<BoxesCsvSummary> ReadBoxesCsv(const std::string& path, double min_score = 0.0);

}  // namespace heed::io
