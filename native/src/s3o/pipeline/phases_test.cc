#include "s3o/pipeline/phases.h"

#include <gtest/gtest.h>

#include "s3o/pipeline/pictures.h"
#include "s3o/pipeline/test_models.h"
#include "s3o/render/silhouette.h"

namespace s3o {

TEST(Phases, AlignRootToMaskFindsDepthAndPosition) {
  ArticulatedModel m = testing::chain_model(1);
  FramePose truth = m.poses[0];
  truth.translation += Eigen::Vector3d(0.3, -0.2, 1.5);  // farther, right, up
  ArticulatedModel target = m;
  target.poses = {truth};
  const cv::Mat mask = render_silhouette(posed_vertices(target, 0), m.faces, m.camera);
  ASSERT_GT(cv::countNonZero(mask), 100);
  const double before = silhouette_iou(m, 0, mask);
  m.poses[0] = align_root_to_mask(m, m.poses[0], mask);
  const double after = silhouette_iou(m, 0, mask);
  EXPECT_LT(before, 0.5);
  EXPECT_GT(after, 0.9);
  EXPECT_NEAR(m.poses[0].translation.z(), truth.translation.z(), 0.1 * truth.translation.z());
}

TEST(Phases, AlignRootKeepsThePoseForAnEmptyMask) {
  const ArticulatedModel m = testing::chain_model(1);
  const cv::Mat empty = cv::Mat::zeros(m.camera.height, m.camera.width, CV_8UC1);
  EXPECT_EQ(align_root_to_mask(m, m.poses[0], empty).translation, m.poses[0].translation);
}

}  // namespace s3o
