#include "pipeline/features/appearance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/support/input_error.h"

using namespace cuetrack;
using cuetrack::testing::message_of;

namespace {
double dot(const std::vector<float>& a, const std::vector<float>& b) {
  return std::inner_product(a.begin(), a.end(), b.begin(), 0.0);
}

// Two "people": red shirt over blue trousers, and green over green.
cv::Mat scene() {
  cv::Mat img(200, 300, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::rectangle(img, cv::Rect(10, 10, 40, 50), cv::Scalar(0, 0, 255), cv::FILLED);
  cv::rectangle(img, cv::Rect(10, 60, 40, 50), cv::Scalar(255, 0, 0), cv::FILLED);
  cv::rectangle(img, cv::Rect(110, 10, 40, 100), cv::Scalar(0, 200, 0), cv::FILLED);
  cv::rectangle(img, cv::Rect(210, 10, 40, 50), cv::Scalar(0, 0, 250), cv::FILLED);  // the red one again
  cv::rectangle(img, cv::Rect(210, 60, 40, 50), cv::Scalar(250, 0, 0), cv::FILLED);
  return img;
}
}  // namespace

TEST(ColorHistogram, NormalisedAndDiscriminative) {
  ColorHistogramExtractor ex{FeaturesConfig{}};
  std::vector<Detection> d(3);
  d[0].box = {10, 10, 40, 100};
  d[1].box = {110, 10, 40, 100};
  d[2].box = {210, 10, 40, 100};
  ex.extract(scene(), d);
  for (const auto& x : d) {
    ASSERT_EQ(x.feature.size(), ex.dimension());
    EXPECT_NEAR(dot(x.feature, x.feature), 1.0, 1e-5);
  }
  EXPECT_GT(dot(d[0].feature, d[2].feature), 0.95);  // same clothes
  EXPECT_LT(dot(d[0].feature, d[1].feature), 0.2);   // different clothes
}

TEST(ColorHistogram, UpperAndLowerHalvesAreSeparate) {
  // Red-over-blue and blue-over-red share colours but not their layout.
  cv::Mat img(100, 100, CV_8UC3);
  img(cv::Rect(0, 0, 50, 50)).setTo(cv::Scalar(0, 0, 255));
  img(cv::Rect(0, 50, 50, 50)).setTo(cv::Scalar(255, 0, 0));
  img(cv::Rect(50, 0, 50, 50)).setTo(cv::Scalar(255, 0, 0));
  img(cv::Rect(50, 50, 50, 50)).setTo(cv::Scalar(0, 0, 255));
  ColorHistogramExtractor ex{FeaturesConfig{}};
  std::vector<float> a, b;
  ex.compute(img, {0, 0, 50, 100}, a);
  ex.compute(img, {50, 0, 50, 100}, b);
  EXPECT_LT(dot(a, b), 0.1);
}

TEST(ColorHistogram, OffImageBoxGivesZeroFeature) {
  ColorHistogramExtractor ex{FeaturesConfig{}};
  std::vector<float> f;
  ex.compute(scene(), {-100, -100, 20, 20}, f);
  ASSERT_EQ(f.size(), ex.dimension());
  EXPECT_EQ(dot(f, f), 0.0);
  ex.compute(scene(), {290, 190, 50, 50}, f);  // partly outside: clipped, still valid
  EXPECT_NEAR(dot(f, f), 1.0, 1e-5);
}

TEST(ColorHistogram, ParallelEqualsSerial) {
  cv::Mat img(480, 640, CV_8UC3);
  cv::randu(img, 0, 255);
  std::vector<Detection> d(57);
  for (std::size_t i = 0; i < d.size(); ++i) d[i].box = {double(i * 10 % 600), double(i * 7 % 400), 30, 70};
  ColorHistogramExtractor ex{FeaturesConfig{}};
  ex.extract(img, d);
  for (const auto& x : d) {
    std::vector<float> f;
    ex.compute(img, x.box, f);
    EXPECT_EQ(f, x.feature);
  }
}

TEST(ColorHistogram, NoPixelsLeavesFeaturesEmpty) {
  ColorHistogramExtractor ex{FeaturesConfig{}};
  std::vector<Detection> d(2);
  ex.extract(cv::Mat(), d);
  EXPECT_TRUE(d[0].feature.empty());
}

TEST(ColorHistogram, BadConfigNamesKey) {
  FeaturesConfig c;
  c.histogram.hue_bins = 0;
  const std::string m = message_of([&] { make_appearance_extractor(c); });
  EXPECT_NE(m.find("features.histogram.hue_bins: must be in [1, 64], got 0"), std::string::npos) << m;
  // The extractor itself checks its section whatever the kind says.
  c.kind = "cnn";
  EXPECT_NE(message_of([&] { ColorHistogramExtractor x(c); }).find("features.histogram.hue_bins"), std::string::npos);
  c = FeaturesConfig{};
  c.kind = "vgg";
  EXPECT_THROW(make_appearance_extractor(c), InputError);
  c.kind = "none";
  EXPECT_EQ(make_appearance_extractor(c), nullptr);
}
