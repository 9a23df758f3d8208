#include "heed/io/sites.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <system_error>

#include "heed/core/config_file.h"

namespace heed::io {
namespace fs = std::filesystem;

namespace {

// Line number of byte offset `pos` in `text` (1-based).
size_t LineOf(const std::string& text, size_t pos) {
  pos = std::min(pos, text.size());
  return 1 +
         static_cast<size_t>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n'));
}

// The values under every "coordinates" key of a GeoJSON file, kept compactly while parsing (a
// byte per token, 8 per number: ~20 B per [x, y] vertex instead of nlohmann's ~100 B tree).
struct CoordTokens {
  enum Kind : uint8_t { kBegin, kEnd, kNumber, kOther };
  std::vector<uint8_t> kinds;
  std::vector<double> numbers;  // one per kNumber, in order
};

// Reads one CoordTokens value with a cursor.
class CoordCursor {
 public:
  explicit CoordCursor(const CoordTokens& t) : t_(t) {}
  bool done() const { return k_ >= t_.kinds.size(); }
  CoordTokens::Kind peek() const {
    return done() ? CoordTokens::kEnd : static_cast<CoordTokens::Kind>(t_.kinds[k_]);
  }
  void Next() {
    if (peek() == CoordTokens::kNumber) ++n_;
    ++k_;
  }
  double Number() {
    const double v = t_.numbers[n_];
    Next();
    return v;
  }
  // Skips one value (an array with what it holds).
  void Skip() {
    size_t depth = 0;
    do {
      const auto kind = peek();
      if (kind == CoordTokens::kBegin) ++depth;
      if (kind == CoordTokens::kEnd && depth > 0) --depth;
      Next();
    } while (depth > 0 && !done());
  }

 private:
  const CoordTokens& t_;
  size_t k_ = 0, n_ = 0;
};

// nlohmann's DOM builder for everything but "coordinates": those go into CoordTokens (the
// DOM holds the index of their CoordTokens instead), so a 10^6-vertex polygon stays small.
class SitesSax {
 public:
  using json = nlohmann::json;
  SitesSax(json* root, uint64_t max_numbers) : dom_(*root, false), max_numbers_(max_numbers) {}

  bool null() {
    return Value(CoordTokens::kOther, [&] { return dom_.null(); });
  }
  bool boolean(bool v) {
    return Value(CoordTokens::kOther, [&] { return dom_.boolean(v); });
  }
  bool number_integer(json::number_integer_t v) {
    return Number(static_cast<double>(v), [&] { return dom_.number_integer(v); });
  }
  bool number_unsigned(json::number_unsigned_t v) {
    return Number(static_cast<double>(v), [&] { return dom_.number_unsigned(v); });
  }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return Number(v, [&] { return dom_.number_float(v, s); });
  }
  bool string(json::string_t& v) {
    return Value(CoordTokens::kOther, [&] { return dom_.string(v); });
  }
  bool binary(json::binary_t& v) {
    return Value(CoordTokens::kOther, [&] { return dom_.binary(v); });
  }
  bool start_object(size_t n) {
    if (in_coords_ || next_is_coords_) {
      Begin();
      ++skip_objects_;
      if (skip_objects_ == 1) Token(CoordTokens::kOther);
      return true;
    }
    return dom_.start_object(n);
  }
  bool key(json::string_t& k) {
    if (in_coords_) return true;
    next_is_coords_ = k == "coordinates";
    return dom_.key(k);
  }
  bool end_object() {
    if (!in_coords_) return dom_.end_object();
    --skip_objects_;
    return MaybeEnd();
  }
  bool start_array(size_t n) {
    if (!in_coords_ && !next_is_coords_) return dom_.start_array(n);
    Begin();
    if (skip_objects_ == 0) {
      Token(CoordTokens::kBegin);
      ++depth_;
    }
    return true;
  }
  bool end_array() {
    if (!in_coords_) return dom_.end_array();
    if (skip_objects_ == 0) {
      Token(CoordTokens::kEnd);
      --depth_;
    }
    return MaybeEnd();
  }
  template <class Exception>
  bool parse_error(size_t byte, const std::string&, const Exception& e) {
    error_byte = byte;
    error = e.what();
    return false;
  }

  std::vector<CoordTokens> coords;
  std::string error;  // a parse error of nlohmann, or too many coordinates
  size_t error_byte = 0;
  bool too_many = false;

 private:
  void Begin() {
    if (in_coords_) return;
    in_coords_ = true;
    next_is_coords_ = false;
    coords.emplace_back();
  }
  void Token(CoordTokens::Kind k) { coords.back().kinds.push_back(k); }
  // The end of the "coordinates" value: its index into `coords` goes into the DOM.
  bool MaybeEnd() {
    if (depth_ > 0 || skip_objects_ > 0) return true;
    in_coords_ = false;
    return dom_.number_unsigned(coords.size() - 1);
  }
  template <class F>
  bool Value(CoordTokens::Kind k, F&& dom_value) {
    if (!in_coords_ && !next_is_coords_) return dom_value();
    Begin();
    if (skip_objects_ == 0) Token(k);
    return MaybeEnd();
  }
  template <class F>
  bool Number(double v, F&& dom_value) {
    if (!in_coords_ && !next_is_coords_) return dom_value();
    Begin();
    if (skip_objects_ == 0) {
      if (++numbers_ > max_numbers_) {
        too_many = true;
        return false;
      }
      Token(CoordTokens::kNumber);
      coords.back().numbers.push_back(v);
    }
    return MaybeEnd();
  }

