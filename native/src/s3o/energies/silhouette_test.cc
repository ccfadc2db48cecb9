// Both directions of the silhouette energy.
#include <cmath>
#include <memory>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/energies/posed_residual.h"
#include "s3o/energies/silhouette_coverage.h"
#include "s3o/energies/silhouette_outside.h"
#include "s3o/energies/test_gradients.h"

namespace s3o {
namespace {

const PinholeCamera kCamera = PinholeCamera::from_focal(300, 200, 160);

cv::Mat disc(double radius, double cu = 100, double cv = 80) {
  cv::Mat m = cv::Mat::zeros(160, 200, CV_8UC1);
  for (int j = 0; j < m.rows; ++j)
    for (int i = 0; i < m.cols; ++i)
      if (std::hypot(i + 0.5 - cu, j + 0.5 - cv) <= radius) m.at<uint8_t>(j, i) = 255;
  return m;
}

// The camera-space point at depth z that projects to (u, v).
Eigen::Vector3d unproject(double u, double v, double z) {
  return Eigen::Vector3d((u - kCamera.cx) * z / kCamera.fx, (v - kCamera.cy) * z / kCamera.fy, z);
}

TEST(EnergiesSilhouetteOutside, ZeroInsidePositiveOutsideAndDerivativesMatch) {
  SilhouetteOutsideTerm term;
  term.field = std::make_shared<DistanceField>(disc(30));
  term.projection = FocalProjection::from_camera(kCamera);
  term.weight = 2.0;
  double focal = kCamera.fx;
  Eigen::Vector3d inside = unproject(105.3, 83.7, 4.0);
  Eigen::Vector3d outside = unproject(100 + 45.3, 80 - 10.2, 4.0);
  ResidualBlock a = make_point_residual(term, {inside.data()}, &focal);
  ResidualBlock b = make_point_residual(term, {outside.data()}, &focal);
  double r = -1;
  ASSERT_TRUE(a.cost->Evaluate(a.parameters.data(), &r, nullptr));
  EXPECT_EQ(r, 0.0);
  ASSERT_TRUE(b.cost->Evaluate(b.parameters.data(), &r, nullptr));
  EXPECT_NEAR(r, 2.0 * (std::hypot(45.3, 10.2) - 30), 2.0);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*b.cost, b.parameters));
  EXPECT_TRUE(testing::jacobians_match_central_differences(*a.cost, a.parameters));
  // A gradient step moves the point towards the disc.
  double* J[2];
  double jf, jx[3];
  J[0] = &jf;
  J[1] = jx;
  b.cost->Evaluate(b.parameters.data(), &r, J);
  EXPECT_GT(jx[0], 0);  // outside to the right: moving right increases the residual
  // Behind the camera: the evaluation fails (Ceres rejects such a step), no NaN.
  Eigen::Vector3d behind(0, 0, -1);
  ResidualBlock c = make_point_residual(term, {behind.data()}, &focal);
  EXPECT_FALSE(c.cost->Evaluate(c.parameters.data(), &r, nullptr));
}

// Two discs (two legs) and a face whose vertices sit inside them but whose centroid lies
// on the background between them: the face term pulls it, the vertex term cannot.
TEST(EnergiesSilhouetteOutside, FaceAcrossAGapIsSelectedAndPulledIn) {
  const cv::Mat legs = disc(15, 50, 80) | disc(15, 150, 80);
  auto field = std::make_shared<DistanceField>(legs);
  Eigen::MatrixXd uv(4, 2);
  uv << 50, 75, 150, 75, 52, 90, 52, 85;  // every vertex inside a leg
  Eigen::MatrixXi F(2, 3);
  F << 0, 1, 2,   // spans the gap: centroid at u ~ 84, outside
      0, 2, 3;    // all in the left leg
  std::vector<uint8_t> in_front(4, 1);
  EXPECT_EQ(silhouette_outside_faces(F, uv, in_front, *field), (std::vector<int>{0}));
  in_front[1] = 0;  // a vertex behind the camera: no residual
  EXPECT_TRUE(silhouette_outside_faces(F, uv, in_front, *field).empty());
  in_front[1] = 1;
  SilhouetteOutsideFaceOptions o;
  o.margin = 40;  // the centroid is ~19 px outside
  EXPECT_TRUE(silhouette_outside_faces(F, uv, in_front, *field, o).empty());
  o.margin = -1;
  EXPECT_THROW(silhouette_outside_faces(F, uv, in_front, *field, o), InputError);

  SilhouetteOutsideFaceTerm term;
  term.field = field;
  term.projection = FocalProjection::from_camera(kCamera);
  term.weight = 2.0;
  double focal = kCamera.fx;
  Eigen::Vector3d X0 = unproject(50, 75, 4.0), X1 = unproject(150, 75, 4.0), X2 = unproject(52, 90, 4.0);
  ResidualBlock b = make_point_residual(term, {X0.data(), X1.data(), X2.data()}, &focal);
  double r = -1;
  ASSERT_TRUE(b.cost->Evaluate(b.parameters.data(), &r, nullptr));
  EXPECT_GT(r, 2.0 * 10);  // the centroid (84, 80) is ~19 px from the left leg
  EXPECT_TRUE(testing::jacobians_match_central_differences(*b.cost, b.parameters));
  // All three inside one leg: nothing.
  Eigen::Vector3d Y1 = unproject(45, 80, 4.0);
  ResidualBlock a = make_point_residual(term, {X0.data(), Y1.data(), X2.data()}, &focal);
  ASSERT_TRUE(a.cost->Evaluate(a.parameters.data(), &r, nullptr));
  EXPECT_EQ(r, 0.0);
}

