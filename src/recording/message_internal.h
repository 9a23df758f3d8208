// Helpers shared by the message decoder, the field reader and the JSON writer (not public).
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "heed/recording/message.h"

namespace heed::recording::internal {

// "pkg/msg/Type" -> "pkg/Type" (any middle segment is dropped); other names unchanged.
std::string NormalizeTypeName(std::string_view name);

// True for a ROS 2 builtin_interfaces/Time or Duration message laid out as {int32 sec,
// uint32 nanosec}: read as one time value by FieldReader and Value::AsDouble.
bool IsRos2TimeMessage(const MessageDef& def);

// Smallest number of bytes a value of `field` can take on the wire (alignment ignored), or
// a large saturated number for absurd fixed arrays. Used to reject counts the buffer cannot
// hold before anything is allocated.
uint64_t MinWireSize(const MessageSchema& schema, const FieldDef& field);
uint64_t MinWireSize(const MessageSchema& schema, int32_t type_index);

// Reads a primitive of `size` bytes at `p` in the given byte order.
template <typename T>
inline T Load(const uint8_t* p, bool big_endian) {
  T v;
  if (!big_endian) {
    std::memcpy(&v, p, sizeof(T));
    return v;
  }
  uint8_t tmp[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i) tmp[i] = p[sizeof(T) - 1 - i];
  std::memcpy(&v, tmp, sizeof(T));
  return v;
}

// A bool..float64 primitive at `p` as double.
inline double LoadAsDouble(FieldType t, const uint8_t* p, bool big_endian) {
  switch (t) {
    case FieldType::kBool: return p[0] != 0 ? 1.0 : 0.0;
    case FieldType::kInt8: return static_cast<int8_t>(p[0]);
    case FieldType::kUInt8: return p[0];
    case FieldType::kInt16: return Load<int16_t>(p, big_endian);
    case FieldType::kUInt16: return Load<uint16_t>(p, big_endian);
    case FieldType::kInt32: return Load<int32_t>(p, big_endian);
    case FieldType::kUInt32: return Load<uint32_t>(p, big_endian);
    case FieldType::kInt64: return static_cast<double>(Load<int64_t>(p, big_endian));
    case FieldType::kUInt64: return static_cast<double>(Load<uint64_t>(p, big_endian));
    case FieldType::kFloat32: return Load<float>(p, big_endian);
    case FieldType::kFloat64: return Load<double>(p, big_endian);
    case FieldType::kTime:
      return Load<uint32_t>(p, big_endian) + 1e-9 * Load<uint32_t>(p + 4, big_endian);
    case FieldType::kDuration:
      return Load<int32_t>(p, big_endian) + 1e-9 * Load<int32_t>(p + 4, big_endian);
    default: return 0.0;
  }
}

// The CDR encapsulation header of a message: byte order and the largest alignment.
struct CdrHeader {
  bool big_endian = false;
  uint32_t max_align = 8;  // XCDR1: 8-byte types aligned to 8; plain XCDR2: to 4
};
// Checks the 4-byte header; the error names the encapsulation kind it does not support.
Status ReadCdrHeader(std::span<const uint8_t> data, CdrHeader* header);

}  // namespace heed::recording::internal
