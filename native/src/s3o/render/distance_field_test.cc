#include "s3o/render/distance_field.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/core/error.h"
#include "s3o/render/image_sampling.h"

namespace s3o {
namespace {

// A disc of radius 30 px centred at (100, 80) in a 200 x 160 image (pixel centres inside).
cv::Mat disc_mask() {
  cv::Mat m = cv::Mat::zeros(160, 200, CV_8UC1);
  for (int j = 0; j < m.rows; ++j)
    for (int i = 0; i < m.cols; ++i)
      if (std::hypot(i + 0.5 - 100, j + 0.5 - 80) <= 30) m.at<uint8_t>(j, i) = 255;
  return m;
}

TEST(RenderImageSampling, BilinearReproducesARampAndItsSlope) {
  cv::Mat ramp(20, 30, CV_32FC2);
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 30; ++i)  // value at the centre (i + 0.5, j + 0.5)
      ramp.at<cv::Vec2f>(j, i) = cv::Vec2f(2 * (i + 0.5f) + 3 * (j + 0.5f), -(i + 0.5f));
  using J = ceres::Jet<double, 2>;
  J out[2];
  sample_bilinear<2>(ramp, J(7.3, 0), J(11.8, 1), out);
  EXPECT_NEAR(out[0].a, 2 * 7.3 + 3 * 11.8, 1e-4);
  EXPECT_NEAR(out[0].v[0], 2, 1e-6);
  EXPECT_NEAR(out[0].v[1], 3, 1e-6);
  EXPECT_NEAR(out[1].a, -7.3, 1e-4);
  // Beyond the outer centres: the border value, no slope.
  double far[2];
  sample_bilinear<2>(ramp, -50.0, 5.0, far);
  EXPECT_NEAR(far[1], -0.5, 1e-6);
}

TEST(RenderDistanceField, SignedDistanceToTheEdge) {
  const DistanceField field(disc_mask());
  EXPECT_EQ(field.width(), 200);
  // Outside: about the distance to the circle; inside: negative.
  EXPECT_NEAR(field.value(100 + 50.3, 80.2), 20.3, 1.0);
  EXPECT_NEAR(field.value(100, 80 - 40.5), 10.5, 1.0);
  EXPECT_NEAR(field.value(110.2, 80.3), -(30 - 10.2), 1.0);
  EXPECT_NEAR(field.value(100 + 30, 80), 0, 0.75);  // on the edge
  // Beyond the image, outside the mask: the distance keeps growing.
  EXPECT_GT(field.value(-20, 80), field.value(0.5, 80) + 19);
}

TEST(RenderDistanceField, GradientPointsAwayFromTheMask) {
  const DistanceField field(disc_mask());
  for (double angle = 0.1; angle < 2 * M_PI; angle += 0.37)
    for (double radius : {12.3, 27.1, 36.6, 55.2}) {
      const Eigen::Vector2d dir(std::cos(angle), std::sin(angle));
      const Eigen::Vector2d p = Eigen::Vector2d(100, 80) + radius * dir;
      const Eigen::Vector2d g = field.gradient(p.x(), p.y());
      EXPECT_GT(g.normalized().dot(dir), 0.9) << "angle " << angle << " radius " << radius;
      EXPECT_NEAR(g.norm(), 1.0, 0.35);
      // And it is the derivative of the value (away from the cell lines).
      const double h = 1e-5;
      const double du = (field.value(p.x() + h, p.y()) - field.value(p.x() - h, p.y())) / (2 * h);
      const double dv = (field.value(p.x(), p.y() + h) - field.value(p.x(), p.y() - h)) / (2 * h);
      EXPECT_NEAR(g.x(), du, 1e-4);
      EXPECT_NEAR(g.y(), dv, 1e-4);
    }
  // Beyond the image the gradient still points out (away from the mask).
  EXPECT_LT(field.gradient(-10.2, 80.3).x(), -0.5);
}

TEST(RenderDistanceField, MaskAtTheBorderAndDegenerateMasks) {
  cv::Mat m = cv::Mat::zeros(50, 60, CV_8UC1);
  m(cv::Rect(0, 10, 20, 20)).setTo(255);  // touches the left border
  const DistanceField field(m);
  // Left of the frame, next to the mask: the subject may continue there; no pull.
  EXPECT_LE(field.value(-5, 20), 0.0);
  // Full mask: all inside, finite.
  const DistanceField full(cv::Mat(10, 10, CV_8UC1, cv::Scalar(255)));
  EXPECT_LT(full.value(5, 5), 0.0);
  EXPECT_TRUE(cv::checkRange(full.values()));
  EXPECT_THROW(DistanceField(cv::Mat::zeros(10, 10, CV_8UC1)), InputError);
  EXPECT_THROW(DistanceField(cv::Mat()), InputError);
}

}  // namespace
}  // namespace s3o