  nlohmann::detail::json_sax_dom_parser<json> dom_;
  uint64_t max_numbers_;
  uint64_t numbers_ = 0;
  bool next_is_coords_ = false, in_coords_ = false;
  size_t depth_ = 0, skip_objects_ = 0;
};

Result<Polygon> ParseRing(CoordCursor& c, const std::string& where) {
  if (c.peek() != CoordTokens::kBegin) {
    return InvalidInput(where + ": a ring must be an array of [x, y]");
  }
  c.Next();
  Polygon p;
  for (size_t i = 0; c.peek() != CoordTokens::kEnd; ++i) {
    if (c.peek() != CoordTokens::kBegin) {
      return InvalidInput(fmt::format("{}: point {} is not [x, y]", where, i));
    }
    c.Next();
    Vec2 v;
    for (double* xy : {&v.x, &v.y}) {
      if (c.peek() != CoordTokens::kNumber) {
        return InvalidInput(fmt::format("{}: point {} is not [x, y]", where, i));
      }
      *xy = c.Number();
    }
    while (c.peek() != CoordTokens::kEnd) c.Skip();  // a third coordinate, ...
    c.Next();
    if (!std::isfinite(v.x) || !std::isfinite(v.y)) {
      return InvalidInput(fmt::format("{}: point {} is not finite", where, i));
    }
    p.vertices.push_back(v);
  }
  c.Next();
  // GeoJSON closes rings by repeating the first point; drop it.
  if (p.vertices.size() >= 2 && p.vertices.front().x == p.vertices.back().x &&
      p.vertices.front().y == p.vertices.back().y) {
    p.vertices.pop_back();
  }
  if (p.vertices.size() < 3) {
    return InvalidInput(fmt::format("{}: polygon has {} distinct points, needs at least 3", where,
                                    p.vertices.size()));
  }
  p.vertices.shrink_to_fit();
  return p;
}

// The rings of a Polygon's or MultiPolygon's coordinates.
Status ParseRings(const CoordTokens& t, bool multi, const std::string& where,
                  std::vector<Polygon>* rings) {
  CoordCursor c(t);
  c.Next();  // the coordinates' '['
  size_t k = 0;
  auto ring_list = [&]() -> Status {
    while (c.peek() != CoordTokens::kEnd) {
      auto ring = ParseRing(c, fmt::format("{} ring {}", where, k++));
      if (!ring) return ring.status();
      rings->push_back(std::move(*ring));
    }
    c.Next();
    return Status::Ok();
  };
  if (!multi) return ring_list();
  while (c.peek() != CoordTokens::kEnd) {
    if (c.peek() != CoordTokens::kBegin) {
      return InvalidInput(where + ": MultiPolygon member is not an array");
    }
    c.Next();
    HEED_RETURN_IF_ERROR(ring_list());
  }
  return Status::Ok();
}

}  // namespace

std::string SitesOptions::Validate() const {
  if (max_vertices == 0) return "max_vertices must be > 0";
  return {};
}

