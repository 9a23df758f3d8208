// Internal to heed_ingest: the ego role (docs/method.md M10) of a recording: a pose topic
// (nav_msgs/Odometry | geometry_msgs/PoseStamped | PoseWithCovarianceStamped), the /tf chain
// parent <- ... <- child, or sensor_msgs/NavSatFix positions in the local tangent plane (geo.h)
// with the heading of a sensor_msgs/Imu fused in (its mount from the map or /tf_static).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "heed/core/drive.h"
#include "heed/core/status.h"
#include "heed/ingest/topic_map.h"
#include "heed/ingest/transform.h"
#include "src/ingest/sources.h"

namespace heed::ingest::internal {

class EgoReader {
 public:
  // Poses go to `ego`; /tf and /tf_static go into `tf` (shared with the objects' lidar).
  EgoReader(const TopicMap& map, Sources* sources, TransformBuffer* tf, std::vector<EgoPose>* ego)
      : map_(map), sources_(*sources), tf_(*tf), ego_(*ego) {}
  EgoReader(const EgoReader&) = delete;
  EgoReader& operator=(const EgoReader&) = delete;

  Status Open();
  // After the last message: the fixes with the IMU heading; an error when no pose was read.
  Status Finish();

 private:
  Status PoseMessage(Source* s, const recording::RawMessage& m);
  Status TfMessage(Source* s, const recording::RawMessage& m);
  Status FixMessage(Source* s, const recording::RawMessage& m);
  Status ImuMessage(Source* s, const recording::RawMessage& m);
  Status Add(Source* s, const EgoPose& e, bool replace_equal);
  Status FinishFromFix();

  const TopicMap& map_;
  Sources& sources_;
  TransformBuffer& tf_;
  std::vector<EgoPose>& ego_;

  enum class Kind { kOdometry, kPose, kPoseCov, kTf } kind_ = Kind::kPose;
  std::string tf_parent_, tf_child_;  // kTf: the chain
  // Fix + IMU.
  struct Fix {
    double t, lat, lon, alt;
  };
  std::vector<Fix> fixes_;
  std::vector<std::pair<double, double>> imu_yaw_;  // t, yaw rad (of world <- imu <- base)
  std::vector<std::pair<double, Quat>> imu_q_;      // imu_mount tf: t, world <- imu (raw)
  std::string imu_frame_;                           // the first Imu's header.frame_id
};

}  // namespace heed::ingest::internal
