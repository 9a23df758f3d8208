#include "heed/io/model_json.h"

#include <gtest/gtest.h>

namespace heed::io {
namespace {

attention::CascadeModel SomeModel() {
  attention::CascadeModel m;
  auto set = [](attention::BinaryClassifier& c, std::vector<double> a, std::vector<double> b,
                const char* pos, const char* neg) {
    c.centroids = {std::move(a), std::move(b)};
    c.positive = 1;
    c.labels = {neg, pos};
    c.sizes = {3, 4};
    c.features = {"f0"};
  };
  set(m.vehicle, {0.1, 0.05}, {0.4, 0.1}, "regular", "low");
  set(m.pedestrian, {0.05, 0.02}, {0.3, 0.1}, "regular", "low");
  set(m.attention, {-0.5, -0.2}, {0.6, 0.3}, "regular", "low");
  set(m.scenario, {0.7}, {0.99}, "I", "II");
  return m;
}

TEST(ModelJsonTest, RoundTrip) {
  const auto m = SomeModel();
  const std::string text = ModelToJson(m, attention::AnalysisOptions{}, 7);
  auto back = ModelFromJson(text, "model.json");
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->vehicle.centroids[1], m.vehicle.centroids[1]);
  EXPECT_EQ(back->scenario.centroids[0], m.scenario.centroids[0]);
  EXPECT_EQ(back->attention.labels[1], "regular");
  EXPECT_EQ(back->pedestrian.positive, 1);
  EXPECT_EQ(back->vehicle.sizes[1], 4u);
}

TEST(ModelJsonTest, Badarg) {
  auto err = [](const std::string& t) {
    auto m = ModelFromJson(t, "model.json");
    return m ? std::string() : m.status().message();
  };
  EXPECT_EQ(err("{"), "model.json: malformed JSON at byte 2");
  EXPECT_EQ(err("{\"format\": \"x\"}"),
            "model.json: not a heed model (key 'format' is not 'heed-attention-model')");
  std::string text = ModelToJson(SomeModel(), attention::AnalysisOptions{}, 7);
  const auto pos = text.find("0.99");
  ASSERT_NE(pos, std::string::npos);
  std::string broken = text;
  broken.replace(pos, 4, "0.99, 1.0");
  EXPECT_EQ(err(broken),
            "model.json: key 'classifiers.scenario': centroid 1 has 2 values, expected 1");
}

}  // namespace
}  // namespace heed::io
