#include "s3o/energies/laplacian.h"

#include <cmath>

#include "s3o/core/error.h"
#include "s3o/energies/subsample.h"

namespace s3o {

LaplacianCost::LaplacianCost(int num_neighbors, double weight)
    : num_neighbors_(num_neighbors), weight_(weight) {
  if (num_neighbors < 1) throw InputError("a Laplacian residual needs at least one neighbour");
  set_num_residuals(3);
  for (int k = 0; k <= num_neighbors; ++k) mutable_parameter_block_sizes()->push_back(3);
}

bool LaplacianCost::Evaluate(double const* const* p, double* r, double** J) const {
  const double inv = 1.0 / num_neighbors_;  // num_neighbors_ >= 1
  for (int c = 0; c < 3; ++c) {
    double mean = 0;
    for (int k = 1; k <= num_neighbors_; ++k) mean += p[k][c];
    r[c] = weight_ * (p[0][c] - inv * mean);
  }
  if (J) {
    for (int k = 0; k <= num_neighbors_; ++k) {
      if (!J[k]) continue;
      const double d = k == 0 ? weight_ : -weight_ * inv;
      for (int i = 0; i < 9; ++i) J[k][i] = (i % 4 == 0) ? d : 0.0;  // row-major 3 x 3 d I
    }
  }
  return true;
}

void LaplacianOptions::Check() const {
  require(weight >= 0 && std::isfinite(weight), "Laplacian weight must be non-negative");
  check_stride(stride, "Laplacian stride");
}

ResidualBlock make_laplacian_residual(int vertex, const std::vector<int>& neighbors,
                                      double* vertices, double weight) {
  if (neighbors.empty()) throw InputError("a Laplacian residual needs at least one neighbour");
  ResidualBlock block;
  block.parameters.push_back(vertices + 3 * vertex);
  for (int j : neighbors) {
    if (j == vertex) throw InputError("a vertex cannot be its own neighbour");
    block.parameters.push_back(vertices + 3 * j);
  }
  block.cost = std::make_unique<LaplacianCost>(static_cast<int>(neighbors.size()), weight);
  return block;
}

std::vector<ResidualBlock> laplacian_residuals(const std::vector<std::vector<int>>& neighbors,
                                               double* vertices, const LaplacianOptions& options) {
  options.Check();
  std::vector<ResidualBlock> out;
  for (int i = 0; i < static_cast<int>(neighbors.size()); ++i) {
    if (neighbors[i].empty() || !keep_kth(i, options.stride, options.offset)) continue;
    out.push_back(make_laplacian_residual(i, neighbors[i], vertices, options.weight));
  }
  return out;
}

}  // namespace s3o
