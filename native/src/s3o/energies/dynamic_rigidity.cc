#include "s3o/energies/dynamic_rigidity.h"

#include "s3o/core/error.h"
#include "s3o/energies/subsample.h"

namespace s3o {

Eigen::VectorXd skin_entropy(const Eigen::MatrixXd& W) {
  Eigen::VectorXd H = Eigen::VectorXd::Zero(W.rows());
  for (int n = 0; n < W.rows(); ++n)
    for (int b = 0; b < W.cols(); ++b) {
      const double w = W(n, b);
      if (w > 0) H[n] -= w * std::log2(w);  // w = 0 contributes 0 (the limit of w log w)
    }
  return H;
}

Eigen::VectorXd rigidity_coefficients(const Eigen::MatrixXd& W, const Eigen::MatrixXi& edges,
                                      double lambda) {
  require(lambda > 0 && std::isfinite(lambda), "the rigidity lambda must be positive");
  if (edges.rows() > 0 && (edges.cols() != 2 || edges.minCoeff() < 0 || edges.maxCoeff() >= W.rows()))
    throw InputError("an edge refers to a vertex without skin weights");
  const Eigen::VectorXd E = skin_entropy(W).array() + lambda;  // >= lambda > 0
  Eigen::VectorXd R(edges.rows());
  for (int k = 0; k < edges.rows(); ++k) R[k] = 1.0 / (E[edges(k, 0)] * E[edges(k, 1)]);
  return R;
}

void RigidityEdgeOptions::Check() const { check_stride(stride, "rigidity stride"); }

std::vector<int> rigidity_edges(const Eigen::MatrixXi& edges, const RigidityEdgeOptions& options) {
  options.Check();
  std::vector<int> out;
  for (int k = 0; k < edges.rows(); ++k)
    if (keep_kth(k, options.stride, options.offset)) out.push_back(k);
  return out;
}

}  // namespace s3o
