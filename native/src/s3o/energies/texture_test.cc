#include "s3o/energies/texture.h"

#include <memory>

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/energies/posed_residual.h"
#include "s3o/energies/test_gradients.h"

namespace s3o {
namespace {

const PinholeCamera kCamera = PinholeCamera::from_focal(300, 200, 160);

Eigen::Vector3d unproject(double u, double v, double z) {
  return Eigen::Vector3d((u - kCamera.cx) * z / kCamera.fx, (v - kCamera.cy) * z / kCamera.fy, z);
}

// A frame with a horizontal ramp of red and a vertical ramp of blue.
cv::Mat ramp_frame() {
  cv::Mat bgr(160, 200, CV_8UC3);
  for (int j = 0; j < 160; ++j)
    for (int i = 0; i < 200; ++i) bgr.at<cv::Vec3b>(j, i) = cv::Vec3b(j, 60, i);
  return bgr;
}

TEST(EnergiesTexture, TheImageIsHalvedLightnessAndChroma) {
  cv::Mat red(10, 10, CV_8UC3, cv::Scalar(0, 0, 255)), grey(10, 10, CV_8UC3, cv::Scalar(128, 128, 128));
  const cv::Mat r = texture_image(red, 0), g = texture_image(grey, 0);
  ASSERT_EQ(r.type(), CV_32FC3);
  const cv::Vec3f a = r.at<cv::Vec3f>(5, 5), b = g.at<cv::Vec3f>(5, 5);
  EXPECT_NEAR(a[0], 53.2 / 200, 0.01);  // CIELAB of pure red: L 53, a 80, b 67
  EXPECT_NEAR(a[1], 0.80, 0.02);
  EXPECT_NEAR(a[2], 0.67, 0.02);
  EXPECT_NEAR(b[1], 0.0, 1e-3);  // grey has no chroma
  EXPECT_NEAR(b[2], 0.0, 1e-3);
  EXPECT_GT(std::abs(a[1] - b[1]), 0.5);  // red against grey: about 0.5 or more
  EXPECT_THROW(texture_image(cv::Mat(10, 10, CV_8UC1, cv::Scalar(3))), InputError);
  EXPECT_THROW(texture_image(red, -1), InputError);
}

TEST(EnergiesTexture, ZeroWhereTheColourIsSeenAndDerivativesMatchNumeric) {
  TextureTerm term;
  term.image = std::make_shared<const cv::Mat>(texture_image(ramp_frame(), 2.0));
  term.projection = FocalProjection::from_camera(kCamera);
  term.weight = 3.0;
  const cv::Vec3f seen = term.image->at<cv::Vec3f>(70, 90);
  for (int c = 0; c < 3; ++c) term.colour[c] = seen[c];
  double focal = kCamera.fx;
  Eigen::Vector3d X = unproject(90.5, 70.5, 4.0);  // pixel (90, 70)'s centre
  ResidualBlock block = make_point_residual(term, {X.data()}, &focal);
  double r[3];
  ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-6);
  // Moved 10 px right the red differs, and the residual says so.
  Eigen::Vector3d Y = unproject(100.5, 70.5, 4.0);
  ResidualBlock moved = make_point_residual(term, {Y.data()}, &focal);
  ASSERT_TRUE(moved.cost->Evaluate(moved.parameters.data(), r, nullptr));
  EXPECT_GT(std::abs(r[1]) + std::abs(r[2]), 0.01);
  Eigen::Vector3d Z = unproject(95.3, 73.8, 4.2);  // between pixel centres
  ResidualBlock probe = make_point_residual(term, {Z.data()}, &focal);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*probe.cost, probe.parameters, 1e-4));
}

}  // namespace
}  // namespace s3o