TEST(EnergiesSilhouetteOutside, SelectionSubsamplesAndSkipsVerticesBehind) {
  const std::vector<int> outline = {0, 2, 4, 6, 8, 10};
  std::vector<uint8_t> in_front(11, 1);
  in_front[4] = 0;
  SilhouetteOutsideOptions o;
  EXPECT_EQ(silhouette_outside_vertices(outline, in_front, o), (std::vector<int>{0, 2, 6, 8, 10}));
  o.stride = 2;
  o.offset = 1;
  EXPECT_EQ(silhouette_outside_vertices(outline, in_front, o), (std::vector<int>{2, 6, 10}));
  o.stride = 0;
  EXPECT_THROW(silhouette_outside_vertices(outline, in_front, o), InputError);
}

TEST(EnergiesSilhouetteCoverage, UncoveredBoundaryPullsTheNearestOutlineVertex) {
  const cv::Mat mask = disc(40);
  const cv::Mat silhouette = disc(30);
  // Outline "vertices": a ring of 72 points on the rendered disc's edge.
  const int K = 72;
  Eigen::MatrixXd uv(K, 2);
  std::vector<int> outline;
  for (int k = 0; k < K; ++k) {
    const double a = 2 * M_PI * k / K;
    uv.row(k) << 100 + 30 * std::cos(a), 80 + 30 * std::sin(a);
    outline.push_back(k);
  }
  CoverageOptions o;
  o.stride = 1;
  const std::vector<CoverageMatch> all = coverage_correspondences(DistanceField(mask), mask, silhouette, uv, outline, o);
  ASSERT_GT(all.size(), 150u);
  for (const CoverageMatch& m : all) {
    const Eigen::Vector2d d = m.target - Eigen::Vector2d(100, 80);
    EXPECT_NEAR(d.norm(), 40, 1.5);
    // The vertex pulled is the one at the target's angle.
    const double a = std::atan2(d.y(), d.x());
    const double av = std::atan2(uv(m.vertex, 1) - 80, uv(m.vertex, 0) - 100);
    EXPECT_LT(std::abs(std::remainder(a - av, 2 * M_PI)), 2 * M_PI / K);
  }
  o.stride = 4;
  const auto quarter = coverage_correspondences(DistanceField(mask), mask, silhouette, uv, outline, o);
  EXPECT_NEAR(static_cast<double>(quarter.size()), all.size() / 4.0, 2.0);
  o.max_distance = 5;  // the targets are 10 px away
  EXPECT_TRUE(coverage_correspondences(DistanceField(mask), mask, silhouette, uv, outline, o).empty());
  // Fully covered: nothing to pull.
  EXPECT_TRUE(coverage_correspondences(DistanceField(mask), mask, disc(45), uv, outline, {}).empty());
}

TEST(EnergiesSilhouetteCoverage, FrameBorderPixelsPullNothing) {
  cv::Mat mask = cv::Mat::zeros(160, 200, CV_8UC1);
  mask(cv::Rect(0, 40, 60, 80)).setTo(255);  // cut by the left border
  const cv::Mat silhouette = cv::Mat::zeros(160, 200, CV_8UC1);
  Eigen::MatrixXd uv(1, 2);
  uv << 30, 80;
  const auto matches = coverage_correspondences(DistanceField(mask), mask, silhouette, uv, {0});
  ASSERT_FALSE(matches.empty());
  for (const auto& m : matches) EXPECT_GT(m.target.x(), 1.0);
  CoverageOptions o;
  o.skip_image_border = false;
  EXPECT_GT(coverage_correspondences(DistanceField(mask), mask, silhouette, uv, {0}, o).size(), matches.size());
}

TEST(EnergiesSilhouetteCoverage, ResidualIsThePixelOffsetAndDerivativesMatch) {
  SilhouetteCoverageTerm term;
  term.target = Eigen::Vector2d(140.5, 60.5);
  term.projection = FocalProjection::from_camera(kCamera);
  double focal = kCamera.fx;
  Eigen::Vector3d X = unproject(140.5, 60.5, 3.0);
  ResidualBlock block = make_point_residual(term, {X.data()}, &focal);
  double r[2];
  ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  EXPECT_NEAR(r[0], 0, 1e-9);
  EXPECT_NEAR(r[1], 0, 1e-9);
  X = unproject(120.25, 70.75, 3.0);
  ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  EXPECT_NEAR(r[0], 120.25 - 140.5, 1e-9);
  EXPECT_NEAR(r[1], 70.75 - 60.5, 1e-9);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
}

}  // namespace
}  // namespace s3o
