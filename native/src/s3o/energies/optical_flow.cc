#include "s3o/energies/optical_flow.h"

#include <cmath>

#include "s3o/core/error.h"
#include "s3o/energies/subsample.h"

namespace s3o {

void FlowSelectionOptions::Check() const { check_stride(stride, "optical flow stride"); }

std::vector<int> flow_vertices(const std::vector<uint8_t>& visible, const Eigen::MatrixXd& uv,
                               const cv::Mat& forward_valid, const FlowSelectionOptions& options) {
  options.Check();
  const int N = static_cast<int>(visible.size());
  if (uv.rows() != N || (N > 0 && uv.cols() != 2))
    throw InputError("the projections and the visibility must cover the same vertices");
  if (options.reliable_only && (forward_valid.empty() || forward_valid.type() != CV_8UC1))
    throw InputError("the flow's reliability mask must be a CV_8UC1 image");
  std::vector<int> eligible;
  for (int n = 0; n < N; ++n) {
    if (!visible[n]) continue;
    if (!uv.row(n).allFinite()) continue;
    if (options.reliable_only) {
      const double fu = std::floor(uv(n, 0)), fv = std::floor(uv(n, 1));
      if (fu < 0 || fv < 0 || fu >= forward_valid.cols || fv >= forward_valid.rows) continue;
      if (forward_valid.at<uint8_t>(static_cast<int>(fv), static_cast<int>(fu)) == 0) continue;
    }
    eligible.push_back(n);
  }
  return every_kth(eligible, options.stride, options.offset);
}

Eigen::MatrixXd surface_flow(const cv::Mat& flow, const Eigen::MatrixXd& uv,
                             const std::vector<uint8_t>& valid) {
  if (flow.empty() || flow.type() != CV_32FC2) throw InputError("flow must be a CV_32FC2 image");
  const int N = static_cast<int>(uv.rows());
  if (static_cast<int>(valid.size()) != N)
    throw InputError("the projections and the validity must cover the same vertices");
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(N, 2);
  for (int n = 0; n < N; ++n) {
    if (!valid[n] || !uv.row(n).allFinite()) continue;
    double f[2];
    sample_bilinear<2>(flow, uv(n, 0), uv(n, 1), f);
    out(n, 0) = f[0];
    out(n, 1) = f[1];
  }
  return out;
}

}  // namespace s3o
