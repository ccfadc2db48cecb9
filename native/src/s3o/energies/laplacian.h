// Laplacian smoothing of the canonical shape (the paper's L_shape, uniform weights):
//   r = weight * (X_i - (1 / |N_i|) sum_{j in N_i} X_j)     (3 residuals),
// linear, so the cost function gives its Jacobian analytically.
// Canonical vertices are one row-major N x 3 array; vertex n's block is vertices + 3 n.
#pragma once

#include <vector>

#include <ceres/cost_function.h>

#include "s3o/energies/residual_block.h"

namespace s3o {

// Parameter blocks: X_i, then its num_neighbors neighbours (3 each).
class LaplacianCost final : public ceres::CostFunction {
 public:
  LaplacianCost(int num_neighbors, double weight);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  int num_neighbors_;
  double weight_;
};

struct LaplacianOptions {
  double weight = 1.0;
  int stride = 1;  // every k-th vertex
  int offset = 0;
  void Check() const;  // throws InputError naming the setting
};

// The residual of vertex i with its neighbours (vertex_neighbors). Throws InputError for
// a vertex with no neighbours or a neighbour equal to i.
ResidualBlock make_laplacian_residual(int vertex, const std::vector<int>& neighbors,
                                      double* vertices, double weight);

// One residual per (subsampled) vertex that has neighbours.
std::vector<ResidualBlock> laplacian_residuals(const std::vector<std::vector<int>>& neighbors,
                                               double* vertices, const LaplacianOptions& options);

}  // namespace s3o
