#include "s3o/articulation/bone_motion.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"

namespace s3o {
namespace {

TEST(ArticulationBoneMotion, BoneFlowIsTheWeightedSumOfVisibleSurfaceFlow) {
  Eigen::MatrixXd W(4, 2);
  W << 1, 0, 0.5, 0.5, 0, 1, 0, 1;
  Eigen::MatrixXd F(4, 2);
  F << 1, 0, 2, 2, 0, -1, 100, 100;
  const std::vector<uint8_t> visible = {1, 1, 1, 0};  // the last vertex is hidden
  const Eigen::MatrixXd B = bone_flow(W, F, visible);
  ASSERT_EQ(B.rows(), 2);
  EXPECT_DOUBLE_EQ(B(0, 0), 1 + 1);
  EXPECT_DOUBLE_EQ(B(0, 1), 0 + 1);
  EXPECT_DOUBLE_EQ(B(1, 0), 1 + 0);
  EXPECT_DOUBLE_EQ(B(1, 1), 1 - 1);
  EXPECT_THROW(bone_flow(W, F, {1, 1}), InputError);
}

}  // namespace
}  // namespace s3o
