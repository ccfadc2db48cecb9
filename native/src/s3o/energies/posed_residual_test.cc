#include "s3o/energies/posed_residual.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "s3o/articulation/skinning.h"
#include "s3o/articulation/test_skeletons.h"
#include "s3o/energies/dynamic_rigidity.h"
#include "s3o/energies/test_gradients.h"

namespace s3o {
namespace {

// The posed point itself: residual = X (camera space).
struct PointTerm {
  static constexpr int kNumPoints = 1;
  static constexpr int kNumResiduals = 3;
  static constexpr bool kUsesFocal = false;
  template <typename T>
  bool operator()(const T*, const T* const* X, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = X[0][i];
    return true;
  }
};

struct Model {
  Skeleton skeleton;
  Eigen::MatrixXd V;  // canonical
  Eigen::MatrixXd W;
  std::vector<VertexPosing> posing;
  RowMatrixX3d vertices;  // the canonical vertices as Ceres blocks
};

Model make_model(unsigned seed, int bones, int vertices) {
  std::mt19937 rng(seed);
  Model m;
  m.skeleton = testing::random_skeleton(bones, rng);
  m.V = testing::random_matrix(vertices, 3, rng);
  m.W = skinning_weights(m.V, gaussian_bones_from_skeleton(m.skeleton));
  m.posing = vertex_posings(m.skeleton, sparse_skin(m.W));
  m.vertices = m.V;
  return m;
}

TEST(EnergiesPosedResidual, ValueMatchesSkinningAndDerivativesMatchNumeric) {
  Model m = make_model(21, 8, 30);
  std::mt19937 rng(4);
  FramePose pose = testing::random_pose(m.skeleton.size(), rng, 0.8);
  const Eigen::MatrixXd P = pose_vertices(m.V, m.W, bone_transforms(m.skeleton, pose));
  for (int n = 0; n < 30; n += 7) {
    ResidualBlock block = make_posed_residual(
        PointTerm{}, {PosedPoint{&m.posing[n], pose.translation_block(), pose.rotations.data(),
                                 m.vertices.data() + 3 * n}},
        nullptr);
    // translation, the rotations of the vertex's bones, the vertex.
    EXPECT_EQ(block.parameters.size(), 2 + m.posing[n].bones().size());
    double r[3];
    ASSERT_TRUE(block.cost->Evaluate(block.parameters.data(), r, nullptr));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r[i], P(n, i), 1e-12);
    EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
  }
}

TEST(EnergiesPosedResidual, SharedBlocksAreListedOnceAndTheProblemAcceptsThem) {
  Model m = make_model(5, 6, 10);
  std::mt19937 rng(8);
  FramePose a = testing::random_pose(m.skeleton.size(), rng, 0.5);
  FramePose b = testing::random_pose(m.skeleton.size(), rng, 0.5);
  DynamicRigidityTerm term;
  term.coefficient = 2.0;
  double* xi = m.vertices.data() + 3 * 1;
  double* xj = m.vertices.data() + 3 * 2;
  ResidualBlock block = make_posed_residual(
      term,
      {PosedPoint{&m.posing[1], a.translation_block(), a.rotations.data(), xi},
       PosedPoint{&m.posing[2], a.translation_block(), a.rotations.data(), xj},
       PosedPoint{&m.posing[1], b.translation_block(), b.rotations.data(), xi},
       PosedPoint{&m.posing[2], b.translation_block(), b.rotations.data(), xj}},
      nullptr);
  std::vector<int> bones = m.posing[1].bones();
  for (int k : m.posing[2].bones())
    if (std::find(bones.begin(), bones.end(), k) == bones.end()) bones.push_back(k);
  // Per frame: translation + union of bones; plus the two vertices.
  EXPECT_EQ(block.parameters.size(), 2 * (1 + bones.size()) + 2);
  EXPECT_TRUE(testing::jacobians_match_central_differences(*block.cost, block.parameters));
  ceres::Problem problem;
  EXPECT_NO_THROW(block.add_to(&problem));
  EXPECT_EQ(problem.NumResidualBlocks(), 1);
  EXPECT_THROW(make_posed_residual(PointTerm{}, {PosedPoint{&m.posing[0], nullptr, nullptr, xi}},
                                   nullptr),
               InputError);
}

// Cost of one posed residual's evaluation with Jacobians (printed, never asserted):
// what a fine-phase iteration pays per residual block.
TEST(EnergiesBenchmark, PosedResidualEvaluation) {
  Model m = make_model(41, 24, 200);
  std::mt19937 rng(6);
  FramePose a = testing::random_pose(m.skeleton.size(), rng, 0.3);
  FramePose b = testing::random_pose(m.skeleton.size(), rng, 0.3);
  double chain = 0;
  for (const auto& p : m.posing) chain += p.num_bones();
  DynamicRigidityTerm rigidity;
  std::vector<ResidualBlock> single, quad;
  for (int n = 0; n + 1 < 200; ++n) {
    single.push_back(make_posed_residual(
        PointTerm{}, {PosedPoint{&m.posing[n], a.translation_block(), a.rotations.data(),
                                 m.vertices.data() + 3 * n}},
        nullptr));
    double* xi = m.vertices.data() + 3 * n;
    double* xj = m.vertices.data() + 3 * (n + 1);
    quad.push_back(make_posed_residual(
        rigidity,
        {PosedPoint{&m.posing[n], a.translation_block(), a.rotations.data(), xi},
         PosedPoint{&m.posing[n + 1], a.translation_block(), a.rotations.data(), xj},
         PosedPoint{&m.posing[n], b.translation_block(), b.rotations.data(), xi},
         PosedPoint{&m.posing[n + 1], b.translation_block(), b.rotations.data(), xj}},
        nullptr));
  }
  auto time_us = [](std::vector<ResidualBlock>& blocks) {
    std::vector<double> r(3), J(3 * 3 * 64);
    const auto t0 = std::chrono::steady_clock::now();
    int evaluations = 0;
    for (int rep = 0; rep < 5; ++rep)
      for (ResidualBlock& blk : blocks) {
        std::vector<std::vector<double>> jac(blk.parameters.size(), std::vector<double>(9));
        std::vector<double*> jp;
        for (auto& j : jac) jp.push_back(j.data());
        blk.cost->Evaluate(blk.parameters.data(), r.data(), jp.data());
        ++evaluations;
      }
    const auto t1 = std::chrono::steady_clock::now();
    return std::chrono::duration<double, std::micro>(t1 - t0).count() / evaluations;
  };
  const double us1 = time_us(single), us4 = time_us(quad);
  std::printf("[bench] skeleton of 24 bones, mean chain %.1f bones per vertex\n", chain / 200);
  std::printf("[bench] posed 1-point residual with Jacobians: %.2f us\n", us1);
  std::printf("[bench] posed 4-point (rigidity) residual with Jacobians: %.2f us\n", us4);
  EXPECT_GT(us1, 0.0);
}

}  // namespace
}  // namespace s3o
