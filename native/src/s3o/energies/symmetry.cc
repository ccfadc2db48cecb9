#include "s3o/energies/symmetry.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "s3o/core/error.h"
#include "s3o/energies/nearest.h"
#include "s3o/energies/subsample.h"

namespace s3o {

void SymmetryOptions::Check() const {
  require(weight >= 0 && std::isfinite(weight), "symmetry weight must be non-negative");
  require(max_distance > 0 && std::isfinite(max_distance),
          "symmetry max_distance must be positive");
  check_stride(stride, "symmetry stride");
}

std::vector<SymmetryMatch> symmetry_correspondences(const Eigen::MatrixXd& V,
                                                    const SymmetryOptions& options) {
  options.Check();
  const int N = static_cast<int>(V.rows());
  std::vector<SymmetryMatch> out;
  if (N == 0) return out;
  if (V.cols() != 3) throw InputError("vertices must be an N x 3 matrix");
  Eigen::MatrixXd mirrored = V;
  mirrored.col(2) *= -1;
  std::vector<double> d2;
  const std::vector<int> nearest = nearest_neighbors(V, mirrored, &d2);
  const double extent = N >= 2 ? (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm() : 0;
  const double max2 = std::pow(options.max_distance * extent, 2);
  std::set<std::pair<int, int>> seen;
  for (int i = 0; i < N; ++i) {
    if (!keep_kth(i, options.stride, options.offset) || d2[i] > max2) continue;
    const int j = nearest[i];
    if (!seen.insert({std::min(i, j), std::max(i, j)}).second) continue;
    out.push_back({i, j});
  }
  return out;
}

ResidualBlock make_symmetry_residual(const SymmetryMatch& match, double* vertices, double weight) {
  ResidualBlock block;
  if (match.vertex < 0 || match.mirror < 0)
    throw InputError("a symmetry match refers to no vertex");
  if (match.vertex == match.mirror) {
    block.cost.reset(new ceres::AutoDiffCostFunction<SymmetryPlaneCost, 1, 3>(
        new SymmetryPlaneCost{weight}));
    block.parameters = {vertices + 3 * match.vertex};
  } else {
    block.cost.reset(new ceres::AutoDiffCostFunction<SymmetryCost, 3, 3, 3>(
        new SymmetryCost{weight}));
    block.parameters = {vertices + 3 * match.vertex, vertices + 3 * match.mirror};
  }
  return block;
}

}  // namespace s3o
