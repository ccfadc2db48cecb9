#include "s3o/articulation/bone_motion.h"

#include "s3o/core/error.h"

namespace s3o {

Eigen::MatrixXd bone_flow(const Eigen::MatrixXd& W, const Eigen::MatrixXd& surface_flow,
                          const std::vector<uint8_t>& visible) {
  const int N = static_cast<int>(W.rows());
  if (surface_flow.rows() != N || (N > 0 && surface_flow.cols() != 2) ||
      static_cast<int>(visible.size()) != N)
    throw InputError("skin weights, surface flow and visibility must cover the same vertices");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(W.cols(), 2);
  for (int n = 0; n < N; ++n) {
    if (!visible[n]) continue;
    out += W.row(n).transpose() * surface_flow.row(n);
  }
  return out;
}

}  // namespace s3o