namespace {
Result<std::vector<Site>> ParseSitesGeoJsonUnguarded(const std::string& text,
                                                     const std::string& path,
                                                     const SitesOptions& options) {
  nlohmann::json j;
  SitesSax sax(&j, 2 * options.max_vertices);
  if (!nlohmann::json::sax_parse(text, &sax)) {
    if (sax.too_many) {
      return InvalidInput(fmt::format(
          "{}: more than {} vertices ({} coordinate numbers) in the site polygons: too large "
          "(SitesOptions::max_vertices)",
          path, options.max_vertices, 2 * options.max_vertices));
    }
    std::string what = sax.error;
    const auto p = what.find("syntax error");
    if (p != std::string::npos) what = what.substr(p);
    return InvalidInput(
        fmt::format("{}:{}: malformed GeoJSON: {}", path, LineOf(text, sax.error_byte), what));
  }
  if (!j.is_object() || j.value("type", "") != "FeatureCollection" || !j.contains("features") ||
      !j["features"].is_array()) {
    return InvalidInput(
        fmt::format("{}: expected a GeoJSON FeatureCollection with 'features'", path));
  }
  std::vector<Site> sites;
  std::set<std::string> names;
  const auto& features = j["features"];
  for (size_t i = 0; i < features.size(); ++i) {
    const auto& f = features[i];
    const std::string where0 = fmt::format("{}: features[{}]", path, i);
    if (!f.is_object()) return InvalidInput(where0 + ": not an object");
    if (!f.contains("properties") || !f["properties"].is_object() ||
        !f["properties"].contains("name") || !f["properties"]["name"].is_string()) {
      return InvalidInput(where0 + ": missing properties.name");
    }
    Site s;
    s.name = f["properties"]["name"].get<std::string>();
    if (s.name.empty() || s.name.find_first_of("/,\n\"") != std::string::npos) {
      return InvalidInput(where0 +
                          ": properties.name must be non-empty and free of / , \" and newlines");
    }
    const std::string where = fmt::format("{} ('{}')", where0, s.name);
    if (!names.insert(s.name).second) return InvalidInput(where + ": site name used twice");
    if (!f.contains("geometry") || !f["geometry"].is_object()) {
      return InvalidInput(where + ": missing geometry");
    }
    const auto& g = f["geometry"];
    const std::string type = g.value("type", "");
    // "coordinates" holds the index of its tokens (SitesSax).
    const CoordTokens* coords = nullptr;
    if (g.contains("coordinates") && g["coordinates"].is_number_unsigned()) {
      coords = &sax.coords[g["coordinates"].get<size_t>()];
    }
    if (coords == nullptr || coords->kinds.empty() || coords->kinds[0] != CoordTokens::kBegin) {
      return InvalidInput(where + ": geometry has no coordinates");
    }
    if (type != "Polygon" && type != "MultiPolygon") {
      return InvalidInput(fmt::format("{}: geometry type '{}' is not Polygon", where, type));
    }
    HEED_RETURN_IF_ERROR(ParseRings(*coords, type == "MultiPolygon", where, &s.rings));
    if (s.rings.empty()) return InvalidInput(where + ": polygon has no rings");
    s.bounds = BoundingBox(s.rings[0]);
    for (const auto& r : s.rings) {
      const Box2 b = BoundingBox(r);
      s.bounds.min_x = std::min(s.bounds.min_x, b.min_x);
      s.bounds.min_y = std::min(s.bounds.min_y, b.min_y);
      s.bounds.max_x = std::max(s.bounds.max_x, b.max_x);
      s.bounds.max_y = std::max(s.bounds.max_y, b.max_y);
    }
    sites.push_back(std::move(s));
  }
  if (sites.empty())
    return InvalidInput(fmt::format("{}: the FeatureCollection has no features", path));
  return sites;
}

}  // namespace

Result<std::vector<Site>> ParseSitesGeoJson(const std::string& text, const std::string& path,
                                            const SitesOptions& options) {
  if (const std::string e = options.Validate(); !e.empty()) {
    return InvalidInput(fmt::format("{}: sites options: {}", path, e));
  }
  // A value of the wrong type where a key is read (`"version": "x"`, `"type": 3`) throws
  // nlohmann::json::type_error: bad input, not a crash. Out of memory (a limit below what
  // the file needs) is an error too, not an abort.
  try {
    return ParseSitesGeoJsonUnguarded(text, path, options);
  } catch (const nlohmann::json::exception& e) {
    return InvalidInput(fmt::format("{}: malformed GeoJSON: {}", path, e.what()));
  } catch (const std::bad_alloc&) {
    return InvalidInput(fmt::format("{}: too large to parse in the memory available ({} bytes)",
                                    path, text.size()));
  }
}

Result<std::vector<Site>> ReadSitesGeoJson(const std::string& path, const SitesOptions& options) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {  // a pipe, say: read as a stream (size-capped)
    auto text = ReadConfigFile(path, "sites GeoJSON", ConfigSyntax::kGeoJson);
    if (!text) return text.status();
    return ParseSitesGeoJson(*text, path, options);
  }
  const uintmax_t size = fs::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (!in || ec) return IoError(fmt::format("{}: cannot open", path));
  HEED_RETURN_IF_ERROR(CheckConfigSize(path, "sites GeoJSON", size, ConfigSyntax::kGeoJson));
  std::string text;
  try {
    text.resize(static_cast<size_t>(size));  // read in place: no second copy of the file
  } catch (const std::exception&) {
    return InvalidInput(
        fmt::format("{}: too large to read in the memory available ({} bytes)", path, size));
  }
  if (!in.read(text.data(), static_cast<std::streamsize>(size))) {
    return IoError(fmt::format("{}: cannot read", path));
  }
  return ParseSitesGeoJson(text, path, options);
}

Status WriteSitesGeoJson(const std::string& path, const std::vector<Site>& sites) {
  nlohmann::json fc = {{"type", "FeatureCollection"}, {"features", nlohmann::json::array()}};
  for (const Site& s : sites) {
    nlohmann::json rings = nlohmann::json::array();
    for (const Polygon& r : s.rings) {
      nlohmann::json ring = nlohmann::json::array();
      for (const Vec2& v : r.vertices) ring.push_back({v.x, v.y});
      if (!r.vertices.empty()) ring.push_back({r.vertices[0].x, r.vertices[0].y});
      rings.push_back(ring);
    }
    fc["features"].push_back({{"type", "Feature"},
                              {"properties", {{"name", s.name}}},
                              {"geometry", {{"type", "Polygon"}, {"coordinates", rings}}}});
  }
  std::ofstream out(path);
  out << fc.dump(1) << "\n";
  if (!out) return IoError(fmt::format("{}: write failed", path));
  return Status::Ok();
}

}  // namespace heed::io
