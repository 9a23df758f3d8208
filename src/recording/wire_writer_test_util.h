// Test helpers: writes ROS 1 or CDR messages by hand (known bytes for the decoder tests).
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "heed/recording/message.h"

namespace heed::recording::testing {

class WireWriter {
 public:
  // CDR: writes the 4-byte encapsulation header (CDR_LE / CDR_BE, or plain XCDR2 kinds).
  explicit WireWriter(WireFormat format, bool big_endian = false, bool xcdr2 = false)
      : cdr_(format == WireFormat::kCdr), big_(big_endian), max_align_(xcdr2 ? 4 : 8) {
    if (cdr_) {
      bytes.push_back(0);
      bytes.push_back(static_cast<uint8_t>((xcdr2 ? 6 : 0) + (big_endian ? 0 : 1)));
      bytes.push_back(0);
      bytes.push_back(0);
    }
  }
  // A primitive, aligned in CDR to its size (at most 8, or 4 in XCDR2).
  template <typename T>
  WireWriter& Put(T v) {
    Align(sizeof(T));
    uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    if (big_) {
      for (size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(tmp[i], tmp[sizeof(T) - 1 - i]);
    }
    bytes.insert(bytes.end(), tmp, tmp + sizeof(T));
    return *this;
  }
  WireWriter& U8(uint8_t v) { return Put<uint8_t>(v); }
  WireWriter& U32(uint32_t v) { return Put<uint32_t>(v); }
  // ROS 1: uint32 length + bytes; CDR: uint32 length with the NUL, bytes, NUL.
  WireWriter& Str(std::string_view s) {
    U32(static_cast<uint32_t>(s.size() + (cdr_ ? 1 : 0)));
    bytes.insert(bytes.end(), s.begin(), s.end());
    if (cdr_) bytes.push_back(0);
    return *this;
  }
  WireWriter& Align(size_t n) {
    if (!cdr_) return *this;
    const size_t a = n < max_align_ ? n : max_align_;
    while ((bytes.size() - 4) % a != 0) bytes.push_back(0);
    return *this;
  }
  std::vector<uint8_t> bytes;

 private:
  bool cdr_;
  bool big_;
  size_t max_align_;
};

// ParseSchema that must succeed (a failure fails the test and gives an empty schema).
inline MessageSchema MustParse(const std::string& type, const std::string& def, WireFormat f) {
  auto s = ParseSchema(type, def, f);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return s.ok() ? *s : MessageSchema{};
}

}  // namespace heed::recording::testing
