// Internal to heed_ingest: the head role (docs/method.md M10) of a recording, from head.pose
// (geometry_msgs/PoseStamped | QuaternionStamped) or from head.images through the image
// head-pose estimator the vision plugin installs (heed/ingest/image_head.h).
#pragma once

#include <memory>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/ingest/image_head.h"
#include "heed/ingest/topic_map.h"
#include "src/ingest/sources.h"

namespace heed::ingest::internal {

class HeadReader {
 public:
  // Samples go to `head`; `sources` outlives the reader.
  HeadReader(const TopicMap& map, Sources* sources, std::vector<HeadSample>* head)
      : map_(map), sources_(*sources), head_(*head) {}
  HeadReader(const HeadReader&) = delete;
  HeadReader& operator=(const HeadReader&) = delete;

  // Opens head.pose or head.images (the estimator made from head.headpose).
  Status Open();
  // After the last message: the images' head samples.
  Status Finish();

 private:
  Status Pose(Source* s, const recording::RawMessage& m);
  Status Images(Source* s, const recording::RawMessage& m);

  const TopicMap& map_;
  Sources& sources_;
  std::vector<HeadSample>& head_;
  std::unique_ptr<ImageHeadEstimator> images_;
};

}  // namespace heed::ingest::internal
