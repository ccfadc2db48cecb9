#include "s3o/fine/pose_retrieval.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "s3o/render/camera.h"

namespace s3o {
namespace {

cv::Mat ellipse_mask(cv::Point centre, cv::Size axes, double angle, cv::Size size = cv::Size(320, 200)) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  cv::ellipse(m, centre, axes, angle, 0, 360, cv::Scalar(255), cv::FILLED);
  return m;
}

TEST(PoseRetrieval, ShapesIgnoreWhereTheSilhouetteIsAndHowLarge) {
  const SilhouetteShape a = silhouette_shape(ellipse_mask({100, 80}, {40, 12}, 0));
  const SilhouetteShape moved = silhouette_shape(ellipse_mask({220, 120}, {60, 18}, 0));
  const SilhouetteShape turned = silhouette_shape(ellipse_mask({100, 80}, {40, 12}, 90));
  ASSERT_EQ(a.picture.rows, kShapeSize);
  ASSERT_EQ(a.picture.cols, kShapeSize);
  EXPECT_NEAR(a.centroid.x(), 100, 0.5);
  EXPECT_NEAR(a.centroid.y(), 80, 0.5);
  EXPECT_NEAR(a.area, CV_PI * 40 * 12, 0.08 * CV_PI * 40 * 12);  // the rim's pixels count
  EXPECT_DOUBLE_EQ(shape_similarity(a, a), 1.0);
  EXPECT_GT(shape_similarity(a, moved), 0.9);
  EXPECT_LT(shape_similarity(a, turned), 0.4);
  // The picture holds the whole silhouette: as many pixels as the area at its scale.
  const double k = (kShapeSize / 2.0) / (kShapeWindow * std::sqrt(a.area));
  EXPECT_NEAR(cv::countNonZero(a.picture), a.area * k * k, 0.1 * a.area * k * k);

  const SilhouetteShape empty = silhouette_shape(cv::Mat::zeros(200, 320, CV_8UC1));
  EXPECT_TRUE(empty.picture.empty());
  EXPECT_EQ(shape_similarity(a, empty), 0.0);
  EXPECT_EQ(shape_similarity(empty, empty), 0.0);
}

TEST(PoseRetrieval, SimilarFramesAreKnownFarAndMostAlikeFirst) {
  const SilhouetteShape lying = silhouette_shape(ellipse_mask({100, 80}, {40, 12}, 0));
  const SilhouetteShape leaning = silhouette_shape(ellipse_mask({100, 80}, {40, 12}, 30));
  const SilhouetteShape standing = silhouette_shape(ellipse_mask({100, 80}, {40, 12}, 90));
  const SilhouetteShape none;
  //                                     0       1         2       3      4      5      6
  const std::vector<SilhouetteShape> shapes{leaning, standing, lying, none, lying, lying, lying};
  std::vector<uint8_t> known{1, 1, 0, 1, 1, 1, 0};
  // Frame 6: 5 and 4 are too near, 3 has no shape, 2 is not known yet.
  EXPECT_EQ(similar_frames(shapes, known, 6, 5), (std::vector<int>{0, 1}));
  EXPECT_EQ(similar_frames(shapes, known, 6, 1), (std::vector<int>{0}));
  known[2] = 1;
  EXPECT_EQ(similar_frames(shapes, known, 6, 5), (std::vector<int>{2, 0, 1}));
  // With nothing excluded, equal shapes go nearest first.
  EXPECT_EQ(similar_frames(shapes, known, 6, 5, 0), (std::vector<int>{5, 4, 2, 0, 1}));
  EXPECT_TRUE(similar_frames(shapes, known, 3, 5).empty());  // no shape of its own
  EXPECT_TRUE(similar_frames(shapes, known, 6, 0).empty());
  EXPECT_TRUE(similar_frames(shapes, known, 9, 5).empty());
}

TEST(PoseRetrieval, APoseMovesToTheOtherSilhouette) {
  const PinholeCamera camera = PinholeCamera::from_focal(300, 320, 200);
  FramePose pose(3);
  pose.translation = Eigen::Vector3d(0.1, -0.05, 3.0);
  pose.rotations.row(1) << 0.2, 0, 0.1;
  SilhouetteShape from, to;
  from.centroid = Eigen::Vector2d(100, 80);
  from.area = 400;
  to.centroid = Eigen::Vector2d(130, 60);
  to.area = 100;  // half as long: twice as far
  const FramePose moved = pose_at_silhouette(pose, camera, from, to);
  EXPECT_NEAR(moved.translation.z(), 6.0, 1e-12);
  Eigen::Vector2d before, after;
  ASSERT_TRUE(project(camera, pose.translation, &before));
  ASSERT_TRUE(project(camera, moved.translation, &after));
  EXPECT_NEAR(after.x() - before.x(), 30, 1e-9);
  EXPECT_NEAR(after.y() - before.y(), -20, 1e-9);
  EXPECT_EQ(moved.rotations, pose.rotations);

  FramePose behind = pose;
  behind.translation.z() = -1;
  EXPECT_EQ(pose_at_silhouette(behind, camera, from, to).translation, behind.translation);
  SilhouetteShape nothing;
  EXPECT_EQ(pose_at_silhouette(pose, camera, from, nothing).translation, pose.translation);
}

}  // namespace
}  // namespace s3o
