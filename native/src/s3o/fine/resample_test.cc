#include "s3o/fine/resample.h"

#include <gtest/gtest.h>

#include "s3o/core/error.h"
#include "s3o/energies/nearest.h"
#include "s3o/fine/test_scenes.h"
#include "s3o/remesh/remesh.h"

namespace s3o {
namespace {

// Symmetric Chamfer distance (mean nearest-vertex distance, both ways).
double chamfer(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  std::vector<double> d2;
  nearest_neighbors(B, A, &d2);
  double ab = 0;
  for (double d : d2) ab += std::sqrt(d);
  nearest_neighbors(A, B, &d2);
  double ba = 0;
  for (double d : d2) ba += std::sqrt(d);
  return 0.5 * (ab / std::max<Eigen::Index>(1, A.rows()) + ba / std::max<Eigen::Index>(1, B.rows()));
}

TEST(FineResample, KeepsThePosedSurfaceAndTheMotion) {
  ArticulatedModel m = testing::quadruped_model(2);
  // A bent pose in frame 1, so that the weights matter.
  for (int b = 1; b < m.skeleton.size(); ++b) m.poses[1].rotations.row(b) << 0, 0, 0.3 * ((b % 2) ? 1 : -1);
  ResampleOptions options;
  options.target_vertices = 1500;
  const ArticulatedModel r = resample_model(m, options);
  EXPECT_NEAR(r.num_vertices(), 1500, 200);
  EXPECT_TRUE(inspect_mesh(r.vertices, r.faces, false).closed);
  for (int t = 0; t < 2; ++t) {
    EXPECT_EQ(r.poses[t].rotations, m.poses[t].rotations);
    EXPECT_EQ(r.poses[t].translation, m.poses[t].translation);
  }
  const double extent = (m.vertices.colwise().maxCoeff() - m.vertices.colwise().minCoeff()).norm();
  for (int t = 0; t < 2; ++t) {
    const double d = chamfer(posed_vertices(m, t), posed_vertices(r, t));
    EXPECT_LT(d, 0.01 * extent) << "frame " << t;
  }
  // Weights: rows sum to 1, at most 4 bones.
  for (int n = 0; n < r.num_vertices(); ++n) {
    EXPECT_NEAR(r.weights.row(n).sum(), 1.0, 1e-9);
    EXPECT_LE((r.weights.row(n).array() > 0).count(), 4);
  }
}

TEST(FineResample, StateVersionRefreshesTheDerivedParts) {
  FitState s = make_fit_state(testing::quadruped_model(1));
  ResampleOptions options;
  options.target_vertices = 600;
  resample_state(s, options);
  EXPECT_EQ(static_cast<int>(s.posings.size()), s.num_vertices());
  EXPECT_EQ(s.reference.rows(), s.num_vertices());
  EXPECT_EQ(s.weights.rows(), s.num_vertices());
  EXPECT_NEAR(s.num_vertices(), 600, 100);
}

TEST(FineResample, BadInputsAreClearErrors) {
  ArticulatedModel m = testing::quadruped_model(1);
  ResampleOptions options;
  options.target_vertices = 5;
  EXPECT_THROW(options.Check(), InputError);
  m.faces.conservativeResize(m.faces.rows() - 1, 3);  // a hole
  EXPECT_THROW(resample_model(m, {}), InputError);
}

}  // namespace
}  // namespace s3o
