#include "s3o/articulation/skinning.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "s3o/articulation/test_skeletons.h"
#include "s3o/core/error.h"

namespace s3o {
namespace {

Skeleton chain(int n, double radius = 0.2) { return testing::chain_skeleton(n, radius); }

TEST(ArticulationSkinning, GaussianBonesFromSkeletonFollowTheBones) {
  const Skeleton s = chain(3);
  const GaussianBones g = gaussian_bones_from_skeleton(s);
  ASSERT_EQ(g.size(), 3);
  for (int b = 0; b < 3; ++b) {
    EXPECT_NEAR((g.centers.row(b) - Eigen::RowVector3d(b + 0.5, 0, 0)).norm(), 0, 1e-12);
    // The long axis (smallest precision) is along x: Q's x-x entry is 1 / 0.5^2.
    const Eigen::Matrix3d Q = g.precision(b);
    EXPECT_NEAR(Q(0, 0), 4.0, 1e-9);
    EXPECT_NEAR(Q(1, 1), 25.0, 1e-9);
    EXPECT_NEAR(Q(2, 2), 25.0, 1e-9);
    EXPECT_NEAR(Q(0, 1), 0.0, 1e-9);
    EXPECT_NEAR((g.orientations[b] * g.orientations[b].transpose() -
                 Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  }
}

TEST(ArticulationSkinning, RowsSumToOneWithAtMostFourBonesAndNearestDominates) {
  const int B = 7;
  const Skeleton s = chain(B);
  const GaussianBones g = gaussian_bones_from_skeleton(s);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> along(0.02, B - 0.02), off(-0.25, 0.25);
  const int N = 500;
  Eigen::MatrixXd V(N, 3);
  for (int n = 0; n < N; ++n) V.row(n) << along(rng), off(rng), off(rng);
  const Eigen::MatrixXd W = skinning_weights(V, g);
  ASSERT_EQ(W.rows(), N);
  ASSERT_EQ(W.cols(), B);
  const std::vector<int> dom = dominant_bones(W);
  for (int n = 0; n < N; ++n) {
    EXPECT_NEAR(W.row(n).sum(), 1.0, 1e-12);
    EXPECT_GE(W.row(n).minCoeff(), 0.0);
    EXPECT_LE((W.row(n).array() > 0).count(), 4);
    // The bone whose segment holds the vertex's x (the nearest along the chain).
    EXPECT_EQ(dom[n], static_cast<int>(std::floor(V(n, 0)))) << "x = " << V(n, 0);
  }
}

TEST(ArticulationSkinning, MaxInfluencesIsHonouredAndSparseSkinRoundTrips) {
  const Skeleton s = chain(6, 3.0);  // fat bones: every bone weighs on every vertex
  SkinningOptions o;
  o.max_influences = 2;
  const GaussianBones g = gaussian_bones_from_skeleton(s, o);
  Eigen::MatrixXd V(3, 3);
  V << 0.5, 0, 0, 3.1, 1, 0, 5.9, 0, 2;
  const Eigen::MatrixXd W = skinning_weights(V, g, o);
  const std::vector<SkinRow> rows = sparse_skin(W);
  for (int n = 0; n < 3; ++n) {
    EXPECT_EQ((W.row(n).array() > 0).count(), 2);
    ASSERT_EQ(rows[n].count, 2);
    EXPECT_GE(rows[n].weight[0], rows[n].weight[1]);
    EXPECT_NEAR(rows[n].weight[0] + rows[n].weight[1], 1.0, 1e-12);
    EXPECT_DOUBLE_EQ(W(n, rows[n].bone[0]), rows[n].weight[0]);
  }
  EXPECT_THROW(sparse_skin(Eigen::MatrixXd::Constant(1, 5, 0.2)), InputError);
  EXPECT_THROW(sparse_skin(Eigen::MatrixXd::Zero(1, 3)), InputError);
}

TEST(ArticulationSkinning, FarVerticesGiveFiniteWeights) {
  const Skeleton s = chain(4);
  const GaussianBones g = gaussian_bones_from_skeleton(s);
  Eigen::MatrixXd V(3, 3);
  V << 1e6, 0, 0, -1e7, 3e6, 2e5, 2, 1e5, 0;  // exp() of these underflows to 0
  const Eigen::MatrixXd W = skinning_weights(V, g);
  ASSERT_TRUE(W.allFinite());
  for (int n = 0; n < 3; ++n) EXPECT_NEAR(W.row(n).sum(), 1.0, 1e-12);
  EXPECT_EQ(dominant_bones(W)[0], 3);  // beyond the last tail: the last bone
  EXPECT_EQ(dominant_bones(W)[1], 0);
}

TEST(ArticulationSkinning, DegenerateInputsAreGuarded) {
  Skeleton s = chain(2, 0.0);  // no radius: falls back to min_sigma
  s.bones[1].tail = s.bones[1].head;  // a zero-length bone
  const GaussianBones g = gaussian_bones_from_skeleton(s);
  EXPECT_NO_THROW(g.Check());
  const Eigen::MatrixXd W = skinning_weights(Eigen::MatrixXd::Zero(0, 3), g);
  EXPECT_EQ(W.rows(), 0);
  Eigen::MatrixXd bad(1, 3);
  bad << std::nan(""), 0, 0;
  EXPECT_THROW(skinning_weights(bad, g), InputError);
  SkinningOptions o;
  o.max_influences = 5;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(gaussian_bones_from_skeleton(Skeleton{}), Error);
}

TEST(ArticulationSkinning, TemplatedLogDensityMatchesPrecision) {
  const GaussianBones g = gaussian_bones_from_skeleton(chain(2));
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> Q = g.precision(1);
  const Eigen::Vector3d c = g.centers.row(1).transpose();
  const double x[3] = {1.2, 0.1, -0.05};
  const Eigen::Vector3d d = Eigen::Vector3d(x[0], x[1], x[2]) - c;
  EXPECT_NEAR(gaussian_bone_log_density(x, c.data(), Q.data()), -0.5 * d.dot(Q * d), 1e-12);
}

}  // namespace
}  // namespace s3o
