// heed's evaluator of dlib's shape predictor against dlib's own, on real faces
// (../shared/data/aflw2000_dev; required: fails when absent).
#include "heed/headpose/landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/opencv/cv_image.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

namespace heed::headpose {
namespace {

const std::string kData = std::string(HEED_SOURCE_DIR) + "/../shared/data/aflw2000_dev";

TEST(LandmarkModel, SameLandmarksAsDlibsShapePredictor) {
  ASSERT_TRUE(std::filesystem::is_directory(kData)) << kData << " is missing";
  auto ours = LandmarkModel::Load(DefaultShapePredictorPath());
  ASSERT_TRUE(ours.ok()) << ours.status().message();
  EXPECT_EQ((*ours)->cascade_levels(), 15);
  dlib::shape_predictor dlibs;
  dlib::deserialize(DefaultShapePredictorPath()) >> dlibs;
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(kData + "/crops")) files.push_back(e);
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 40u);
  int compared = 0, moved = 0;
  for (size_t i = 0; i < files.size(); i += files.size() / 40) {
    const cv::Mat gray = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << files[i];
    // Boxes inside, across and partly outside the image (features off the image read 0).
    const FaceBox boxes[] = {{60, 60, 120, 120, 1.0, {}},
                             {52.3, 70.8, 88.0, 88.0, 1.0, {}},
                             {20.0, 100.0, 90.0, 90.0, 1.0, {}}};
    for (const FaceBox& b : boxes) {
      const Landmarks got = (*ours)->Fit(gray, b);
      dlib::cv_image<unsigned char> img(gray);
      const dlib::rectangle r(std::lround(b.left()), std::lround(b.top()),
                              std::lround(b.left() + b.w - 1), std::lround(b.top() + b.h - 1));
      const dlib::full_object_detection want = dlibs(img, r);
      for (int k = 0; k < kNumLandmarks; ++k) {
        ASSERT_EQ(got[k].x, want.part(k).x()) << files[i] << " point " << k;
        ASSERT_EQ(got[k].y, want.part(k).y()) << files[i] << " point " << k;
      }
      // A coarse fit (the first 5 of 15 levels) is a different, cheaper fit.
      const Landmarks coarse = (*ours)->Fit(gray, b, 5);
      for (int k = 0; k < kNumLandmarks; ++k) {
        moved += coarse[k].x != got[k].x || coarse[k].y != got[k].y;
      }
      ++compared;
    }
  }
  EXPECT_GE(compared, 120);
  EXPECT_GT(moved, compared * 10);  // most of the 68 points move between 5 and 15 levels
}

TEST(LandmarkModel, RejectsAFileThatIsNotAShapePredictor) {
  const std::string path = std::string(HEED_SOURCE_DIR) + "/CMakeLists.txt";
  auto m = LandmarkModel::Load(path);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("CMakeLists.txt"), std::string::npos);
  EXPECT_FALSE(LandmarkModel::Load("/nonexistent/sp.dat").ok());
}

}  // namespace
}  // namespace heed::headpose
