#include "heed/core/camera.h"

#include <cctype>

namespace heed {

std::optional<ClassSize> FinerVehicleSize(std::string_view type) {
  std::string s;
  for (char c : type) {
    if (c != ' ' && c != '\t' && c != '\r') {
      s.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
    }
  }
  if (s == "van") return ClassSize{5.0, 1.9};
  if (s == "truck") return ClassSize{10.0, 2.5};
  if (s == "bus") return ClassSize{12.0, 2.55};
  if (s == "tram") return ClassSize{15.0, 2.6};
  return std::nullopt;
}

}  // namespace heed
