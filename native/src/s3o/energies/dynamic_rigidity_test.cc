#include "s3o/energies/dynamic_rigidity.h"

#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/energies/mesh_graph.h"
#include "s3o/energies/posed_residual.h"
#include "s3o/energies/test_gradients.h"
#include "s3o/render/test_meshes.h"

namespace s3o {
namespace {

TEST(EnergiesDynamicRigidity, EntropyAndCoefficientArePositiveAndFinite) {
  Eigen::MatrixXd W(4, 4);
  W << 1, 0, 0, 0,  //
      0.5, 0.5, 0, 0,  //
      0.25, 0.25, 0.25, 0.25,  //
      0, 0, 0, 1;
  const Eigen::VectorXd H = skin_entropy(W);
  EXPECT_DOUBLE_EQ(H[0], 0.0);
  EXPECT_DOUBLE_EQ(H[1], 1.0);
  EXPECT_DOUBLE_EQ(H[2], 2.0);
  Eigen::MatrixXi E(3, 2);
  E << 0, 3, 1, 1, 2, 2;
  const Eigen::VectorXd R = rigidity_coefficients(W, E);
  EXPECT_NEAR(R[0], 100.0, 1e-9);  // both in the core of a bone: rigid
  EXPECT_NEAR(R[1], 1 / (1.1 * 1.1), 1e-12);
  EXPECT_NEAR(R[2], 1 / (2.1 * 2.1), 1e-12);  // at a joint: free
  EXPECT_TRUE(R.allFinite());
  EXPECT_GT(R.minCoeff(), 0.0);
  EXPECT_THROW(rigidity_coefficients(W, E, 0.0), InputError);
  E(0, 1) = 7;
  EXPECT_THROW(rigidity_coefficients(W, E), InputError);
  RigidityEdgeOptions o;
  o.stride = 2;
  o.offset = 3;
  EXPECT_EQ(rigidity_edges(E, o), (std::vector<int>{1}));
  EXPECT_EQ(rigidity_edges(E, {}), (std::vector<int>{0, 1, 2}));
}

double residual(const DynamicRigidityTerm& term, std::array<Eigen::Vector3d, 4> X) {
  ResidualBlock b = make_point_residual(term, {X[0].data(), X[1].data(), X[2].data(), X[3].data()},
                                        nullptr);
  double r = 0;
  EXPECT_TRUE(b.cost->Evaluate(b.parameters.data(), &r, nullptr));
  EXPECT_TRUE(testing::jacobians_match_central_differences(*b.cost, b.parameters));
  return r;
}

TEST(EnergiesDynamicRigidity, ZeroForARigidMotionPositiveOtherwise) {
  DynamicRigidityTerm term;
  term.coefficient = 3.0;
  const Eigen::Vector3d a(0.1, 0.2, 0.3), b(0.4, -0.1, 0.5);
  const Eigen::Isometry3d T = Eigen::Translation3d(1, -2, 4) *
                              Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  EXPECT_NEAR(residual(term, {a, b, T * a, T * b}), 0.0, 1e-12);
  const Eigen::Vector3d stretched = T * a + 0.1 * (T * a - T * b);
  // 10% longer in frame t + 1: r = R (|ab| - 1.1 |ab|), a cost r^2 > 0.
  EXPECT_NEAR(residual(term, {a, b, stretched, T * b}), -3.0 * 0.1 * (a - b).norm(), 1e-12);
  // Coincident vertices: finite value and derivatives (no NaN).
  EXPECT_NEAR(residual(term, {a, a, a, b}), -3.0 * (b - a).norm(), 1e-9);
}

TEST(EnergiesDynamicRigidity, PosedMeshUnderRootMotionIsRigidAndBendingIsNot) {
  std::mt19937 rng(3);
  const Skeleton s = testing::chain_skeleton(3, 0.4);
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  testing::uv_sphere(6, 8, 1.0, Eigen::Vector3d(1.5, 0, 0), &V, &F);
  V.col(0) *= 1.5;  // an ellipsoid along the chain
  const Eigen::MatrixXd W = skinning_weights(V, gaussian_bones_from_skeleton(s));
  const std::vector<VertexPosing> posing = vertex_posings(s, sparse_skin(W));
  const Eigen::MatrixXi E = mesh_edges(F);
  const Eigen::VectorXd R = rigidity_coefficients(W, E);
  RowMatrixX3d X = V;
  FramePose a(3), b(3);
  a.translation << 0, 0, 5;
  b.translation << 0.3, -0.2, 6;
  b.rotations.row(0) << 0.2, 0.5, -0.1;
  auto total = [&](FramePose& p, FramePose& q) {
    double sum = 0;
    for (int k = 0; k < E.rows(); ++k) {
      DynamicRigidityTerm term;
      term.coefficient = R[k];
      const int i = E(k, 0), j = E(k, 1);
      ResidualBlock block = make_posed_residual(
          term,
          {PosedPoint{&posing[i], p.translation_block(), p.rotations.data(), X.data() + 3 * i},
           PosedPoint{&posing[j], p.translation_block(), p.rotations.data(), X.data() + 3 * j},
           PosedPoint{&posing[i], q.translation_block(), q.rotations.data(), X.data() + 3 * i},
           PosedPoint{&posing[j], q.translation_block(), q.rotations.data(), X.data() + 3 * j}},
          nullptr);
      double r = 0;
      EXPECT_TRUE(block.cost->Evaluate(block.parameters.data(), &r, nullptr));
      sum += r * r;
      if (k == 5) {
        EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
      }
    }
    return sum;
  };
  EXPECT_NEAR(total(a, b), 0.0, 1e-18);
  b.rotations.row(2) << 0, 0, 0.8;  // bend the last bone: the skin stretches near the joint
  EXPECT_GT(total(a, b), 1e-6);
}

}  // namespace
}  // namespace s3o
