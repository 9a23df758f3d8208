// Internal to heed_ingest: the boxes + point cloud objects source (docs/method.md M10): 2-D boxes,
// each box message paired with the nearest sensor_msgs/PointCloud2 and localised through the
// sensor_msgs/CameraInfo camera as `heed localise` does; the detections then go through the
// tracker with the other untracked objects (objects_reader).
#pragma once

#include <Eigen/Dense>
#include <deque>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/ingest/point_cloud.h"
#include "heed/ingest/topic_map.h"
#include "heed/ingest/transform.h"
#include "heed/perception/lidar_camera.h"
#include "src/ingest/sources.h"

namespace heed::ingest::internal {

class BoxCloudReader {
 public:
  // Detections (vehicle frame, no ids) go to `detections`; the lidar's extrinsics are looked
  // up in `tf` (filled from /tf_static here or by the ego reader).
  BoxCloudReader(const TopicMap& map, Sources* sources, TransformBuffer* tf,
                 std::vector<Detection>* detections)
      : map_(map), sources_(*sources), tf_(*tf), detections_(*detections) {}
  BoxCloudReader(const BoxCloudReader&) = delete;
  BoxCloudReader& operator=(const BoxCloudReader&) = delete;

  // Opens the boxes, cloud and camera_info topics, and /tf_static unless `have_static_tf`
  // (another role reads it already) or both transforms are matrices.
  Status Open(bool have_static_tf);
  // After the last message: the box messages still waiting for their cloud.
  Status Finish() { return ResolveBoxes(true); }

 private:
  Status BoxesMessage(Source* s, const recording::RawMessage& m);
  Status CloudMessage(Source* s, const recording::RawMessage& m);
  Status CameraInfoMessage(Source* s, const recording::RawMessage& m);
  // Localises the pending box messages whose nearest cloud is known (all of them at the end).
  Status ResolveBoxes(bool at_end);

  const TopicMap& map_;
  Sources& sources_;
  TransformBuffer& tf_;
  std::vector<Detection>& detections_;

  // Box messages waiting for their cloud, the recent clouds, the camera.
  struct BoxScan {
    double t;
    size_t index;  // message index on the boxes topic
    std::vector<perception::Box2D> boxes;
  };
  struct Cloud {
    double t;
    std::string frame;
    std::vector<Eigen::Vector3d> points;
  };
  std::deque<BoxScan> pending_boxes_;
  std::deque<Cloud> clouds_;
  std::optional<CameraCalibration> camera_;
  double last_box_t_ = -std::numeric_limits<double>::infinity();
  perception::LocaliserOptions localiser_;
};

}  // namespace heed::ingest::internal
