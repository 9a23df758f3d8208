// Internal to heed_ingest: the objects role (docs/method.md M10) of a recording: objects (one per
// message or an array of them) in the vehicle or the map frame, tracked (with ids) or
// detections run through `heed track`'s tracker, or 2-D boxes localised in a point cloud
// (box_cloud_reader).
#pragma once

#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/ingest/topic_map.h"
#include "heed/ingest/transform.h"
#include "heed/tracking/config.h"
#include "src/ingest/box_cloud_reader.h"
#include "src/ingest/sources.h"

namespace heed::ingest::internal {

class ObjectsReader {
 public:
  ObjectsReader(const TopicMap& map, const tracking::TrackerConfig& tracker, Sources* sources,
                TransformBuffer* tf)
      : map_(map), tracker_(tracker), sources_(*sources), box_cloud_(map, sources, tf, &objects_) {}
  ObjectsReader(const ObjectsReader&) = delete;
  ObjectsReader& operator=(const ObjectsReader&) = delete;

  Status Open();
  // After the last message and the ego role: drive->objects in the vehicle frame (map-frame
  // positions through drive->ego), run through the tracker unless the map says they are
  // tracked; the unknown-class rows counted.
  Status Finish(Drive* drive);

 private:
  Status ObjectsMessage(Source* s, const recording::RawMessage& m);

  const TopicMap& map_;
  const tracking::TrackerConfig& tracker_;
  Sources& sources_;
  std::vector<Detection> objects_;  // before the frame conversion / tracker
  BoxCloudReader box_cloud_;
};

}  // namespace heed::ingest::internal
