// Laplacian, symmetry and motion smoothness: the shape and motion regularisers.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "s3o/articulation/kinematics.h"
#include "s3o/core/error.h"
#include "s3o/energies/laplacian.h"
#include "s3o/energies/mesh_graph.h"
#include "s3o/energies/motion_smoothness.h"
#include "s3o/energies/symmetry.h"
#include "s3o/energies/test_gradients.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

TEST(EnergiesMeshGraph, EdgesAndNeighboursOfACube) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::cube(1, Eigen::Vector3d::Zero(), &V, &F);
  const Eigen::MatrixXi E = mesh_edges(F);
  EXPECT_EQ(E.rows(), 18);  // 12 sides + 6 face diagonals
  const auto N = vertex_neighbors(F, 8);
  int degree = 0;
  for (const auto& n : N) degree += static_cast<int>(n.size());
  EXPECT_EQ(degree, 36);
  EXPECT_THROW(vertex_neighbors(F, 5), InputError);
}

TEST(EnergiesLaplacian, ZeroOnAFlatGridAndAnalyticJacobianMatchesNumeric) {
  // Vertex 0 at the centroid of its four neighbours.
  RowMatrixX3d X(5, 3);
  X << 0.2, 0.3, 0.1, 1.2, 0.3, 0.1, -0.8, 0.3, 0.1, 0.2, 1.3, 0.1, 0.2, -0.7, 0.1;
  ResidualBlock block = make_laplacian_residual(0, {1, 2, 3, 4}, X.data(), 2.0);
  double r[3];
  ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  for (double v : r) EXPECT_NEAR(v, 0, 1e-12);
  X(0, 2) = 0.6;  // lift the centre: pulled back down
  ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
  EXPECT_NEAR(r[2], 2.0 * 0.5, 1e-12);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
  EXPECT_THROW(make_laplacian_residual(0, {}, X.data(), 1.0), InputError);
  EXPECT_THROW(make_laplacian_residual(0, {0, 1}, X.data(), 1.0), InputError);

  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(6, 8, 1, Eigen::Vector3d::Zero(), &V, &F);
  RowMatrixX3d S = V;
  LaplacianOptions o;
  o.stride = 3;
  EXPECT_EQ(laplacian_residuals(vertex_neighbors(F, V.rows()), S.data(), o).size(),
            static_cast<size_t>((V.rows() + 2) / 3));
}

TEST(EnergiesSymmetry, MirroredPairsOfASymmetricMeshCostNothing) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(8, 12, 1, Eigen::Vector3d(0.3, -0.2, 0), &V, &F);  // symmetric about z = 0
  const std::vector<SymmetryMatch> matches = symmetry_correspondences(V);
  ASSERT_FALSE(matches.empty());
  RowMatrixX3d X = V;
  int on_plane = 0;
  for (const SymmetryMatch& m : matches) {
    EXPECT_NEAR(V(m.mirror, 2), -V(m.vertex, 2), 1e-9);
    on_plane += m.vertex == m.mirror;
    ResidualBlock block = make_symmetry_residual(m, X.data(), 1.0);
    double r[3] = {1, 1, 1};
    ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
    for (int k = 0; k < block.cost->num_residuals(); ++k) EXPECT_NEAR(r[k], 0, 1e-9);
  }
  EXPECT_EQ(on_plane, 12);  // the equator (its own mirror)
  // The pairs are listed once: about half the off-plane vertices plus the equator.
  EXPECT_EQ(matches.size(), static_cast<size_t>((V.rows() - 12) / 2 + 12));

  // Break the symmetry: the residual shows it, derivatives match.
  X(matches[0].vertex, 0) += 0.1;
  ResidualBlock block = make_symmetry_residual(matches[0], X.data(), 2.0);
  double r[3];
  block.cost->Evaluate(block.parameters.data(), r, nullptr);
  EXPECT_GT(std::abs(r[0]) + std::abs(r[1]) + std::abs(r[2]), 0.1);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
  // A vertex on its own: the plane residual 2 z.
  RowMatrixX3d P(1, 3);
  P << 0.1, 0.2, 0.05;
  ResidualBlock plane = make_symmetry_residual({0, 0}, P.data(), 1.0);
  plane.cost->Evaluate(plane.parameters.data(), r, nullptr);
  EXPECT_NEAR(r[0], 0.1, 1e-12);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*plane.cost, plane.parameters));
  // Far partners are dropped.
  Eigen::MatrixXd lopsided(2, 3);
  lopsided << 0, 0, 1, 5, 0, 0.5;
  SymmetryOptions o;
  o.max_distance = 0.01;
  for (const auto& m : symmetry_correspondences(lopsided, o)) EXPECT_EQ(m.vertex, -1);
  EXPECT_TRUE(symmetry_correspondences(lopsided, o).empty());
}

