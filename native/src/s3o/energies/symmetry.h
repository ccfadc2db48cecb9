// Symmetry of the canonical shape about the plane z = 0 (the paper's L_symm):
//   r = weight * (X_j - phi(X_i)),   phi(x, y, z) = (x, y, -z),
// j the vertex nearest to the mirror image of i, re-found between solves (ICP style).
// A vertex that is its own nearest mirror (it sits on the plane) gets r = weight * 2 z_i.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <ceres/autodiff_cost_function.h>

#include "s3o/energies/residual_block.h"

namespace s3o {

struct SymmetryCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* xi, const T* xj, T* r) const {
    r[0] = T(weight) * (xj[0] - xi[0]);
    r[1] = T(weight) * (xj[1] - xi[1]);
    r[2] = T(weight) * (xj[2] + xi[2]);
    return true;
  }
};

struct SymmetryPlaneCost {
  double weight = 1.0;
  template <typename T>
  bool operator()(const T* xi, T* r) const {
    r[0] = T(2 * weight) * xi[2];
    return true;
  }
};

struct SymmetryOptions {
  double weight = 1.0;
  // Matches farther than this fraction of the mesh's extent (bounding-box diagonal) are
  // left out: that part of the shape has no mirror partner (yet).
  double max_distance = 0.05;
  int stride = 1;  // every k-th vertex
  int offset = 0;
  void Check() const;  // throws InputError naming the setting
};

struct SymmetryMatch {
  int vertex = -1;
  int mirror = -1;  // the vertex nearest to phi(vertex); == vertex on the plane
};

// For each (subsampled) vertex of V (N x 3, canonical), its nearest mirrored vertex; each
// unordered pair once.
std::vector<SymmetryMatch> symmetry_correspondences(const Eigen::MatrixXd& V,
                                                    const SymmetryOptions& options = {});

// The residual of one match on the row-major N x 3 canonical vertices.
ResidualBlock make_symmetry_residual(const SymmetryMatch& match, double* vertices, double weight);

}  // namespace s3o
