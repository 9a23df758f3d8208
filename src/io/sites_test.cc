#include "heed/io/sites.h"

#include <gtest/gtest.h>

#include <string>

#include "src/testing/test_util.h"

namespace heed::io {
namespace {

using heed::testing::ScratchDir;

constexpr const char* kSites = R"({"type": "FeatureCollection", "features": [
 {"type": "Feature", "properties": {"name": "junction"},
  "geometry": {"type": "Polygon", "coordinates": [[[0,0],[10,0],[10,10],[0,10],[0,0]]]}}]})";

TEST(SitesTest, ParsesPolygons) {
  auto s = ParseSitesGeoJson(kSites, "sites.geojson");
  ASSERT_TRUE(s) << s.status().message();
  ASSERT_EQ(s->size(), 1u);
  EXPECT_EQ((*s)[0].name, "junction");
  EXPECT_EQ((*s)[0].rings[0].vertices.size(), 4u);  // closing point dropped
  EXPECT_TRUE(PointInSite((*s)[0], {10, 5}));
}

TEST(SitesTest, RoundTrip) {
  ScratchDir dir;
  auto s = ParseSitesGeoJson(kSites, "x");
  ASSERT_TRUE(s);
  const std::string p = dir.Sub("s.geojson");
  ASSERT_TRUE(WriteSitesGeoJson(p, *s).ok());
  auto back = ReadSitesGeoJson(p);
  ASSERT_TRUE(back);
  EXPECT_EQ((*back)[0].rings[0].vertices.size(), 4u);
}

TEST(SitesTest, Badarg) {
  auto err = [](const std::string& text) {
    auto s = ParseSitesGeoJson(text, "s.geojson");
    return s ? std::string() : s.status().message();
  };
  EXPECT_EQ(err("{\"type\": \"FeatureCollection\",\n \"features\": [}"),
            "s.geojson:2: malformed GeoJSON: syntax error while parsing value - unexpected '}'; "
            "expected '[', '{', or a literal");
  EXPECT_EQ(err(R"({"type": "Feature"})"),
            "s.geojson: expected a GeoJSON FeatureCollection with 'features'");
  EXPECT_EQ(err(R"({"type": "FeatureCollection", "features": [{"type": "Feature",
    "properties": {"name": "a"}, "geometry": {"type": "Polygon",
    "coordinates": [[[0,0],[1,0],[0,0]]]}}]})"),
            "s.geojson: features[0] ('a') ring 0: polygon has 2 distinct points, needs at least 3");
  EXPECT_EQ(err(R"({"type": "FeatureCollection", "features": [{"type": "Feature",
    "properties": {}, "geometry": {"type": "Polygon", "coordinates": []}}]})"),
            "s.geojson: features[0]: missing properties.name");
  EXPECT_EQ(err(R"({"type": "FeatureCollection", "features": [{"type": "Feature",
    "properties": {"name": "p"}, "geometry": {"type": "Point", "coordinates": [1, 2]}}]})"),
            "s.geojson: features[0] ('p'): geometry type 'Point' is not Polygon");
  EXPECT_EQ(err(R"({"type": "FeatureCollection", "features": []})"),
            "s.geojson: the FeatureCollection has no features");
}

// The coordinates are parsed into compact tokens (SitesSax), not nlohmann's tree: every shape
// of bad coordinates still gets its own message, odd values beside them are skipped, and the
// vertex cap is an error naming the option.
TEST(SitesTest, CoordinatesOfEveryShape_badarg) {
  auto parse = [](const std::string& geometry, const SitesOptions& o = {}) {
    return ParseSitesGeoJson(R"({"type": "FeatureCollection", "features": [{"type": "Feature",
      "properties": {"name": "a", "coordinates": [1, {"x": [2]}]}, "geometry": )" +
                                 geometry + "}]}",
                             "s.geojson", o);
  };
  auto err = [&](const std::string& geometry) {
    auto s = parse(geometry);
    return s ? std::string() : s.status().message();
  };
  const std::string where = "s.geojson: features[0] ('a')";
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": 5})"),
            where + ": geometry has no coordinates");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": {"a": [1, 2]}})"),
            where + ": geometry has no coordinates");
  EXPECT_EQ(err(R"({"type": "Polygon"})"), where + ": geometry has no coordinates");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": []})"), where + ": polygon has no rings");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": [7]})"),
            where + " ring 0: a ring must be an array of [x, y]");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": [[[0,0],[1,0],"x"]]})"),
            where + " ring 0: point 2 is not [x, y]");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": [[[0,0],[1,0],[1]]]})"),
            where + " ring 0: point 2 is not [x, y]");
  EXPECT_EQ(err(R"({"type": "Polygon", "coordinates": [[[0,0],[1,true],[1,1]]]})"),
            where + " ring 0: point 1 is not [x, y]");
  EXPECT_EQ(err(R"({"type": "MultiPolygon", "coordinates": [[[[0,0],[1,0],[1,1]]], 3]})"),
            where + ": MultiPolygon member is not an array");
  // A third coordinate (any value, even an object) is skipped; the coordinates may come first.
  auto ok = parse(R"({"coordinates": [[[0,0,{"z":[1]}],[4,0,9],[4,4,[]],[0,0]]],
                      "type": "Polygon"})");
  ASSERT_TRUE(ok) << ok.status().message();
  ASSERT_EQ((*ok)[0].rings.size(), 1u);
  EXPECT_EQ((*ok)[0].rings[0].vertices.size(), 3u);
  EXPECT_EQ((*ok)[0].rings[0].vertices[1].x, 4.0);
  EXPECT_TRUE(PointInSite((*ok)[0], {3, 1}));
  auto multi = parse(R"({"type": "MultiPolygon", "coordinates":
                        [[[[0,0],[1,0],[1,1]]], [[[5,5],[6,5],[6,6]], [[5,5],[6,5],[6,6]]]]})");
  ASSERT_TRUE(multi) << multi.status().message();
  EXPECT_EQ((*multi)[0].rings.size(), 3u);
  EXPECT_EQ((*multi)[0].bounds.max_x, 6.0);
  // The cap counts the numbers under every "coordinates" key (here 3 vertices and the 1 under
  // properties): a cap of 4 vertices passes, one of 2 is an error naming it.
  SitesOptions cap;
  cap.max_vertices = 4;
  EXPECT_TRUE(parse(R"({"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1]]]})", cap));
  cap.max_vertices = 2;
  auto over = parse(R"({"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1]]]})", cap);
  ASSERT_FALSE(over);
  EXPECT_EQ(over.status().message(),
            "s.geojson: more than 2 vertices (4 coordinate numbers) in the site polygons: too "
            "large (SitesOptions::max_vertices)");
  cap.max_vertices = 0;
  EXPECT_FALSE(parse(R"({"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1]]]})", cap));
}

}  // namespace
}  // namespace heed::io