TEST(EnergiesMotionSmoothness, ConstantMotionIsFreeAndDerivativesMatch) {
  double a[3] = {0.3, -0.2, 0.5}, b[3] = {0.3, -0.2, 0.5}, c[3] = {0.3, -0.2, 0.5};
  for (MotionBlock kind : {MotionBlock::kTranslation, MotionBlock::kRotation}) {
    ResidualBlock v = make_motion_smoothness_residual(kind, a, b, nullptr, 1.0);
    ResidualBlock acc = make_motion_smoothness_residual(kind, a, b, c, 1.0);
    double r[3];
    ASSERT_TRUE(v.cost->Evaluate(v.parameters.data(), r, nullptr));
    for (double x : r) EXPECT_NEAR(x, 0, 1e-12);
    ASSERT_TRUE(acc.cost->Evaluate(acc.parameters.data(), r, nullptr));
    for (double x : r) EXPECT_NEAR(x, 0, 1e-12);
    // At equal blocks (identity relative rotation) and away from them.
    EXPECT_TRUE(testing::jacobians_match_central_differences(*v.cost, v.parameters));
    b[0] += 0.2;
    c[2] -= 0.3;
    EXPECT_TRUE(testing::jacobians_match_central_differences(*v.cost, v.parameters));
    EXPECT_TRUE(testing::jacobians_match_central_differences(*acc.cost, acc.parameters));
    b[0] -= 0.2;
    c[2] += 0.3;
  }
  // Uniform motion (constant velocity) has no acceleration, also for rotations about one axis.
  double r0[3] = {0, 0, 0.1}, r1[3] = {0, 0, 0.3}, r2[3] = {0, 0, 0.5};
  ResidualBlock acc = make_motion_smoothness_residual(MotionBlock::kRotation, r0, r1, r2, 1.0);
  double r[3];
  acc.cost->Evaluate(acc.parameters.data(), r, nullptr);
  for (double x : r) EXPECT_NEAR(x, 0, 1e-12);
  // Angle-axis vectors far apart that are nearly the same rotation cost little.
  double p[3] = {0, 0, M_PI - 0.01}, q[3] = {0, 0, -(M_PI - 0.01)};
  ResidualBlock v = make_motion_smoothness_residual(MotionBlock::kRotation, p, q, nullptr, 1.0);
  v.cost->Evaluate(v.parameters.data(), r, nullptr);
  EXPECT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 0.02, 1e-9);
}

TEST(EnergiesMotionSmoothness, TheRestPriorIsTheRotationFromTheCanonicalPose) {
  double a[3] = {0, 0, 0};
  ResidualBlock rest = make_rotation_rest_residual(a, 4.0);
  double r[3];
  ASSERT_TRUE(rest.cost->Evaluate(rest.parameters.data(), r, nullptr));
  for (double x : r) EXPECT_EQ(x, 0);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*rest.cost, rest.parameters));
  a[0] = 0.2, a[2] = -0.1;
  ASSERT_TRUE(rest.cost->Evaluate(rest.parameters.data(), r, nullptr));
  EXPECT_NEAR(r[0], 0.8, 1e-12);
  EXPECT_NEAR(r[1], 0, 1e-12);
  EXPECT_NEAR(r[2], -0.4, 1e-12);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*rest.cost, rest.parameters));
}

TEST(EnergiesMotionSmoothness, TheLimbPlanePriorIsTheRotationOutOfThePlaneOfSymmetry) {
  double a[3] = {0, 0, 0.5};  // bending in the plane z = 0 is free
  ResidualBlock plane = make_rotation_plane_residual(a, 4.0);
  double r[2];
  ASSERT_TRUE(plane.cost->Evaluate(plane.parameters.data(), r, nullptr));
  EXPECT_EQ(r[0], 0);
  EXPECT_EQ(r[1], 0);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*plane.cost, plane.parameters));
  a[0] = 0.2, a[1] = -0.1;
  ASSERT_TRUE(plane.cost->Evaluate(plane.parameters.data(), r, nullptr));
  EXPECT_NEAR(r[0], 0.8, 1e-12);
  EXPECT_NEAR(r[1], -0.4, 1e-12);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*plane.cost, plane.parameters));
}

}  // namespace
}  // namespace s3o
