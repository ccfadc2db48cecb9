// Optical flow (the paper's L_optical_flow, with the visibility matrix of section 3.3): a
// vertex visible in frame t moves, projected, from t to t + 1 as the forward flow says at
// its projection,
//   r = weight * ((pi(X^{t+1}) - pi(X^t)) - F_t(pi(X^t)))     (2 residuals, pixels),
// F_t sampled bilinearly (flow/flow.h's convention: forward[t] at p is the displacement
// to p's point in frame t + 1; x right, y down). The flow's slope enters the derivative.
// Pair it with a robust loss (make_loss): flow is wrong at occlusions and thin parts.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "s3o/energies/projection.h"

namespace s3o {

struct OpticalFlowTerm {
  static constexpr int kNumPoints = 2;  // the vertex posed in frame t, then in frame t + 1
  static constexpr int kNumResiduals = 2;
  static constexpr bool kUsesFocal = true;

  std::shared_ptr<const cv::Mat> flow;  // Flow::forward[t], CV_32FC2, working resolution
  FocalProjection projection;
  double weight = 1.0;

  template <typename T>
  bool operator()(const T* focal, const T* const* X, T* residual) const {
    T p0[2], p1[2], f[2];
    if (!projection(focal, X[0], p0) || !projection(focal, X[1], p1)) return false;
    sample_bilinear<2>(*flow, p0[0], p0[1], f);
    residual[0] = T(weight) * (p1[0] - p0[0] - f[0]);
    residual[1] = T(weight) * (p1[1] - p0[1] - f[1]);
    return true;
  }
};

struct FlowSelectionOptions {
  int stride = 1;  // every k-th eligible vertex
  int offset = 0;  // which of the k (e.g. the frame index)
  // Skip vertices whose pixel the forward-backward check marks unreliable.
  bool reliable_only = true;
  void Check() const;  // throws InputError naming the setting
};

// The vertices that get a flow residual in frame t: visible in frame t (the visibility
// matrix, render/vertex_visibility, which by default also requires the image), on a
// reliable pixel of forward_valid (Flow::forward_valid[t], CV_8UC1, nonzero = reliable;
// may be empty when reliable_only is false), subsampled. uv: N x 2 projections in frame t.
std::vector<int> flow_vertices(const std::vector<uint8_t>& visible, const Eigen::MatrixXd& uv,
                               const cv::Mat& forward_valid,
                               const FlowSelectionOptions& options = {});

// F^S of the paper: the forward flow at each vertex's projection (N x 2, bilinear), 0 for
// rows whose `valid` entry is 0 (e.g. not visible). For the bone motion of eq. 2.
Eigen::MatrixXd surface_flow(const cv::Mat& flow, const Eigen::MatrixXd& uv,
                             const std::vector<uint8_t>& valid);

}  // namespace s3o
