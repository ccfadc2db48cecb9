#include "s3o/fine/shape_symmetry.h"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "s3o/articulation/kinematics.h"
#include "s3o/articulation/skinning.h"
#include "s3o/core/error.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

// A trunk along x at z = 0 and two legs from mirrored hips, the right one swung forward:
// not a mirror image in the rest pose.
Skeleton two_legs(double swing) {
  Skeleton s;
  s.bones.push_back({"trunk", -1, Eigen::Vector3d(-0.5, 0, 0), Eigen::Vector3d(0.5, 0, 0), 0.2});
  s.bones.push_back({"leg.L", 0, Eigen::Vector3d(0, 0, 0.2), Eigen::Vector3d(0, -0.6, 0.2), 0.05});
  s.bones.push_back({"leg.R", 0, Eigen::Vector3d(0, 0, -0.2),
                     Eigen::Vector3d(0.6 * std::sin(swing), -0.6 * std::cos(swing), -0.2), 0.05});
  return s;
}

TEST(FineShapeSymmetry, MapsCarryABoneOntoItsPartner) {
  const Skeleton s = two_legs(0.4);
  std::vector<int> partner;
  const auto maps = bone_symmetry_maps(s, {{1, 2}}, &partner);
  ASSERT_EQ(maps.size(), 3u);
  EXPECT_EQ(partner, (std::vector<int>{0, 2, 1}));
  // The trunk maps by the plane reflection.
  EXPECT_TRUE(maps[0](Eigen::Vector3d(1, 2, 3)).isApprox(Eigen::Vector3d(1, 2, -3)));
  // A leg's head and tail land on its partner's.
  EXPECT_LT((maps[1](s.bones[1].head) - s.bones[2].head).norm(), 1e-12);
  EXPECT_LT((maps[1](s.bones[1].tail) - s.bones[2].tail).norm(), 1e-12);
  EXPECT_LT((maps[2](s.bones[2].tail) - s.bones[1].tail).norm(), 1e-12);
  // Back and forth is the identity.
  const Eigen::Vector3d x(0.1, -0.3, 0.25);
  EXPECT_LT((maps[2](maps[1](x)) - x).norm(), 1e-12);
}

TEST(FineShapeSymmetry, ASymmetricSphereHasNoResidualAndABumpHasOne) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(10, 16, 1.0, Eigen::Vector3d::Zero(), &V, &F);
  // Rotate so that the z = 0 plane is a plane of vertex symmetry (the poles on the y axis).
  V = (V * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix().transpose()).eval();
  Skeleton s;
  s.bones.push_back({"root", -1, Eigen::Vector3d(-0.5, 0, 0), Eigen::Vector3d(0.5, 0, 0), 1.0});
  std::vector<int> partner;
  const auto maps = bone_symmetry_maps(s, {}, &partner);
  const std::vector<int> dominant(V.rows(), 0);
  auto cost = [&](const Eigen::MatrixXd& X) {
    RowMatrixX3d R = X;
    double sum = 0;
    for (const auto& m : shape_symmetry_correspondences(X, F, dominant, maps, partner, 0.2)) {
      ResidualBlock b = make_shape_symmetry_residual(m, maps[m.bone], R.data(), 1.0);
      double r[3];
      std::vector<const double*> p(b.parameters.begin(), b.parameters.end());
      EXPECT_TRUE(b.cost->Evaluate(p.data(), r, nullptr));
      sum += r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    }
    return sum;
  };
  EXPECT_LT(cost(V), 1e-18);
  Eigen::MatrixXd bumped = V;
  for (int n = 0; n < V.rows(); ++n)
    if (V(n, 2) > 0.5) bumped.row(n) *= 1.2;  // one side only
  EXPECT_GT(cost(bumped), 1e-3);
}

TEST(FineShapeSymmetry, NormalsPointOutwardAndJacobiansMatch) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(8, 12, 1.0, Eigen::Vector3d::Zero(), &V, &F);
  const Eigen::MatrixXd N = vertex_normals(V, F);
  for (int n = 0; n < V.rows(); ++n) EXPECT_GT(N.row(n).dot(V.row(n)), 0.9);
  // Central differences of one residual.
  const Skeleton s = two_legs(0.3);
  const auto maps = bone_symmetry_maps(s, {{1, 2}});
  RowMatrixX3d X(2, 3);
  X << 0.05, -0.2, 0.21, 0.1, -0.3, -0.19;
  ShapeSymmetryMatch m{0, 1, 1, Eigen::Vector3d(0.6, 0.0, 0.8)};
  ResidualBlock b = make_shape_symmetry_residual(m, maps[1], X.data(), 2.0, 0.1);
  double J0[9], J1[9], r[3];
  double* J[2] = {J0, J1};
  std::vector<const double*> p(b.parameters.begin(), b.parameters.end());
  ASSERT_TRUE(b.cost->Evaluate(p.data(), r, J));
  for (int k = 0; k < 2; ++k)
    for (int c = 0; c < 3; ++c) {
      const double h = 1e-6;
      double rp[3], rm[3];
      X(k, c) += h;
      b.cost->Evaluate(p.data(), rp, nullptr);
      X(k, c) -= 2 * h;
      b.cost->Evaluate(p.data(), rm, nullptr);
      X(k, c) += h;
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(J[k][3 * i + c], (rp[i] - rm[i]) / (2 * h), 1e-6);
    }
}

TEST(FineShapeSymmetry, BadInputsAreClearErrors) {
  Eigen::MatrixXd V = Eigen::MatrixXd::Zero(3, 3);
  Eigen::MatrixXi F(1, 3);
  F << 0, 1, 2;
  EXPECT_THROW(shape_symmetry_correspondences(V, F, {0, 0}, {AffineMap{}}, {0}, 0.1), InputError);
  RowMatrixX3d X = V;
  EXPECT_THROW(make_shape_symmetry_residual({-1, 0, 0}, AffineMap{}, X.data(), 1.0), InputError);
}

}  // namespace
}  // namespace s3o
