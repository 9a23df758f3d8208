// Helpers shared by the message decoder, the field reader and the JSON writer (not public).
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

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
// MinWireSize of every type of `schema` (index as schema.types), in one pass over the schema.
std::vector<uint64_t> MinWireSizes(const MessageSchema& schema);

// Reads a primitive at `p` in the given byte order.
template <typename T>
inline T Load(const uint8_t* p, bool big_endian) {
  if constexpr (sizeof(T) == 1) {
    return static_cast<T>(p[0]);
  } else {
    using U = std::conditional_t<sizeof(T) == 2, uint16_t,
                                 std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>;
    U u;
    std::memcpy(&u, p, sizeof(U));
    if (big_endian) {
      if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
      if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
      if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
    }
    return std::bit_cast<T>(u);
  }
}

// A bool..float64 primitive (or a time / duration) at `p` as double.
template <bool kBig>
inline double LoadAsDoubleT(FieldType t, const uint8_t* p) {
  switch (t) {
    case FieldType::kBool:
      return p[0] != 0 ? 1.0 : 0.0;
    case FieldType::kInt8:
      return static_cast<int8_t>(p[0]);
    case FieldType::kUInt8:
      return p[0];
    case FieldType::kInt16:
      return Load<int16_t>(p, kBig);
    case FieldType::kUInt16:
      return Load<uint16_t>(p, kBig);
    case FieldType::kInt32:
      return Load<int32_t>(p, kBig);
    case FieldType::kUInt32:
      return Load<uint32_t>(p, kBig);
    case FieldType::kInt64:
      return static_cast<double>(Load<int64_t>(p, kBig));
    case FieldType::kUInt64:
      return static_cast<double>(Load<uint64_t>(p, kBig));
    case FieldType::kFloat32:
      return Load<float>(p, kBig);
    case FieldType::kFloat64:
      return Load<double>(p, kBig);
    case FieldType::kTime:
      return Load<uint32_t>(p, kBig) + 1e-9 * Load<uint32_t>(p + 4, kBig);
    case FieldType::kDuration:
      return Load<int32_t>(p, kBig) + 1e-9 * Load<int32_t>(p + 4, kBig);
    default:
      return 0.0;
  }
}
inline double LoadAsDouble(FieldType t, const uint8_t* p, bool big_endian) {
  return big_endian ? LoadAsDoubleT<true>(t, p) : LoadAsDoubleT<false>(t, p);
}

// The CDR encapsulation header of a message: byte order and the largest alignment.
struct CdrHeader {
  bool big_endian = false;
  uint32_t max_align = 8;  // XCDR1: 8-byte types aligned to 8; plain XCDR2: to 4
};
// Checks the 4-byte header; the error names the encapsulation kind it does not support.
Status ReadCdrHeader(std::span<const uint8_t> data, CdrHeader* header);

}  // namespace heed::recording::internal
