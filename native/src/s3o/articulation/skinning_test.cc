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

TEST(ArticulationSkinning, CarriedGaussianBonesFollowTheirVertices) {
  // A body along x and a thin leg hanging from its middle.
  Skeleton s;
  Bone body, leg;
  body.name = "body";
  body.head = Eigen::Vector3d(0, 0, 0);
  body.tail = Eigen::Vector3d(2, 0, 0);
  body.radius = 0.3;
  leg.name = "leg";
  leg.parent = 0;
  leg.head = Eigen::Vector3d(1, 0, 0);
  leg.tail = Eigen::Vector3d(1, -1, 0);
  leg.radius = 0.1;
  s.bones = {body, leg};
  const GaussianBones g = gaussian_bones_from_skeleton(s);
  std::vector<Eigen::RowVector3d> points;
  for (int i = 0; i <= 20; ++i) points.emplace_back(0.1 * i, 0.3, 0);                  // the back
  for (int i = 2; i <= 9; ++i)
    for (double x : {0.9, 1.1}) points.emplace_back(x, -0.1 * i, 0);                   // the leg
  const int N = static_cast<int>(points.size());
  Eigen::MatrixXd V(N, 3);
  for (int n = 0; n < N; ++n) V.row(n) = points[n];
  const Eigen::MatrixXd W = skinning_weights(V, g);
  const std::vector<int> before = dominant_bones(W);

  // Unmoved: nothing changes. Moved as a whole: the bones move with the vertices and the
  // weights stay.
  const GaussianBones same = carry_gaussian_bones(g, V, V, W);
  EXPECT_NEAR((same.centers - g.centers).norm(), 0, 1e-15);
  const Eigen::RowVector3d shift(0.3, -0.2, 0.5);
  const Eigen::MatrixXd moved = V.rowwise() + shift;
  const GaussianBones along = carry_gaussian_bones(g, V, moved, W);
  for (int b = 0; b < 2; ++b) EXPECT_NEAR((along.centers.row(b) - g.centers.row(b) - shift).norm(), 0, 1e-12);
  EXPECT_NEAR((skinning_weights(moved, along) - W).cwiseAbs().maxCoeff(), 0, 1e-9);

  // The leg's vertices moved 0.5 along x (a shape fit that put the leg beside its bone):
  // the bone's own Gaussian gives them to the body, the carried one keeps them on the leg.
  Eigen::MatrixXd fitted = V;
  int leg_vertices = 0;
  for (int n = 0; n < N; ++n)
    if (before[n] == 1) fitted(n, 0) += 0.5, ++leg_vertices;
  ASSERT_GE(leg_vertices, 10);
  const std::vector<int> stale = dominant_bones(skinning_weights(fitted, g));
  const std::vector<int> carried = dominant_bones(skinning_weights(fitted, carry_gaussian_bones(g, V, fitted, W)));
  int lost = 0;
  for (int n = 0; n < N; ++n) {
    lost += before[n] == 1 && stale[n] == 0;
    EXPECT_EQ(carried[n], before[n]) << "vertex " << n;
  }
  EXPECT_EQ(lost, leg_vertices);
  EXPECT_THROW(carry_gaussian_bones(g, V, V.topRows(3), W), InputError);
  EXPECT_THROW(carry_gaussian_bones(g, V, V, W.leftCols(1)), InputError);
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
