// Dynamic rigidity (paper eq. 3, after LIMR): neighbouring vertices keep their distance
// from frame t to t + 1, strongly inside a bone and loosely near a joint,
//   r = weight * R_ij * (|X_i^t - X_j^t| - |X_i^{t+1} - X_j^{t+1}|)   over mesh edges,
// with the rigidity coefficient R_ij = E(i)^-1 E(j)^-1 from the entropies of the skin
// weights, lambda = 0.1.
//
// The sign: the paper writes E(i) = sum_b W log2 W + lambda, but sum_b W log2 W <= 0
// (it is minus the Shannon entropy), so that E would be negative for most vertices and
// zero at an entropy of exactly lambda bits (R infinite). What the paper describes, a
// vertex in the core of one bone (low entropy) rigid and a vertex between bones (high
// entropy) free, is E(i) = H(i) + lambda with H(i) = -sum_b W log2 W >= 0: then
// E >= lambda > 0, R is positive and finite, at most 1 / lambda^2 = 100 (both vertices
// on one bone), 0.83 for two vertices split evenly between two bones, and 0.23 for
// vertices split evenly between four bones (the most top-4 skinning allows).
// The paper's loss is L1 on the length change; we feed the signed change to least squares
// (pair it with a robust loss for the L1-like tail).
#pragma once

#include <cmath>
#include <vector>

#include <Eigen/Core>

namespace s3o {

// H(n) = -sum_b W[n, b] log2 W[n, b] in bits (0 log 0 = 0): N entries in [0, log2 B].
Eigen::VectorXd skin_entropy(const Eigen::MatrixXd& W);

// R_ij = 1 / ((H_i + lambda) (H_j + lambda)) for each edge (E x 2, e.g. mesh_edges).
// Throws InputError for lambda <= 0 or an edge index out of range.
Eigen::VectorXd rigidity_coefficients(const Eigen::MatrixXd& W, const Eigen::MatrixXi& edges,
                                      double lambda = 0.1);

struct RigidityEdgeOptions {
  int stride = 1;  // every k-th edge
  int offset = 0;  // which of the k (e.g. the frame index, so frames take turns)
  void Check() const;  // throws InputError naming the setting
};

// The indices of the edges (rows of `edges`) that get a rigidity residual between frames
// t and t + 1.
std::vector<int> rigidity_edges(const Eigen::MatrixXi& edges, const RigidityEdgeOptions& options);

struct DynamicRigidityTerm {
  // Points: X_i^t, X_j^t, X_i^{t+1}, X_j^{t+1}.
  static constexpr int kNumPoints = 4;
  static constexpr int kNumResiduals = 1;
  static constexpr bool kUsesFocal = false;

  double coefficient = 1.0;  // R_ij
  double weight = 1.0;
  // Guards the length's derivative where two vertices coincide (sqrt(d^2 + eps^2)); far
  // below any edge length.
  double epsilon = 1e-12;

  template <typename T>
  T length(const T* a, const T* b) const {
    const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz + T(epsilon * epsilon));
  }

  template <typename T>
  bool operator()(const T* /*focal*/, const T* const* X, T* residual) const {
    residual[0] = T(weight * coefficient) * (length(X[0], X[1]) - length(X[2], X[3]));
    return true;
  }
};

}  // namespace s3o
