#include "heed/ingest/point_cloud.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace heed::ingest {

using recording::Value;
namespace {

// sensor_msgs/PointField datatypes.
enum : int { kInt8 = 1, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

int DatatypeSize(int t) {
  switch (t) {
    case kInt8: case kUInt8: return 1;
    case kInt16: case kUInt16: return 2;
    case kInt32: case kUInt32: case kFloat32: return 4;
    case kFloat64: return 8;
    default: return 0;
  }
}

template <typename T>
T Load(const uint8_t* p, bool swap) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (swap) {
    for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

double LoadAs(int type, const uint8_t* p, bool swap) {
  switch (type) {
    case kInt8: return static_cast<int8_t>(*p);
    case kUInt8: return *p;
    case kInt16: return Load<int16_t>(p, swap);
    case kUInt16: return Load<uint16_t>(p, swap);
    case kInt32: return Load<int32_t>(p, swap);
    case kUInt32: return Load<uint32_t>(p, swap);
    case kFloat32: return Load<float>(p, swap);
    default: return Load<double>(p, swap);
  }
}

std::optional<double> Number(const Value& msg, const char* name) {
  const Value* v = msg.Field(name);
  return v == nullptr ? std::nullopt : v->AsDouble();
}

const Value* FieldEither(const Value& msg, const char* ros1, const char* ros2) {
  const Value* v = msg.Field(ros1);
  return v != nullptr ? v : msg.Field(ros2);
}

}  // namespace

Result<std::vector<Eigen::Vector3d>> PointCloudXyz(const Value& msg) {
  const Value* fields = msg.Field("fields");
  const Value* data = msg.Field("data");
  if (fields == nullptr || fields->kind != Value::Kind::kArray) {
    return InvalidInput("field 'fields' is not a PointField array");
  }
  if (data == nullptr || data->kind != Value::Kind::kPrimitiveArray || data->count != data->bytes.size()) {
    return InvalidInput("field 'data' is not a byte array");
  }
  const auto height = Number(msg, "height"), width = Number(msg, "width"),
             point_step = Number(msg, "point_step"), row_step = Number(msg, "row_step"),
             big = Number(msg, "is_bigendian");
  if (!height || !width || !point_step || !row_step) {
    return InvalidInput("field 'height', 'width', 'point_step' or 'row_step' is missing");
  }
  struct Axis {
    int offset = -1, type = 0;
  } axes[3];
  const char* names[3] = {"x", "y", "z"};
  for (const Value& f : fields->items) {
    const Value* name = f.Field("name");
    if (name == nullptr || name->kind != Value::Kind::kString) continue;
    for (int a = 0; a < 3; ++a) {
      if (name->str != names[a]) continue;
      const double off = Number(f, "offset").value_or(-1), type = Number(f, "datatype").value_or(0),
                   count = Number(f, "count").value_or(1);
      const int size = DatatypeSize(static_cast<int>(type));
      if (size == 0) {
        return InvalidInput(fmt::format("field '{}': datatype {} is not a PointField type",
                                        names[a], type));
      }
      if (count < 1) return InvalidInput(fmt::format("field '{}': count is 0", names[a]));
      if (!(off >= 0) || off + size > *point_step) {
        return InvalidInput(fmt::format("field '{}': offset {} + {} bytes is past point_step {}",
                                        names[a], off, size, *point_step));
      }
      axes[a] = {static_cast<int>(off), static_cast<int>(type)};
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (axes[a].offset < 0) {
      return InvalidInput(fmt::format("no point field '{}' (PointCloud2 fields must name x, y, z)",
                                      names[a]));
    }
  }
  const uint64_t h = static_cast<uint64_t>(*height), w = static_cast<uint64_t>(*width),
                 ps = static_cast<uint64_t>(*point_step), rs = static_cast<uint64_t>(*row_step);
  if (h > 0 && w > 0) {
    if (w * ps > rs) {
      return InvalidInput(fmt::format("field 'row_step': {} is less than width {} x point_step {}",
                                      rs, w, ps));
    }
    if ((h - 1) * rs + w * ps > data->bytes.size()) {
      return InvalidInput(fmt::format("field 'data': {} bytes, height {} x row_step {} needs more",
                                      data->bytes.size(), h, rs));
    }
  }
  const bool swap = (big.value_or(0) != 0) != (std::endian::native == std::endian::big);
  std::vector<Eigen::Vector3d> out;
  out.reserve(h * w);
  const uint8_t* base = data->bytes.data();
  for (uint64_t r = 0; r < h; ++r) {
    const uint8_t* row = base + r * rs;
    for (uint64_t c = 0; c < w; ++c) {
      const uint8_t* p = row + c * ps;
      const Eigen::Vector3d v(LoadAs(axes[0].type, p + axes[0].offset, swap),
                              LoadAs(axes[1].type, p + axes[1].offset, swap),
                              LoadAs(axes[2].type, p + axes[2].offset, swap));
      if (v.allFinite()) out.push_back(v);
    }
  }
  return out;
}

perception::CameraModel CameraCalibration::Camera(const Eigen::Matrix4d& camera_from_lidar) const {
  perception::CameraModel c;
  c.name = frame_id;
  // The same products as io::KittiCalib::Camera2 (P2 * (R0_rect * Tr_velo_to_cam)).
  c.camera_from_lidar = rectification * camera_from_lidar;
  c.image_from_lidar = projection * c.camera_from_lidar;
  c.width = width;
  c.height = height;
  return c;
}

Result<CameraCalibration> ReadCameraInfo(const Value& msg) {
  auto matrix = [&](const char* ros1, const char* ros2, size_t n, double* out) -> Status {
    const Value* v = FieldEither(msg, ros1, ros2);
    if (v == nullptr || v->kind != Value::Kind::kPrimitiveArray || v->count != n) {
      return InvalidInput(fmt::format("field '{}' is not {} numbers", ros1, n));
    }
    for (size_t i = 0; i < n; ++i) {
      out[i] = v->ArrayElement(i);
      if (!std::isfinite(out[i])) return InvalidInput(fmt::format("field '{}' is not finite", ros1));
    }
    return Status::Ok();
  };
  double p[12], r[9];
  HEED_RETURN_IF_ERROR(matrix("P", "p", 12, p));
  HEED_RETURN_IF_ERROR(matrix("R", "r", 9, r));
  const double width = Number(msg, "width").value_or(0), height = Number(msg, "height").value_or(0);
  if (!(width > 0) || !(height > 0) || width > 1e6 || height > 1e6) {
    return InvalidInput("field 'width' or 'height' is 0 (or not a size)");
  }
  CameraCalibration c;
  if (!std::all_of(r, r + 9, [](double x) { return x == 0.0; })) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) c.rectification(i, j) = r[3 * i + j];
    }
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) c.projection(i, j) = p[4 * i + j];
  }
  if (c.projection.isZero()) {
    return InvalidInput("field 'P' is all zeros (the camera is not calibrated)");
  }
  c.width = static_cast<int>(width);
  c.height = static_cast<int>(height);
  if (const Value* f = msg.Find("header.frame_id"); f != nullptr && f->kind == Value::Kind::kString) {
    c.frame_id = std::string(f->str);
  }
  return c;
}

}  // namespace heed::ingest
